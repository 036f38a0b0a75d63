// Simulated event crops: camera distance, the ball near the crop centre, determinism.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include <gtest/gtest.h>

#include "rallies/core/camera.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"
#include "rallies/eval/crop_figure.hpp"
#include "rallies/eval/crop_stats.hpp"
#include "rallies/eval/sim_crops.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::eval {
namespace {

TEST(SimCrops, CameraDistanceGivesTheRadius) {
  const double d = cameraDistance(850.0, 8.0, kBallRadiusM);
  EXPECT_NEAR(d, 2.125, 0.001);
  CameraModel cam;
  cam.width_px = cam.height_px = 100;
  cam.fx_px = cam.fy_px = 850.0;
  cam.cx_px = cam.cy_px = 50.0;
  cam.world_from_camera = lookAt(Vec3(0, 0, d), Vec3::Zero(), Vec3::UnitX());
  EXPECT_NEAR(apparentRadius(cam, Vec3::Zero(), kBallRadiusM), 8.0, 1e-9);
}

// Balls at the net's top at the label time mostly meet it on their way there (not those that
// fly along it, already touching it where they start), and the crops count the contacts; balls
// high over the table meet nothing.
TEST(SimCrops, CountTheContactsOfTheirFlights) {
  SimCropOptions o;
  o.samples = 8;
  o.seed = 3;
  o.ball_x_max_m = 0.005;
  o.height_min_m = 0.16;
  o.height_max_m = 0.165;
  int met = 0;
  for (const auto& s : simulateCrops(o)) met += s.contacts > 0;
  EXPECT_GE(met, 3);
  o.ball_x_max_m = 1.0;
  o.height_min_m = o.height_max_m = 0.4;
  for (const auto& s : simulateCrops(o)) EXPECT_EQ(s.contacts, 0u);
}

TEST(SimCrops, TheBallIsNearTheCentreAndMakesEvents) {
  SimCropOptions o;
  o.samples = 3;
  o.seed = 7;
  o.warmup_us = 4000;
  const auto crops = simulateCrops(o);
  ASSERT_EQ(crops.size(), 3u);
  for (const auto& s : crops) {
    // Moved from the crop centre by what the ball travels in a label interval (1 ms).
    const double offset = (s.crop.centre_px - Vec2(31, 31)).norm();
    EXPECT_LT(offset, s.image_speed_px_per_ms * 1.0 + 1.0);
    EXPECT_GT(s.speed_mps, 2.9);
    EXPECT_LT(s.speed_mps, 10.2);
    EXPECT_NEAR(s.radius_px, 8.0, 0.3);
    const CropStats st = cropStats(s.crop);
    EXPECT_GT(st.active_px, 30);
    // The events are the ball's: nearly all within a few radii of it.
    int near = 0;
    for (int r = 0; r < io::kCropSizePx; ++r) {
      for (int c = 0; c < io::kCropSizePx; ++c) {
        near += s.crop.at(c, r) && (Vec2(c, r) - s.crop.centre_px).norm() < 24.0;
      }
    }
    EXPECT_GE(near, st.active_px - 3);
    ASSERT_TRUE(st.inside_share);
    EXPECT_GT(*st.inside_share, 0.3);
  }
  // A sample does not depend on how many are drawn.
  const SimCrop again = simulateCrop(o, 2);
  EXPECT_EQ(again.crop.active, crops[2].crop.active);
  EXPECT_EQ(again.crop.centre_px, crops[2].crop.centre_px);

  const test_support::TempDir tmp("eval_crops");
  const auto png = tmp / "crops.png";
  writeCropFigure({crops[0].crop}, {crops[1].crop, crops[2].crop}, png);
  EXPECT_GT(std::filesystem::file_size(png), 1000u);

  // The mean shape of the simulated crops: the ball's disc is where their events are.
  std::vector<io::EventCrop> plain;
  std::vector<CropStats> stats;
  for (const auto& c : crops) {
    plain.push_back(c.crop);
    stats.push_back(cropStats(c.crop));
  }
  const AlignedMean mean = alignedMean(plain, stats, 16);
  EXPECT_EQ(mean.crops, crops.size());
  double inside = 0, total = 0;
  for (int i = -16; i <= 16; ++i) {
    for (int j = -16; j <= 16; ++j) {
      total += mean.at(j, i);
      if (i * i + j * j <= 81) inside += mean.at(j, i);
    }
  }
  EXPECT_GT(inside, 0.5 * total);
  writeAlignedFigure(mean, mean, png);
  EXPECT_GT(std::filesystem::file_size(png), 1000u);
  EXPECT_THROW(writeAlignedFigure(mean, alignedMean(plain, stats, 8), png), Error);
}

TEST(SimCrops, TheBallFliesWithTheGivenFlightModel) {
  // Without Magnus against a strong one: the same draws, another path into the label point (the
  // camera is placed over the ball at the label, so the path shows in the velocity and events).
  SimCropOptions plain;
  plain.samples = 4;
  plain.seed = 3;
  plain.spin_max_rps = 100.0;
  plain.flight.k_magnus = 0.0;
  SimCropOptions magnus = plain;
  magnus.flight.k_magnus = 0.01;
  double moved = 0;
  for (int i = 0; i < plain.samples; ++i) {
    const SimCrop a = simulateCrop(plain, std::uint64_t(i));
    const SimCrop b = simulateCrop(magnus, std::uint64_t(i));
    EXPECT_EQ(a.spin_rps, b.spin_rps);  // the same draw
    moved = std::max(moved, (a.image_velocity_px_per_ms - b.image_velocity_px_per_ms).norm());
    EXPECT_EQ(simulateCrop(magnus, std::uint64_t(i)).image_velocity_px_per_ms,
              b.image_velocity_px_per_ms);
  }
  EXPECT_GT(moved, 0.01);
}

// The calibration is a setting, not a step: applied twice it is the same (the sweep of `eval
// sim-vs-real --calibrated` applies it to calibrated options).
TEST(SimCrops, CalibratingTwiceIsCalibratingOnce) {
  const SimCropOptions once = realCropsCalibration(), twice = realCropsCalibration(once);
  EXPECT_EQ(once.look.table_rgb, twice.look.table_rgb);
  EXPECT_EQ(once.look.table_rgb, sim::labLook('A').table_rgb * kRealCropsTableBrightness);
  EXPECT_EQ(once.sensor.cutoff_hz, twice.sensor.cutoff_hz);
  EXPECT_EQ(once.label_lag_us, twice.label_lag_us);
}

// A plain ball (LabLook::ball_dots false): no dots turning inside its outline, so fewer of the
// crop's events lie inside the ball's disc and fewer pixels fire, the draws being the same.
TEST(SimCrops, APlainBallIsQuieterInsideThanTheDottedOne) {
  SimCropOptions dotted = realCropsCalibration();
  dotted.samples = 12;
  dotted.seed = 9;
  SimCropOptions plain = dotted;
  plain.look.ball_dots = false;
  const auto summary = [](const SimCropOptions& o) {
    std::vector<CropStats> stats;
    for (const auto& c : simulateCrops(o)) stats.push_back(cropStats(c.crop));
    return summarise(stats);
  };
  const SetSummary d = summary(dotted), p = summary(plain);
  EXPECT_LT(p.inside_share.median, d.inside_share.median - 0.05);
  EXPECT_LT(p.active_px.median, d.active_px.median);
  // The same flights: the ball's centre offsets from the crop centre do not change.
  EXPECT_NEAR(p.offset_px.median, d.offset_px.median, 1e-9);
}

// The interior thinning (rallies train --interior-thinning) removes only pixels well inside the
// ball's outline over the whole window, each kept with the given probability.
TEST(SimCrops, InteriorThinningKeepsTheOutlineAndThinsTheInside) {
  SimCropOptions o = realCropsCalibration();
  o.samples = 6;
  o.seed = 5;
  std::mt19937_64 rng(3);
  int inside_total = 0, inside_kept = 0;
  for (const SimCrop& c : simulateCrops(o)) {
    const Vec2 v = c.image_velocity_px_per_ms;
    const Vec2 end = c.crop.centre_px + v * (double(o.label_lag_us) * 1e-3);
    const Vec2 start = end - v * (double(o.window_us) * 1e-3);
    const auto inside = [&](int x, int y) {
      const Vec2 p(x, y);
      return (p - start).norm() < c.radius_px - 2.0 && (p - end).norm() < c.radius_px - 2.0;
    };
    const io::EventCrop none = thinBallInterior(c, o, 0.0, rng);
    const io::EventCrop all = thinBallInterior(c, o, 1.0, rng);
    const io::EventCrop half = thinBallInterior(c, o, 0.5, rng);
    EXPECT_EQ(all.active, c.crop.active);
    EXPECT_EQ(none.centre_px, c.crop.centre_px);
    int in_here = 0;
    for (int y = 0; y < io::kCropSizePx; ++y)
      for (int x = 0; x < io::kCropSizePx; ++x) {
        if (!inside(x, y)) {
          // Outside the interior nothing changes.
          EXPECT_EQ(none.at(x, y), c.crop.at(x, y)) << x << ", " << y;
          EXPECT_EQ(half.at(x, y), c.crop.at(x, y)) << x << ", " << y;
          continue;
        }
        EXPECT_FALSE(none.at(x, y));
        EXPECT_TRUE(!half.at(x, y) || c.crop.at(x, y));  // nothing added
        in_here += c.crop.at(x, y);
        inside_kept += half.at(x, y);
      }
    inside_total += in_here;
  }
  ASSERT_GT(inside_total, 100) << "the simulated balls have interior events to thin";
  // Half kept, within five binomial standard deviations.
  const double sd = std::sqrt(0.25 * inside_total);
  EXPECT_NEAR(inside_kept, 0.5 * inside_total, 5 * sd);
  SimCrop c = simulateCrop(o, 0);
  EXPECT_THROW(thinBallInterior(c, o, 1.5, rng), Error);
  EXPECT_THROW(thinBallInterior(c, o, 0.5, rng, -1.0), Error);
}

TEST(SimCrops, TheCalibrationThinsTheCropsAndMovesTheCentre) {
  SimCropOptions o;
  o.samples = 24;
  const SimCropOptions cal = realCropsCalibration(o);
  EXPECT_EQ(cal.label_interval_us, 3500);
  EXPECT_EQ(cal.label_lag_us, cal.window_us / 2);
  EXPECT_EQ(cal.samples, 24);
  EXPECT_GT(cal.sensor.cutoff_full_intensity, 0.0);
  const auto summary = [](const std::vector<SimCrop>& crops) {
    std::vector<CropStats> stats;
    for (const auto& c : crops) stats.push_back(cropStats(c.crop));
    return summarise(stats);
  };
  const SetSummary base = summary(simulateCrops(o));
  const SetSummary thin = summary(simulateCrops(cal));
  // Less ball contrast and higher thresholds: fewer active pixels; the crop centre is the ball
  // 3.5 ms earlier; the label at the window's middle and the faster photoreceptor put the events'
  // best-placed disc ahead of the label.
  EXPECT_LT(thin.active_px.median, 0.8 * base.active_px.median);
  EXPECT_GT(thin.offset_px.median, 2.5 * base.offset_px.median);
  EXPECT_GT(thin.best_disc_along_px.median, base.best_disc_along_px.median + 0.5);
}

// The label lag: the label is the ball that long before the window's end, so the events lie
// ahead of it by what the ball travels in the lag; bad lags are errors.
TEST(SimCrops, TheLabelLagPutsTheEventsAheadOfTheLabel) {
  SimCropOptions o = realCropsCalibration();
  o.samples = 20;
  o.label_lag_us = 0;
  SimCropOptions lagged = o;
  lagged.label_lag_us = 500;
  std::vector<double> gain_px, travel_px;
  for (int i = 0; i < o.samples; ++i) {
    const SimCrop a = simulateCrop(o, std::uint64_t(i));
    const SimCrop b = simulateCrop(lagged, std::uint64_t(i));
    // The same draw of the ball at the label time: the same speed and radius.
    EXPECT_NEAR(a.image_speed_px_per_ms, b.image_speed_px_per_ms, 0.05);
    const CropStats sa = cropStats(a.crop), sb = cropStats(b.crop);
    if (!sa.best_disc_along_px || !sb.best_disc_along_px) continue;
    gain_px.push_back(*sb.best_disc_along_px - *sa.best_disc_along_px);
    travel_px.push_back(b.image_speed_px_per_ms * 0.5);
  }
  ASSERT_GE(gain_px.size(), 15u);
  const double gain = quantiles(gain_px).median, travel = quantiles(travel_px).median;
  EXPECT_GT(gain, 0.6 * travel);
  EXPECT_LT(gain, 1.4 * travel);

  SimCropOptions bad = o;
  bad.label_lag_us = o.window_us + 1;
  EXPECT_THROW(simulateCrop(bad, 0), Error);
  bad.label_lag_us = -1;
  EXPECT_THROW(simulateCrop(bad, 0), Error);
  bad = o;
  bad.label_interval_us = o.warmup_us + o.window_us;
  bad.label_lag_us = 1;
  EXPECT_THROW(simulateCrop(bad, 0), Error);
}

TEST(CropFigure, TheAnswerFigureDrawsTheLabelAndTheAnswerWhereTheyAre) {
  io::EventCrop a, b;
  a.centre_px = Vec2(20.0, 30.0);
  b.centre_px = Vec2(40.0, 25.0);
  a.set(5, 5);
  CropFigureOptions o;
  o.scale = 4;
  const std::vector<CropMark> marks{{true, Vec2(30.0, 36.0), 7.0}, {false, Vec2(40.0, 25.0), 8.0}};
  const viz::Canvas c = answerFigure({a, b}, marks, {"one", "two"}, "title", 1, o);
  // One tile per row: two rows.
  EXPECT_EQ(c.width(), 2 * 20 + 64 * 4);
  const auto isRed = [](viz::Color p) { return p.r > 180 && p.g < 90 && p.b < 90; };
  const auto isGreen = [](viz::Color p) { return p.g > 130 && p.r < 90 && p.b < 110; };
  const auto at = [&](std::size_t tile, const Vec2& px) {
    const Vec2 q = answerFigurePoint(tile, px, 1, o);
    return c.pixel(int(std::lround(q.x())), int(std::lround(q.y())));
  };
  // Centre dots: the label's in red, the answer's in green, each at its own place.
  EXPECT_TRUE(isRed(at(0, a.centre_px)));
  EXPECT_TRUE(isGreen(at(0, Vec2(30.0, 36.0))));
  // The answer's circle of its own radius (7 px) passes left of its centre, the label's disc
  // (8 px) above the label.
  EXPECT_TRUE(isGreen(at(0, Vec2(23.0, 36.0))));
  EXPECT_TRUE(isRed(at(0, Vec2(20.0, 22.0))));
  // An active pixel is light.
  EXPECT_GT(int(at(0, Vec2(5.0, 5.0)).r), 200);
  // No answer on the second tile: its label is drawn, nothing green anywhere on it.
  EXPECT_TRUE(isRed(at(1, b.centre_px)));
  for (int r = 0; r < io::kCropSizePx; ++r) {
    for (int col = 0; col < io::kCropSizePx; ++col)
      EXPECT_FALSE(isGreen(at(1, Vec2(col, r)))) << col << ", " << r;
  }
  EXPECT_THROW(answerFigure({a}, marks, {"one"}, "t", 6, o), Error);
  EXPECT_THROW(answerFigure({a}, {marks[0]}, {"one"}, "t", 0, o), Error);
}

}  // namespace
}  // namespace rallies::eval
