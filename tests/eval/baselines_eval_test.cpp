// The baselines' evaluation on a generated launcher recording and on hand-made crops.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <optional>

#include "rallies/core/error.hpp"
#include "rallies/eval/baselines_eval.hpp"
#include "rallies/test_support/short_recording.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::eval {
namespace {
namespace fs = std::filesystem;

TEST(BaselinesEval, LauncherRecordingGivesScoredTrajectories) {
  const test_support::TempDir tmp_dir("baselines_eval");
  const fs::path dir =
      test_support::writeShortRecording(tmp_dir.path(), "launcher", 301, {"ev_b1"}, 0.5);
  BaselineEvalConfig cfg;
  cfg.methods = {"median", "alberico"};
  const BaselineEvalResult r = evaluateBaselines({dir}, cfg, nullptr);
  ASSERT_GE(r.trajectories, 1U);
  ASSERT_EQ(r.methods.size(), 2U);
  for (const MethodResult& m : r.methods) {
    EXPECT_EQ(m.trajectories, r.trajectories) << m.method;
    EXPECT_LE(m.initialised, m.trajectories);
    EXPECT_GE(m.detection_rate, 0.0);
    EXPECT_LE(m.detection_rate, 1.0);
    EXPECT_GT(m.update_rate_hz, 0.0);
  }
  // Alberico et al. start at the true position: on a clean launcher ball they succeed and stay
  // within a few pixels.
  const MethodResult& alb = r.methods[1];
  EXPECT_EQ(alb.initialised, alb.trajectories);
  EXPECT_GT(alb.answered, 0U);
  EXPECT_LT(alb.error_px.mean, 4.0);
  // The capped error counts every label: answered ones at their error (all below the cap here
  // when the mean is small), the rest at the cap.
  const double missed = double(r.labels - alb.answered);
  EXPECT_LE(
      alb.capped_error_px,
      (double(alb.answered) * alb.error_px.mean + missed * cfg.error_cap_px) / double(r.labels) +
          1e-9);
  EXPECT_GE(alb.capped_error_px, missed * cfg.error_cap_px / double(r.labels) - 1e-9);
  EXPECT_THROW(evaluateBaselines({}, cfg, nullptr), Error);
  cfg.methods = {"no-such-method"};
  EXPECT_THROW(evaluateBaselines({dir}, cfg, nullptr), Error);
}

TEST(BaselinesTuning, CoordinateDescentNeverEndsWorseThanItStarts) {
  const test_support::TempDir tmp_dir("baselines_tuning");
  const fs::path dir =
      test_support::writeShortRecording(tmp_dir.path(), "launcher", 301, {"ev_b1"}, 0.5);
  TuningConfig tc;
  // A threshold of 0.95 on the smoothed mean-timestamp image leaves almost nothing to cluster.
  tc.grid = {{"alberico", "threshold", {0.95, 0.1}}, {"alberico", "min_circularity", {0.6}}};
  const TuningResult t = tuneBaselines({dir}, BaselineEvalConfig{}, tc);
  ASSERT_EQ(t.trials.size(), 4U);  // the start, two thresholds, one circularity
  EXPECT_EQ(t.trials.front().name, "(start)");
  ASSERT_EQ(t.objective_px.size(), 1U);
  EXPECT_EQ(t.objective_px[0].first, "alberico");
  EXPECT_LE(t.objective_px[0].second.second, t.objective_px[0].second.first);
  EXPECT_GT(t.trials[1].objective_px, t.trials[2].objective_px);  // 0.95 is worse than 0.1
  EXPECT_DOUBLE_EQ(t.configs.alberico.threshold, 0.1);
  tc.grid = {};
  EXPECT_THROW(tuneBaselines({dir}, BaselineEvalConfig{}, tc), Error);
  tc.grid = {{"alberico", "no_such_parameter", {1}}};
  EXPECT_THROW(tuneBaselines({dir}, BaselineEvalConfig{}, tc), Error);
}

TEST(BaselinesEval, CropMethodsFindAHandMadeRing) {
  io::EventCrop crop;
  const double cx = 30.4, cy = 35.2, r = 8.0;
  for (int k = 0; k < 120; ++k) {
    const double a = k * 2 * 3.14159265358979 / 120;
    crop.set(int(std::lround(cx + r * std::cos(a))), int(std::lround(cy + r * std::sin(a))));
  }
  crop.centre_px = Vec2(cx, cy);
  const auto res = baselinesOnRealCrops({crop, crop});
  ASSERT_EQ(res.size(), 3U);
  for (const auto& m : res) {
    EXPECT_EQ(m.crops, 2U);
    ASSERT_EQ(m.answered, 2U) << m.method;
    EXPECT_LT(m.median_error_px, 1.5) << m.method;
  }
}

// The offsets of the answers from the labels, and their split by the recording's direction: a
// recording of rings moving right, each drawn 2 px below (y + 2) its label.
TEST(BaselinesEval, CropMethodsReportTheirOffsetsFromTheLabelsByDirection) {
  const auto ring = [](Vec2 label, Vec2 drawn_at) {
    io::EventCrop crop;
    for (int k = 0; k < 120; ++k) {
      const double a = k * 2 * 3.14159265358979 / 120;
      crop.set(int(std::lround(drawn_at.x() + 8.0 * std::cos(a))),
               int(std::lround(drawn_at.y() + 8.0 * std::sin(a))));
    }
    crop.centre_px = label;
    return crop;
  };
  std::vector<io::EventCrop> crops{ring(Vec2(31, 31), Vec2(31, 33))};  // a recording's start
  for (int i = 0; i < 7; ++i) crops.push_back(ring(Vec2(35.0, 31.0), Vec2(35.0, 33.0)));
  for (const auto& m : baselinesOnRealCrops(crops)) {
    SCOPED_TRACE(m.method);
    ASSERT_EQ(m.answered, crops.size());
    EXPECT_NEAR(m.bias.median_offset_px.x(), 0.0, 0.8);
    EXPECT_NEAR(m.bias.median_offset_px.y(), 2.0, 0.8);
    EXPECT_NEAR(m.bias.median_along_px, 0.0, 0.8);   // the motion: right (+4 px per label)
    EXPECT_NEAR(m.bias.median_across_px, 2.0, 0.8);  // to its right side (y down)
    ASSERT_EQ(m.by_direction.size(), 1U);
    EXPECT_EQ(m.by_direction[0].direction, "right");
    EXPECT_EQ(m.by_direction[0].recordings, 1U);
    EXPECT_EQ(m.by_direction[0].crops, crops.size());
    EXPECT_NEAR(m.by_direction[0].bias.median_across_px, 2.0, 0.8);
    // Each crop's own answer, on the drawn ring.
    ASSERT_EQ(m.answers_px.size(), crops.size());
    for (std::size_t i = 0; i < crops.size(); ++i) {
      ASSERT_TRUE(m.answers_px[i].has_value());
      EXPECT_NEAR((*m.answers_px[i] - crops[i].centre_px - Vec2(0.0, 2.0)).norm(), 0.0, 0.8);
    }
  }
}

// Median distances between estimators, over the crops every one answered.
TEST(BaselinesEval, AnswerAgreementIsTheMedianDistanceOverTheCropsAllAnswered) {
  const std::optional<Vec2> none;
  CropAnswers a{"a", {Vec2(0, 0), Vec2(0, 0), Vec2(0, 0), Vec2(0, 0)}};
  CropAnswers b{"b", {Vec2(1, 0), Vec2(0, 2), Vec2(3, 0), none}};
  CropAnswers c{"c", {Vec2(1, 0), Vec2(0, 0), Vec2(0, 4), Vec2(9, 9)}};
  std::size_t common = 0;
  const auto g = answerAgreement({a, b, c}, &common);
  EXPECT_EQ(common, 3U);  // b gave no answer for the last crop
  ASSERT_EQ(g.size(), 3U);
  EXPECT_EQ(g[0].a, "a");
  EXPECT_EQ(g[0].b, "b");
  EXPECT_DOUBLE_EQ(g[0].median_distance_px, 2.0);  // 1, 2, 3
  EXPECT_EQ(g[1].b, "c");
  EXPECT_DOUBLE_EQ(g[1].median_distance_px, 1.0);  // 1, 0, 4
  EXPECT_EQ(g[2].a, "b");
  EXPECT_DOUBLE_EQ(g[2].median_distance_px, 2.0);  // 0, 2, 5
  c.centre_px.pop_back();
  EXPECT_THROW(answerAgreement({a, c}), Error);
}

}  // namespace
}  // namespace rallies::eval
