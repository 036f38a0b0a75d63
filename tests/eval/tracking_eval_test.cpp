// The tracking evaluation on a handful of segments: table shape, determinism, and that exact
// spin measurements help the bounce prediction (the filter cannot see spin well from positions).
#include <gtest/gtest.h>

#include <filesystem>

#include "rallies/eval/tracking_eval.hpp"

namespace rallies::eval {
namespace {

namespace fs = std::filesystem;

TrackingEvalConfig smallConfig() {
  TrackingEvalConfig c;
  c.rig = loadRig(fs::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml");
  c.preset = sim::loadPreset(fs::path(RALLIES_SOURCE_DIR) / "configs/presets/elite.yaml");
  c.segments = 12;
  c.init_ms = {10};
  c.horizons_ms = {50, 100};
  c.rates_hz = {200, 400};
  return c;
}

TEST(TrackingEval, FillsEveryCellDeterministically) {
  const auto cfg = smallConfig();
  const auto a = evaluateTracking(cfg);
  ASSERT_EQ(a.segments, 12u);
  ASSERT_EQ(a.table.size(), std::size_t(kMeasurementSources));
  for (const auto& src : a.table) {
    ASSERT_EQ(src.size(), 1u);
    ASSERT_EQ(src[0].size(), 2u);
    for (const auto& cell : src[0]) {
      EXPECT_EQ(cell.n + cell.failed, 12);
      EXPECT_GT(cell.n, 8);
      EXPECT_GT(cell.error_cm_mean, 0.0);
    }
  }
  // Further ahead is harder.
  EXPECT_LT(a.table[1][0][0].error_cm_mean, a.table[1][0][1].error_cm_mean);
  ASSERT_EQ(a.rates.size(), 2u);
  const auto b = evaluateTracking(cfg);
  EXPECT_EQ(a.table[0][0][1].error_cm_mean, b.table[0][0][1].error_cm_mean);
}

// A launched ball's first bounce has no contact before it: its segment starts at the launch.
TEST(TrackingEval, LaunchedBallsBounceFromTheLaunch) {
  auto cfg = smallConfig();
  cfg.preset = sim::loadPreset(fs::path(RALLIES_SOURCE_DIR) / "configs/presets/launcher.yaml");
  cfg.segments = 4;
  cfg.rates_hz = {400};
  const auto r = evaluateTracking(cfg);
  EXPECT_EQ(r.segments, 4u);
  const auto& cell = r.table[std::size_t(MeasurementSource::EventPositionVelocity)][0][0];
  EXPECT_EQ(cell.n, 4);
  EXPECT_LT(cell.error_cm_mean, 5.0);  // 50 ms ahead of a clean, slow flight
}

TEST(TrackingEval, SpinMeasurementsCutTheBounceError) {
  auto cfg = smallConfig();
  cfg.spin_sigma_radps = 5.0;
  const auto r = evaluateTracking(cfg);
  const int pos_only = int(MeasurementSource::EventPosition);
  const int with_spin = int(MeasurementSource::EventPositionVelocitySpin);
  EXPECT_LT(r.table[std::size_t(with_spin)][0][1].rmse_cm,
            0.8 * r.table[std::size_t(pos_only)][0][1].rmse_cm);
}

TEST(TrackingEval, RealFlightsGiveBouncePredictions) {
  const fs::path dir = fs::path(RALLIES_SHARED_DIR) / "data/real/spindoe-trajectories";
  if (!fs::exists(dir)) GTEST_SKIP() << "no real flights at " << dir;
  const auto flights = io::readSpinDoeTrajectories(dir);
  const auto r = evaluateRealFlights(flights, physics::Environment{}, {50}, 20.0, 0.003);
  EXPECT_EQ(r.flights, flights.size());
  EXPECT_GT(r.usable, 0u);
  ASSERT_EQ(r.errors.size(), 1u);
  EXPECT_GT(r.errors[0].n, 0);
}

}  // namespace
}  // namespace rallies::eval
