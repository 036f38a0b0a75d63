// The detector's evaluation, and the shipped models on data they were not trained on.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>

#include "rallies/core/error.hpp"
#include "rallies/eval/detector_bounces.hpp"
#include "rallies/eval/detector_eval.hpp"
#include "rallies/eval/detector_tracking.hpp"
#include "rallies/eval/sim_crops.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/truth.hpp"
#include "rallies/test_support/short_recording.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::eval {
namespace {
namespace fs = std::filesystem;

const fs::path kModels = fs::path(RALLIES_SOURCE_DIR) / "models";

TEST(DetectorEvalStats, MeanStdAndMedian) {
  const MeanStd m = meanAndStd({1.0, 2.0, 3.0, 6.0});
  EXPECT_DOUBLE_EQ(m.mean, 3.0);
  EXPECT_NEAR(m.std, std::sqrt((4.0 + 1.0 + 0.0 + 9.0) / 4.0), 1e-12);
  EXPECT_DOUBLE_EQ(medianOf({5.0, 1.0, 3.0}), 3.0);
  EXPECT_DOUBLE_EQ(medianOf({4.0, 1.0, 3.0, 2.0}), 2.5);
  EXPECT_DOUBLE_EQ(medianOf({}), 0.0);
}

// Offsets from the labels, in the image and in the frame of each crop's motion (from the crop
// centre, the previous label, to the label).
TEST(DetectorEvalStats, LabelBiasAlongAndAcrossTheMotion) {
  // Moving right (+x) and moving down (+y), each estimate 1 px ahead and 0.5 px to the right of
  // its motion as seen in the image (x right, y down).
  const std::vector<Vec2> labels{{41, 31}, {31, 41}, {41, 31}};
  const std::vector<Vec2> estimates{{42, 31.5}, {30.5, 42}, {42, 31.5}};
  const LabelBias b = labelBias(estimates, labels);
  EXPECT_NEAR(b.median_along_px, 1.0, 1e-12);
  EXPECT_NEAR(b.median_across_px, 0.5, 1e-12);
  EXPECT_NEAR(b.median_offset_px.x(), 1.0, 1e-12);
  EXPECT_NEAR(b.median_offset_px.y(), 0.5, 1e-12);
  // A label at the crop centre has no motion: it counts in the image offsets only.
  const LabelBias still = labelBias({{33, 31}}, {{31, 31}});
  EXPECT_NEAR(still.median_offset_px.x(), 2.0, 1e-12);
  EXPECT_EQ(still.median_along_px, 0.0);
  EXPECT_THROW(labelBias({{0, 0}}, {}), Error);
}

// Real crops' labels chained into recordings: a recording starts at a label on the crop centre
// (31, 31); each later label is the step from the previous one plus (31, 31).
std::vector<io::EventCrop> chainedCrops(const std::vector<Vec2>& track) {
  std::vector<io::EventCrop> crops(track.size());
  for (std::size_t i = 0; i < track.size(); ++i) {
    crops[i].centre_px = i == 0 ? Vec2(31, 31) : Vec2(31, 31) + track[i] - track[i - 1];
    crops[i].set(20, 20);
  }
  return crops;
}

TEST(RealCropRecordings, SplitAtLabelsOnTheCentreAndMeasureTheLabelTrack) {
  // Two recordings: a parabola (smooth: a cubic through the neighbours is exact) and a straight
  // line whose labels alternate 0.5 px to either side of it.
  std::vector<Vec2> parabola, zigzag;
  for (int k = 0; k < 20; ++k) parabola.emplace_back(9.0 * k, 0.3 * k * k);
  for (int k = 0; k < 15; ++k) zigzag.emplace_back(-7.0 * k, -5.0 * k + (k % 2 ? 0.5 : -0.5));
  std::vector<io::EventCrop> crops = chainedCrops(parabola);
  const std::vector<io::EventCrop> second = chainedCrops(zigzag);
  crops.insert(crops.end(), second.begin(), second.end());
  const auto recs = realCropRecordings(crops);
  ASSERT_EQ(recs.size(), 2U);
  EXPECT_EQ(recs[0], std::make_pair(std::size_t(0), std::size_t(20)));
  EXPECT_EQ(recs[1], std::make_pair(std::size_t(20), std::size_t(35)));
  EXPECT_LT(labelTrackResidual(crops, 0, 20), 1e-9);
  // A cubic through alternating neighbours lies on the line: each label is 0.5 px off it, and
  // the fit's own error adds to that.
  EXPECT_GT(labelTrackResidual(crops, 20, 35), 0.5);
  EXPECT_EQ(labelTrackResidual(crops, 20, 25), 0.0);  // too short to fit
  EXPECT_THROW(labelTrackResidual(crops, 30, 40), Error);
  EXPECT_TRUE(realCropRecordings({}).empty());
  // Crops before the first label on the centre form a recording of their own.
  const std::vector<io::EventCrop> cut(crops.begin() + 3, crops.end());
  const auto cut_recs = realCropRecordings(cut);
  ASSERT_EQ(cut_recs.size(), 2U);
  EXPECT_EQ(cut_recs[0], std::make_pair(std::size_t(0), std::size_t(17)));

  // Answers 1 px ahead of the labels in the first recording, 2 px behind in the second; the
  // centroids on the labels.
  RealCropsResult r;
  r.per_crop.resize(crops.size());
  for (std::size_t i = 0; i < crops.size(); ++i) {
    const Vec2 step = crops[i].centre_px - Vec2(31, 31);
    const Vec2 u = step.norm() > 0 ? Vec2(step.normalized()) : Vec2(1, 0);
    const Vec2 answer = crops[i].centre_px + (i < 20 ? 1.0 : -2.0) * u;
    r.per_crop[i].answer.x_px = answer.x();
    r.per_crop[i].answer.y_px = answer.y();
    r.per_crop[i].answer.confidence = i == 25 ? 0.0 : 0.9;  // one miss
    r.per_crop[i].centroid_x_px = crops[i].centre_px.x();
    r.per_crop[i].centroid_y_px = crops[i].centre_px.y();
  }
  const auto by = realCropsByRecording(crops, r);
  ASSERT_EQ(by.size(), 2U);
  EXPECT_EQ(by[0].crops, 20U);
  EXPECT_EQ(by[1].detected, 14U);
  EXPECT_NEAR(by[0].bias.median_along_px, 1.0, 1e-9);
  EXPECT_NEAR(by[1].bias.median_along_px, -2.0, 1e-9);
  EXPECT_NEAR(by[0].median_error_px, 1.0, 1e-9);
  EXPECT_NEAR(by[1].median_error_px, 2.0, 1e-9);
  EXPECT_NEAR(by[1].centroid_bias.median_along_px, 0.0, 1e-12);
  EXPECT_NEAR(by[1].median_step_px.x(), -7.0, 1e-9);
  EXPECT_NEAR(by[0].label_track_residual_px, 0.0, 1e-9);
  // Grouped by direction: the parabola's median step points down-right (9, 5.7), the line's
  // up-left.
  const auto dirs = realCropsByDirection(by);
  ASSERT_EQ(dirs.size(), 2U);
  EXPECT_EQ(dirs[0].direction, "down-right");
  EXPECT_EQ(dirs[1].direction, "up-left");
  EXPECT_EQ(dirs[1].crops, 15U);
  EXPECT_NEAR(dirs[1].bias.median_along_px, -2.0, 1e-9);
  EXPECT_EQ(dirs[1].answered_recordings, 1U);
  // A recording of the same direction without a single answer adds no error of 0 to the medians.
  auto with_silent = by;
  with_silent.push_back(by[1]);
  with_silent.back().detected = 0;
  with_silent.back().median_error_px = 0.0;
  with_silent.back().bias = {};
  const auto dirs2 = realCropsByDirection(with_silent);
  ASSERT_EQ(dirs2.size(), 2U);
  EXPECT_EQ(dirs2[1].recordings, 2U);
  EXPECT_EQ(dirs2[1].answered_recordings, 1U);
  EXPECT_NEAR(dirs2[1].median_error_px, 2.0, 1e-9);
  EXPECT_NEAR(dirs2[1].bias.median_along_px, -2.0, 1e-9);
  EXPECT_EQ(by[0].with_events, 20U);
  EXPECT_EQ(dirs2[1].recordings_with_events, 2U);
  // Nor does a recording without a single event add a centroid offset of 0.
  auto without_events = by;
  without_events.push_back(by[1]);
  without_events.back().with_events = 0;
  without_events.back().centroid_bias = {};
  without_events[1].centroid_bias.median_along_px = 0.5;
  const auto dirs3 = realCropsByDirection(without_events);
  EXPECT_EQ(dirs3[1].recordings_with_events, 1U);
  EXPECT_NEAR(dirs3[1].centroid_bias.median_along_px, 0.5, 1e-12);
  // A recording whose crops hold no event has no centroid statistics.
  auto empty_crops = crops;
  for (std::size_t i = 20; i < empty_crops.size(); ++i) empty_crops[i].active.fill(0);
  EXPECT_EQ(realCropsByRecording(empty_crops, r)[1].with_events, 0U);
  r.per_crop.pop_back();
  EXPECT_THROW(realCropsByRecording(crops, r), Error);
}

// Inside each recording, with its own constant offset removed: an answer that alternates 0.5 px
// either side of a constant offset in one recording and drifts along a ramp in the other, and
// centroids a fixed 2 px below the answers.
TEST(RealCropRecordings, WithinRecordingsRemoveEachRecordingsOffset) {
  std::vector<Vec2> a_track, b_track;
  for (int k = 0; k < 20; ++k) a_track.emplace_back(9.0 * k, 0.0);
  for (int k = 0; k < 21; ++k) b_track.emplace_back(-7.0 * k, -5.0 * k);
  std::vector<io::EventCrop> crops = chainedCrops(a_track);
  const std::vector<io::EventCrop> second = chainedCrops(b_track);
  crops.insert(crops.end(), second.begin(), second.end());
  RealCropsResult r;
  r.per_crop.resize(crops.size());
  for (std::size_t i = 0; i < crops.size(); ++i) {
    const bool first = i < 20;
    const double k = first ? double(i) : double(i - 20);
    // First recording: +3 px in x, then +-0.5 alternating; second: -1 px in y plus a ramp of
    // 0.1 px per crop in x (median offset at the middle crop, k = 10).
    const Vec2 offset = first ? Vec2(3.0 + (i % 2 ? 0.5 : -0.5), 0.0) : Vec2(0.1 * k, -1.0);
    const Vec2 answer = crops[i].centre_px + offset;
    r.per_crop[i].answer.x_px = answer.x();
    r.per_crop[i].answer.y_px = answer.y();
    r.per_crop[i].answer.confidence = 0.9;
    r.per_crop[i].centroid_x_px = answer.x();
    r.per_crop[i].centroid_y_px = answer.y() + 2.0;
  }
  const RealCropSpread s = realCropsWithinRecordings(crops, r);
  EXPECT_EQ(s.crops, 41U);
  // Distances from each recording's median: 0.5 for all of the first; |0.1 (k - 10)| for the
  // second, k = 0 ... 20; pooled: 20 at 0.5, 21 at 0 ... 1 (0.5 among them): the median is 0.5.
  EXPECT_NEAR(s.answer_label_px, 0.5, 1e-9);
  EXPECT_NEAR(s.centroid_label_px, 0.5, 1e-9);  // the same offsets, shifted by a constant
  EXPECT_NEAR(s.answer_centroid_px, 0.0, 1e-9);
  // Lag-1 products: the alternating part gives -0.25 per pair (19 pairs, 20 squares of 0.25),
  // the ramp sum_k 0.01 (k - 10) (k - 11) over k = 1..20 against sum_k 0.01 (k - 10)^2.
  double ramp_num = 0.0, ramp_den = 0.0;
  for (int k = 0; k <= 20; ++k) {
    ramp_den += 0.01 * (k - 10) * (k - 10);
    if (k > 0) ramp_num += 0.01 * (k - 10) * (k - 11);
  }
  EXPECT_NEAR(s.answer_label_lag1, (-19 * 0.25 + ramp_num) / (20 * 0.25 + ramp_den), 1e-9);
  // Alone, an alternating offset is anti-correlated and a ramp nearly fully correlated.
  const std::vector<io::EventCrop> only_a(crops.begin(), crops.begin() + 20);
  RealCropsResult ra;
  ra.per_crop.assign(r.per_crop.begin(), r.per_crop.begin() + 20);
  EXPECT_NEAR(realCropsWithinRecordings(only_a, ra).answer_label_lag1, -19.0 / 20.0, 1e-9);
  const std::vector<io::EventCrop> only_b(crops.begin() + 20, crops.end());
  RealCropsResult rb;
  rb.per_crop.assign(r.per_crop.begin() + 20, r.per_crop.end());
  const double ramp_lag1 = realCropsWithinRecordings(only_b, rb).answer_label_lag1;
  EXPECT_NEAR(ramp_lag1, ramp_num / ramp_den, 1e-9);
  EXPECT_GT(ramp_lag1, 0.8);
  ra.per_crop.pop_back();
  EXPECT_THROW(realCropsWithinRecordings(only_a, ra), Error);
}

TEST(RealCropRecordings, ImageDirectionsNameTheEightSectors) {
  EXPECT_EQ(imageDirection({5, 0.5}), "right");
  EXPECT_EQ(imageDirection({-7, -5}), "up-left");
  EXPECT_EQ(imageDirection({0, 3}), "down");  // y points down in the image
  EXPECT_EQ(imageDirection({-1, 0.1}), "left");
  EXPECT_EQ(imageDirection({1, -1}), "up-right");
  EXPECT_EQ(imageDirection({0, 0}), "none");
}

/// A window whose true ball sits at (100, 50) moving at vx px/ms, answered dx px off in x.
DetectorWindow windowAlongX(double vx, bool visible, bool detected, double dx) {
  DetectorWindow w;
  w.visible = visible;
  w.detected = detected;
  w.truth.x_px = 100;
  w.truth.y_px = 50;
  w.truth.vx_px_per_ms = vx;
  w.answer.x_px = 100 + dx;
  w.answer.y_px = 50;
  return w;
}

// Windows grouped by the ball's true image speed: rates, errors and angles per bin.
TEST(DetectorEvalStats, BySpeedGroupsTheWindowsByTheTrueImageSpeed) {
  const auto window = [](double vx, bool visible, bool detected, double dx, double avx,
                         double avy) {
    DetectorWindow w = windowAlongX(vx, visible, detected, dx);
    w.answer.vx_px_per_ms = avx;
    w.answer.vy_px_per_ms = avy;
    w.answer.confidence = detected ? 0.9F : 0.0F;
    return w;
  };
  const std::vector<DetectorWindow> windows{
      window(0.1, true, false, 0, 0, 0),     // slow, missed
      window(0.2, true, true, 1.0, 0, 0.2),  // slow, found; too slow for an angle
      window(2.0, true, true, 0.5, 1, 1),    // fast, 45 deg off
      window(-4.0, true, true, 0.3, -1, 0),  // fastest bin, on the truth's direction
      window(5.0, false, false, 0, 0, 0)};   // no visible ball: in no bin
  const auto bins = bySpeed(windows, {0.0, 1.0, 3.0}, 0.5);
  ASSERT_EQ(bins.size(), 3U);
  EXPECT_EQ(bins[0].visible, 2U);
  EXPECT_EQ(bins[0].detected, 1U);
  EXPECT_DOUBLE_EQ(bins[0].detectionRate(), 0.5);
  EXPECT_NEAR(bins[0].error_px.mean, 1.0, 1e-12);
  EXPECT_EQ(bins[0].angle_error_deg.n, 0U);
  EXPECT_EQ(bins[1].visible, 1U);
  EXPECT_NEAR(bins[1].angle_error_deg.mean, 45.0, 1e-9);
  EXPECT_NEAR(bins[1].median_along_px, 0.5, 1e-12);   // 0.5 px ahead of a ball moving +x
  EXPECT_NEAR(bins[2].median_along_px, -0.3, 1e-12);  // 0.3 px behind a ball moving -x
  EXPECT_EQ(bins[0].median_along_px, 0.0);            // too slow for a direction
  EXPECT_EQ(bins[2].visible, 1U);
  EXPECT_NEAR(bins[2].angle_error_deg.mean, 0.0, 1e-6);
  EXPECT_NEAR(bins[2].error_px.mean, 0.3, 1e-12);
  EXPECT_TRUE(std::isinf(bins[2].max_px_per_ms));
  EXPECT_DOUBLE_EQ(bins[1].max_px_per_ms, 3.0);
  EXPECT_THROW(bySpeed(windows, {0.5, 1.0}), Error);
  EXPECT_THROW(bySpeed(windows, {0.0, 1.0, 1.0}), Error);

  // Per camera: the windows of each camera name, over recordings, binned alone.
  std::vector<DetectorWindow> two = windows;
  for (std::size_t i = 0; i < two.size(); ++i)
    two[i].camera = (i % 2 ? "rally_00001/" : "rally_00000/") + std::string(i < 3 ? "a" : "b");
  const auto per = bySpeedPerCamera(two, {0.0, 1.0, 3.0}, 0.5);
  ASSERT_EQ(per.size(), 2U);
  const auto& a = per.at("a");
  const auto& b = per.at("b");
  EXPECT_EQ(a[0].visible, 2U);  // windows 0 and 1, from two recordings
  EXPECT_EQ(a[1].visible, 1U);
  EXPECT_EQ(a[2].visible, 0U);
  EXPECT_EQ(b[2].visible, 1U);
  EXPECT_NEAR(b[2].median_along_px, -0.3, 1e-12);
  EXPECT_NEAR(a[1].median_along_px, 0.5, 1e-12);
}

// Events on the ball's path: inside the radius (plus margin) of the swept segment, counted;
// their centroid from the ball's end position, along and across the motion.
TEST(DetectorEvalStats, BallPathEventsCountTheSweptDiscAndPlaceTheirCentroid) {
  detect::BallTarget ball;
  ball.x_px = 100.5;  // the centre of pixel (100, 50): truth positions put pixel centres at +0.5
  ball.y_px = 50.5;
  ball.r_px = 4;
  ball.vx_px_per_ms = 2;  // 10 px to the right over a 5 ms window: the path runs from pixel 90
  std::vector<Event> ev;
  const auto add = [&](int x, int y) {
    ev.push_back({TimeUs(ev.size()), std::uint16_t(x), std::uint16_t(y), 1});
  };
  add(100, 50);  // at the end position
  add(90, 50);   // at the start position
  add(95, 55);   // 5 px off the path's middle: within 4 + 1
  add(95, 56);   // 6 px off: outside
  add(106, 50);  // 6 px ahead of the end: outside
  add(85, 50);   // 5 px behind the start: within 4 + 1
  add(300, 300);
  const BallPathEvents p = ballPathEvents(ev, ball, 5.0);
  EXPECT_EQ(p.events, 4U);
  // Centroid of (0,0), (-10,0), (-5,5), (-15,0) from the end: (-7.5, 1.25); y down, motion +x,
  // so +y is to the right of the motion.
  EXPECT_NEAR(p.centroid_along_px, -7.5, 1e-12);
  EXPECT_NEAR(p.centroid_across_px, 1.25, 1e-12);
  EXPECT_EQ(ballPathEvents(ev, ball, 5.0, 0.0).events, 2U);  // (95,55) and (85,50) need the margin
  // The same geometry moving -y (up in the image): along and across turn with it.
  detect::BallTarget up = ball;
  up.vx_px_per_ms = 0;
  up.vy_px_per_ms = -2;
  std::vector<Event> ev_up;
  for (const auto& e : ev)
    ev_up.push_back({e.t_us, std::uint16_t(100 + (e.y - 50)), std::uint16_t(50 - (e.x - 100)), 1});
  const BallPathEvents q = ballPathEvents(ev_up, up, 5.0);
  EXPECT_EQ(q.events, 4U);
  EXPECT_NEAR(q.centroid_along_px, -7.5, 1e-12);
  EXPECT_NEAR(q.centroid_across_px, 1.25, 1e-12);
  // A ball at rest: the disc only, no direction.
  detect::BallTarget rest = ball;
  rest.vx_px_per_ms = 0;
  const BallPathEvents r = ballPathEvents(ev, rest, 5.0);
  EXPECT_EQ(r.events, 1U);
  EXPECT_EQ(r.centroid_along_px, 0.0);
  detect::BallTarget none;
  EXPECT_EQ(ballPathEvents(ev, none, 5.0).events, 0U);
}

TEST(DetectorEvalStats, ByBallEventsSplitsEachSpeedBinByThePathEvents) {
  const auto window = [](double vx, std::size_t events, bool detected, double dx, double cen) {
    DetectorWindow w = windowAlongX(vx, true, detected, dx);
    w.ball.events = events;
    w.ball.centroid_along_px = cen;
    return w;
  };
  std::vector<DetectorWindow> windows{
      window(2.0, 50, true, 0.4, -3), window(2.0, 60, true, -0.2, -4),
      window(2.0, 60, false, 0, -5), window(2.0, 500, true, 0.1, -6),
      window(0.1, 10, true, 1.0, -1)};
  DetectorWindow hidden = window(2.0, 50, false, 0, 0);
  hidden.visible = false;
  windows.push_back(hidden);
  const auto cells = byBallEvents(windows, {0.0, 1.0}, {0, 100}, 0.5);
  ASSERT_EQ(cells.size(), 3U);  // (slow, < 100), (fast, < 100), (fast, >= 100)
  EXPECT_EQ(cells[0].visible, 1U);
  EXPECT_EQ(cells[0].median_along_px, 0.0);  // too slow for a direction
  EXPECT_EQ(cells[0].median_centroid_along_px, 0.0);
  EXPECT_EQ(cells[0].along_n, 0U);  // so the tables print "-", not +0.00
  EXPECT_EQ(cells[0].centroid_n, 0U);
  EXPECT_EQ(cells[1].along_n, 2U);     // the two detected windows
  EXPECT_EQ(cells[1].centroid_n, 3U);  // every window with path events
  EXPECT_DOUBLE_EQ(cells[1].min_px_per_ms, 1.0);
  EXPECT_EQ(cells[1].max_events, 100U);
  EXPECT_EQ(cells[1].visible, 3U);
  EXPECT_EQ(cells[1].detected, 2U);
  EXPECT_NEAR(cells[1].error_px.mean, 0.3, 1e-12);
  EXPECT_NEAR(cells[1].median_centroid_along_px, -4.0, 1e-12);  // over all three windows
  EXPECT_EQ(cells[2].min_events, 100U);
  EXPECT_EQ(cells[2].max_events, std::numeric_limits<std::size_t>::max());
  EXPECT_NEAR(cells[2].median_along_px, 0.1, 1e-12);
  EXPECT_THROW(byBallEvents(windows, {0.0, 1.0}, {10, 100}), Error);
  EXPECT_THROW(byBallEvents(windows, {0.0, 1.0}, {0, 100, 100}), Error);
  EXPECT_THROW(byBallEvents(windows, {0.5, 1.0}, {0, 100}), Error);
}

// Windows grouped by the direction of the ball's image motion (x right, y down): the answers'
// offsets along and across each direction, the sector boundaries and the slow windows left out.
TEST(DetectorEvalStats, ByDirectionSplitsTheMovingWindowsByTheImageDirection) {
  // A ball at (100, 50) moving at `speed` px/ms towards `deg` (0 right, 90 down); the answer
  // `along` ahead of it and `across` to the right of its motion.
  const auto window = [](double deg, double speed, bool detected, double along, double across) {
    const double a = deg * std::numbers::pi / 180.0, ux = std::cos(a), uy = std::sin(a);
    DetectorWindow w = windowAlongX(0, true, detected, 0);
    w.truth.vx_px_per_ms = speed * ux;
    w.truth.vy_px_per_ms = speed * uy;
    w.answer.x_px = 100 + along * ux - across * uy;
    w.answer.y_px = 50 + along * uy + across * ux;
    w.ball.events = 300;
    w.ball.centroid_along_px = -2.0 - along;
    return w;
  };
  std::vector<DetectorWindow> windows{
      window(0, 2.0, true, 0.4, 0.0),      // right
      window(20, 2.0, true, 0.2, 0.3),     // right (within 22.5 deg)
      window(-20, 2.0, false, 0, 0),       // right, missed
      window(90, 2.0, true, -0.6, 0.1),    // down: lagging
      window(100, 2.0, true, -0.8, -0.1),  // down
      window(23, 2.0, true, 1.0, 0.0),     // down-right: past the right sector's edge
      window(180, 0.3, true, 5.0, 5.0),    // too slow for a direction
      window(270, 4.0, true, 0.5, 0.0)};   // up, the last speed bin
  DetectorWindow hidden = window(0, 2.0, false, 0, 0);
  hidden.visible = false;
  windows.push_back(hidden);
  const auto cells = byDirection(windows, {0.0, 3.0}, 8, 0.5);
  ASSERT_EQ(cells.size(), 4U);  // (slow bin: right, down-right, down), (fast bin: up)
  EXPECT_EQ(cells[0].sector, 0);
  EXPECT_EQ(directionName(cells[0], 8), "right");
  EXPECT_EQ(cells[0].visible, 3U);
  EXPECT_EQ(cells[0].detected, 2U);
  EXPECT_NEAR(cells[0].along_px.mean, 0.3, 1e-12);
  EXPECT_NEAR(cells[0].along_px.std, 0.1, 1e-12);
  EXPECT_NEAR(cells[0].across_px.mean, 0.15, 1e-12);
  EXPECT_NEAR(cells[0].error_px.mean, 0.5 * (0.4 + std::hypot(0.2, 0.3)), 1e-12);
  EXPECT_NEAR(cells[0].median_centroid_along_px, -2.2, 1e-12);  // over all three windows
  EXPECT_EQ(cells[0].centroid_n, 3U);
  EXPECT_EQ(directionName(cells[1], 8), "down-right");
  EXPECT_NEAR(cells[1].along_px.mean, 1.0, 1e-12);
  EXPECT_EQ(directionName(cells[2], 8), "down");
  EXPECT_DOUBLE_EQ(cells[2].centre_deg, 90.0);
  EXPECT_NEAR(cells[2].along_px.mean, -0.7, 1e-12);
  EXPECT_NEAR(cells[2].across_px.mean, 0.0, 1e-12);
  EXPECT_EQ(directionName(cells[3], 8), "up");
  EXPECT_DOUBLE_EQ(cells[3].min_px_per_ms, 3.0);
  EXPECT_TRUE(std::isinf(cells[3].max_px_per_ms));
  EXPECT_NEAR(cells[3].along_px.mean, 0.5, 1e-12);
  // Four sectors: right covers -45 to 45 deg; other counts are named by their centres.
  const auto four = byDirection(windows, {0.0}, 4, 0.5);
  ASSERT_EQ(four.size(), 3U);
  EXPECT_EQ(four[0].visible, 4U);
  EXPECT_EQ(directionName(four[1], 4), "90 deg");
  EXPECT_EQ(four[2].visible, 1U);
  EXPECT_THROW(byDirection(windows, {0.0, 3.0}, 0), Error);
  EXPECT_THROW(byDirection(windows, {0.0, 3.0}, 361), Error);
  EXPECT_THROW(byDirection(windows, {0.5, 3.0}), Error);
  EXPECT_THROW(byDirection(windows, {0.0, 3.0}, 8, 0.0), Error);
}

TEST(DetectorEval, BadRequestsAreErrors) {
  detect::ModelConfig mc;
  mc.width = 0.125;
  detect::Detector model(mc, 1);
  DetectorEvalConfig cfg;
  cfg.crop_px = 90;  // not a multiple of 16
  EXPECT_THROW(evaluateDetector(model, {"/nonexistent"}, cfg), Error);
  cfg.crop_px = 96;
  EXPECT_THROW(evaluateDetector(model, {}, cfg), Error);
  EXPECT_THROW(evaluateDetector(model, {"/nonexistent/rally_00000"}, cfg), Error);
}

CameraDraw drawOf(const std::string& lab, double error_px, std::size_t detected, double contrast,
                  double cutoff_hz) {
  CameraDraw c;
  c.lab = lab;
  c.camera = "rally/cam";
  c.metrics.detected = detected;
  c.metrics.error_px.mean = error_px;
  c.contrast = contrast;
  c.cutoff_hz = cutoff_hz;
  return c;
}

// Errors made exactly by the fit's model give back its coefficients, whatever the weights.
TEST(DrawFit, RecoversTheCoefficientsOfAnExactModel) {
  std::vector<CameraDraw> cams;
  for (int i = 0; i < 12; ++i) {
    const std::string lab = i % 2 ? "B" : "A";
    const double contrast = 0.3 + 0.02 * i;
    const double cutoff = 150.0 + 60.0 * ((i * 7) % 12);
    CameraDraw c = drawOf(lab, 0, std::size_t(100 + 37 * i), contrast, cutoff);
    c.metrics.error_px.mean = 0.2 + (lab == "B" ? 0.15 : 0.0) + 0.8 * contrast + 0.25 * c.lagMs();
    cams.push_back(c);
  }
  const DrawFit fit = fitErrorOnDraws(cams);
  EXPECT_EQ(fit.reference_lab, "A");
  EXPECT_EQ(fit.cameras, 12U);
  ASSERT_EQ(fit.terms.size(), 4U);
  EXPECT_EQ(fit.terms[1].name, "lab B");
  EXPECT_NEAR(fit.terms[0].coefficient, 0.2, 1e-9);
  EXPECT_NEAR(fit.terms[1].coefficient, 0.15, 1e-9);
  EXPECT_NEAR(fit.terms[2].coefficient, 0.8, 1e-9);
  EXPECT_NEAR(fit.terms[3].coefficient, 0.25, 1e-9);
  EXPECT_NEAR(fit.r2, 1.0, 1e-9);
  for (const auto& t : fit.terms) EXPECT_LT(t.std_error, 1e-6);
  // The lag of a first-order low-pass: 1 / (2 pi f).
  EXPECT_NEAR(cams[0].lagMs(), 1e3 / (2 * std::numbers::pi * cams[0].cutoff_hz), 1e-12);
  // Noise on the errors: the same coefficients within a few standard errors, R^2 below 1.
  for (std::size_t i = 0; i < cams.size(); ++i)
    cams[i].metrics.error_px.mean += (i % 3 == 0 ? 0.02 : -0.01);
  const DrawFit noisy = fitErrorOnDraws(cams);
  EXPECT_LT(noisy.r2, 1.0);
  EXPECT_GT(noisy.terms[1].std_error, 0.0);
  EXPECT_NEAR(noisy.terms[1].coefficient, 0.15, 4 * noisy.terms[1].std_error + 1e-3);
  // A camera without detections does not count.
  cams.push_back(drawOf("C", 5.0, 0, 0.4, 300));
  EXPECT_EQ(fitErrorOnDraws(cams).terms.size(), 4U);
}

TEST(DrawFit, RefusesTooFewCamerasOrDrawsThatCannotSeparateTheTerms) {
  std::vector<CameraDraw> cams{drawOf("A", 0.5, 10, 0.3, 200), drawOf("B", 0.6, 10, 0.4, 300),
                               drawOf("A", 0.55, 10, 0.5, 400), drawOf("B", 0.7, 10, 0.35, 500)};
  EXPECT_THROW(fitErrorOnDraws(cams), Error);  // 4 cameras for 4 terms
  EXPECT_THROW(fitErrorOnDraws({}), Error);
  std::vector<CameraDraw> same;
  for (int i = 0; i < 8; ++i)
    same.push_back(drawOf(i % 2 ? "B" : "A", 0.5 + 0.01 * i, 10, 0.4, 100.0 + 50 * i));
  EXPECT_THROW(fitErrorOnDraws(same), Error);  // one contrast: the intercept and it are one term
}

// The evaluation's cameras joined with the sensor parameters their recording was made with.
TEST(DetectorEval, CameraDrawsAreTheRecordingsSensors) {
  detect::ModelConfig mc;
  mc.width = 0.125;
  detect::Detector model(mc, 1);
  const test_support::TempDir tmp_dir("camera_draws");
  const fs::path dir =
      test_support::writeShortRecording(tmp_dir.path(), "elite", 4244, {"ev_a1"}, 0.1);
  DetectorEvalConfig cfg;
  cfg.period_us = 20000;
  const DetectorEvalResult r = evaluateDetector(model, {dir}, cfg);
  const auto draws = cameraDraws("A", r, {dir});
  ASSERT_EQ(draws.size(), 1U);
  const auto info = sim::readRecordingInfo(dir);
  const sim::EventSensorConfig& s = info.event_sensors.at(0).value();
  EXPECT_EQ(draws[0].lab, "A");
  EXPECT_EQ(draws[0].camera, "rally_00000/ev_a1");
  EXPECT_DOUBLE_EQ(draws[0].contrast, 0.5 * (s.contrast_on + s.contrast_off));
  EXPECT_DOUBLE_EQ(draws[0].cutoff_hz, s.cutoff_hz);
  EXPECT_DOUBLE_EQ(draws[0].refractory_us, double(s.refractory_us));
  EXPECT_EQ(draws[0].metrics.windows, r.per_recording.at(0).second.windows);
  // Two recordings of one name (rally_00000 of two data sets): each camera named by its parent
  // folder too, and joined with its own recording's sensor; a trailing separator changes nothing.
  {
    const test_support::TempDir tmp_twin("camera_draws_twin");
    const fs::path twin =
        test_support::writeShortRecording(tmp_twin.path(), "elite", 4246, {"ev_a1"}, 0.1);
    ASSERT_EQ(twin.filename(), dir.filename());
    const DetectorEvalResult both = evaluateDetector(model, {dir, twin}, cfg);
    const auto d2 = cameraDraws("A", both, {dir, twin});
    ASSERT_EQ(d2.size(), 2U);
    EXPECT_NE(d2[0].camera, d2[1].camera);
    EXPECT_EQ(d2[0].camera,
              (dir.parent_path().filename() / dir.filename()).generic_string() + "/ev_a1");
    const auto twin_sensor = sim::readRecordingInfo(twin).event_sensors.at(0).value();
    EXPECT_DOUBLE_EQ(d2[0].cutoff_hz, s.cutoff_hz);
    EXPECT_DOUBLE_EQ(d2[1].cutoff_hz, twin_sensor.cutoff_hz);
    EXPECT_NE(s.cutoff_hz, twin_sensor.cutoff_hz);
    const fs::path slash = dir.string() + "/";
    EXPECT_EQ(evaluateDetector(model, {slash}, cfg).per_recording.at(0).first, "rally_00000/ev_a1");
  }
  // Recordings other than those evaluated: an error naming the camera.
  const test_support::TempDir tmp_other("camera_draws_other");
  const fs::path other =
      test_support::writeShortRecording(tmp_other.path(), "elite", 4245, {"ev_b1"}, 0.1);
  EXPECT_THROW(cameraDraws("A", r, {other}), Error);
  // A recording whose recording.yaml does not say how its sensor was drawn: an error.
  std::ifstream in(dir / "recording.yaml");
  std::ostringstream kept;
  for (std::string line; std::getline(in, line);)
    if (line.find("sensor:") == std::string::npos && line.rfind("      ", 0) != 0)
      kept << line << "\n";
  in.close();
  std::ofstream(dir / "recording.yaml") << kept.str();
  EXPECT_THROW(cameraDraws("A", r, {dir}), Error);
}

// The shipped surface model on a short simulated recording (a seed no training set uses),
// scored against the exact truth in crop mode.
TEST(ShippedModel, FindsTheBallInASimulatedRecording) {
  const fs::path model_file = kModels / "ball_w025.pt";
  ASSERT_TRUE(fs::exists(model_file)) << model_file;
  detect::Detector model(model_file);
  detect::setTorchThreads(2);
  const test_support::TempDir tmp_dir("shipped_model");
  const fs::path dir =
      test_support::writeShortRecording(tmp_dir.path(), "elite", 4242, {"ev_a1"}, 0.4);
  DetectorEvalConfig cfg;
  cfg.period_us = 5000;
  const DetectorEvalResult r = evaluateDetector(model, {dir}, cfg);
  ASSERT_GT(r.all.visible, 20U);
  EXPECT_GT(r.all.detectionRate(), 0.85);
  EXPECT_LT(r.all.error_px.mean, 1.5);
  EXPECT_GT(r.all.iou.mean, 0.6);
  EXPECT_EQ(r.all.visible + r.all.absent, r.all.windows);
  // One record per window, agreeing with the counts.
  ASSERT_EQ(r.windows.size(), r.all.windows);
  std::size_t detected = 0, ball_events = 0;
  for (const auto& w : r.windows) {
    detected += w.detected ? 1 : 0;
    EXPECT_LE(w.ball.events, w.events);
    if (!w.visible) {
      EXPECT_EQ(w.ball.events, 0U);
    }
    ball_events += w.ball.events;
    if (w.detected) {
      EXPECT_GE(w.answer.confidence, cfg.threshold);
    }
  }
  EXPECT_EQ(detected, r.all.detected);
  EXPECT_GT(ball_events, 20 * r.all.visible);  // a moving ball leaves a trail of events
  // The OpenCV backend runs the same weights: the same windows and the same scores.
  model.setBackend(detect::Backend::OpenCv);
  const DetectorEvalResult cv = evaluateDetector(model, {dir}, cfg);
  EXPECT_EQ(cv.all.windows, r.all.windows);
  EXPECT_EQ(cv.all.visible, r.all.visible);
  EXPECT_NEAR(double(cv.all.detected), double(r.all.detected), 1.0);
  EXPECT_NEAR(cv.all.error_px.mean, r.all.error_px.mean, 0.01);
  EXPECT_NEAR(cv.all.iou.mean, r.all.iou.mean, 0.001);
}

// The shipped model's detections in two cameras, triangulated and tracked, against the 3D truth.
TEST(ShippedModel, GivesTheTrackerMillimetreMeasurements) {
  detect::Detector model(kModels / "ball_w025.pt");
  const test_support::TempDir tmp_dir("detector_tracking");
  const fs::path dir =
      test_support::writeShortRecording(tmp_dir.path(), "elite", 4243, {"ev_a1", "ev_b1"}, 0.3);
  const DetectorTrackingResult r = evaluateDetectorTracking(model, dir, DetectorTrackingConfig{});
  ASSERT_GT(r.ticks, 50U);
  EXPECT_GT(r.measured, r.ticks / 2);
  EXPECT_LT(r.median_position_error_mm, 10.0);
  EXPECT_GT(r.tracked_position_error_mm.n, 0U);
  EXPECT_LT(r.tracked_velocity_error_mps.mean, 1.0);
  EXPECT_EQ(r.searches, 0U);
  // Closed loop: the crops follow the tracker's prediction, found first by a full-frame search.
  DetectorTrackingConfig loop;
  loop.placement = CropPlacement::Tracker;
  const DetectorTrackingResult c = evaluateDetectorTracking(model, dir, loop);
  EXPECT_EQ(c.ticks, r.ticks);
  EXPECT_GE(c.searches, 1U);
  EXPECT_GT(c.measured, r.ticks / 2);
  EXPECT_LT(c.median_position_error_mm, 10.0);
  EXPECT_LT(c.tracked_velocity_error_mps.mean, 1.0);
  EXPECT_EQ(parseCropPlacement("tracker"), CropPlacement::Tracker);
  EXPECT_THROW(parseCropPlacement("oracle"), Error);
}

// Bounces predicted from the detector's own measurements, beside the stand-in on the same bounces.
TEST(DetectorBounces, PredictsTheBouncesOfARecordingFromTheDetectorsMeasurements) {
  detect::Detector model(kModels / "ball_w025.pt");
  const test_support::TempDir tmp_dir("detector_bounces");
  const fs::path dir =
      test_support::writeShortRecording(tmp_dir.path(), "elite", 4243, {"ev_a1", "ev_b1"}, 0.85);
  DetectorBounceConfig cfg;
  cfg.init_ms = {10};
  cfg.horizons_ms = {20};
  cfg.rate_divisors = {2};  // 200 Hz
  cfg.rate_study_init_ms = 10;
  cfg.rate_study_horizon_ms = 20;
  // The segments are the truth's table bounces with at least init + horizon + 2 ms of flight.
  const auto contacts = sim::readTruthContacts(dir);
  std::size_t expected = 0;
  for (std::size_t k = 1; k < contacts.size(); ++k)
    expected += contacts[k].type == physics::ContactType::Table &&
                contacts[k].t_us - contacts[k - 1].t_us >= 32000;
  ASSERT_GT(expected, 0U) << "the recording should hold the serve's first bounce";
  const DetectorBounceResult r = evaluateDetectorBounces(model, {dir}, cfg);
  EXPECT_EQ(r.segments, expected);
  EXPECT_DOUBLE_EQ(r.min_flight_ms, 32.0);
  EXPECT_GT(r.measurements, 100U);
  EXPECT_LT(r.median_position_error_mm, 10.0);
  ASSERT_EQ(r.table.size(), std::size_t(kDetectorBounceSources));
  for (int s = 0; s < kDetectorBounceSources; ++s) {
    const BounceErrors& b = r.table[std::size_t(s)][0][0];
    EXPECT_EQ(b.n + b.failed, int(expected)) << toString(DetectorBounceSource(s));
    EXPECT_GT(b.n, 0) << toString(DetectorBounceSource(s));
    // 20 ms ahead the bounce point is known to a few centimetres and milliseconds.
    EXPECT_LT(b.error_cm_mean, 5.0) << toString(DetectorBounceSource(s));
    EXPECT_LT(std::abs(b.dt_ms_mean), 5.0) << toString(DetectorBounceSource(s));
  }
  ASSERT_EQ(r.rates.size(), 1U);
  EXPECT_DOUBLE_EQ(r.rates[0].rate_hz, 200.0);
  for (const BounceErrors& b : r.rates[0].errors) {
    EXPECT_EQ(b.n + b.failed, int(expected));
    EXPECT_LT(b.error_cm_mean, 5.0);
  }
  // A horizon no flight in the recording is long enough for.
  cfg.horizons_ms = {900};
  EXPECT_THROW(evaluateDetectorBounces(model, {dir}, cfg), Error);
}

// The shipped real-crop model on simulated crops of a seed it was not trained on, and on the
// real crops when they are there.
TEST(ShippedModel, LocatesTheBallInCropsOfTheRealRepresentation) {
  const fs::path model_file = kModels / "real_crops_w025.pt";
  ASSERT_TRUE(fs::exists(model_file)) << model_file;
  detect::Detector model(model_file);
  // The settings it was trained with (models/README.md): a plain ball, thresholds 0.22 to 0.38.
  SimCropOptions o = realCropsCalibration();
  o.samples = 150;
  o.seed = 777;
  o.randomise_sensor = true;
  o.look.ball_dots = false;
  o.ranges.contrast_lo = 0.22;
  o.ranges.contrast_hi = 0.38;
  std::vector<io::EventCrop> crops;
  for (const SimCrop& c : simulateCrops(o)) crops.push_back(c.crop);
  const RealCropsResult sim = evaluateRealCrops(model, crops);
  EXPECT_GT(sim.detectionRate(), 0.9);
  EXPECT_LT(sim.median_error_px, 1.5);
  EXPECT_LT(sim.median_error_px, sim.centroid_median_error_px);
  // Nearly unbiased on the simulated crops, in the image and along the motion (the shipped model
  // answers +0.2 to +0.3 px off in x there: models/README.md).
  EXPECT_LT(sim.bias.median_offset_px.norm(), 0.4);
  EXPECT_LT(std::abs(sim.bias.median_along_px), 0.3);
  EXPECT_LT(std::abs(sim.bias.median_across_px), 0.3);
  // The OpenCV backend, on the same weights, gives each crop the same answer.
  model.setBackend(detect::Backend::OpenCv);
  const RealCropsResult cv = evaluateRealCrops(model, crops);
  ASSERT_EQ(cv.per_crop.size(), sim.per_crop.size());
  for (std::size_t i = 0; i < cv.per_crop.size(); ++i) {
    const detect::Detection &a = sim.per_crop[i].answer, &b = cv.per_crop[i].answer;
    EXPECT_NEAR(b.confidence, a.confidence, 1e-3) << "crop " << i;
    if (a.confidence < 0.1 || b.confidence < 0.1) continue;
    EXPECT_NEAR(b.x_px, a.x_px, 1e-3) << "crop " << i;
    EXPECT_NEAR(b.y_px, a.y_px, 1e-3) << "crop " << i;
    EXPECT_NEAR(b.r_px, a.r_px, 1e-3) << "crop " << i;
  }
  model.setBackend(detect::Backend::LibTorch);
  const fs::path real = fs::path(RALLIES_SHARED_DIR) / "data/real/tuebingen-event-crops";
  if (!fs::exists(real / "crops.bin")) GTEST_SKIP() << "no real crops at " << real;
  const auto real_crops = io::readEventCrops(real);
  const RealCropsResult r = evaluateRealCrops(model, real_crops);
  // On the real crops the model finds the ball and is better than the centroid (2.5 against
  // 2.9 px median; docs/results.md, "Detector on the real crops"): a guard against regressions,
  // not the target (<= 1.5 px).
  EXPECT_GT(r.detectionRate(), 0.9);
  EXPECT_LT(r.median_error_px, 0.95 * r.centroid_median_error_px);
  // With the label at the window's middle (realCropsCalibration's label lag), the answers are
  // not biased along the motion (the crop centre is the previous label).
  std::vector<double> along;
  for (std::size_t i = 0; i < real_crops.size(); ++i) {
    const Vec2 label = real_crops[i].centre_px, step = label - Vec2(31, 31);
    const auto& a = r.per_crop[i].answer;
    if (step.norm() < 3.0 || a.confidence < 0.1) continue;
    along.push_back((Vec2(a.x_px, a.y_px) - label).dot(step.normalized()));
  }
  ASSERT_GT(along.size(), 1000U);
  EXPECT_LT(std::abs(medianOf(along)), 0.5);
  EXPECT_NEAR(r.bias.median_along_px, medianOf(along), 1e-9);
}

}  // namespace
}  // namespace rallies::eval
