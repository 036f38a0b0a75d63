// Reading a recording's event cameras with pipeline labels (labels.h5) or the truth (truth.h5).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "rallies/core/error.hpp"
#include "rallies/detect/samples.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/test_support/short_recording.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::detect {
namespace {
namespace fs = std::filesystem;

TEST(LoadRecordingCameras, ReadsPipelineLabelsAndTruthColumns) {
  const test_support::TempDir tmp("detect_load");
  const fs::path dir = test_support::writeShortRecording(tmp.path(), "elite", 5, {"ev_a1"}, 0.05);
  // Without labels.h5 the error says what to run.
  try {
    (void)loadRecordingCameras(dir, LabelSource::Pipeline);
    FAIL() << "no error without labels";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rallies label"), std::string::npos) << e.what();
  }
  // Hand-made pipeline labels: columns are found by name, NaN velocity means none.
  io::Table t{{"t_us", "x_px", "y_px", "r_px", "vx_px_per_ms", "vy_px_per_ms", "visible", "x_m"},
              {}};
  t.addRow({1000.0, 11.0, 22.0, 5.0, 1.5, -2.5, 1.0, 0.0});
  t.addRow({2000.0, 12.0, 23.0, 5.5, std::nan(""), std::nan(""), 0.0, 0.0});
  fs::create_directories(dir / "labels");
  io::writeTables(dir / "labels/labels.h5", {{"cameras/ev_a1", t}});
  const auto pipe = loadRecordingCameras(dir, LabelSource::Pipeline);
  ASSERT_EQ(pipe.size(), 1U);
  EXPECT_EQ(pipe[0].camera, "ev_a1");
  EXPECT_EQ(pipe[0].width_px, 1280);
  EXPECT_FALSE(pipe[0].events.empty());
  ASSERT_EQ(pipe[0].labels.size(), 2U);
  const auto& l0 = pipe[0].labels[0];
  EXPECT_EQ(l0.t_us, 1000);
  EXPECT_DOUBLE_EQ(l0.ball.x_px, 11.0);
  EXPECT_DOUBLE_EQ(l0.ball.y_px, 22.0);
  EXPECT_DOUBLE_EQ(l0.ball.r_px, 5.0);
  EXPECT_DOUBLE_EQ(l0.ball.vy_px_per_ms, -2.5);
  EXPECT_TRUE(l0.visible);
  EXPECT_TRUE(l0.ball.has_velocity);
  EXPECT_FALSE(pipe[0].labels[1].visible);
  EXPECT_FALSE(pipe[0].labels[1].ball.has_velocity);
  // The truth: one label per truth row, with the simulator's columns.
  const auto truth = loadRecordingCameras(dir, LabelSource::Truth);
  const io::Table view = io::readTable(dir / "truth.h5", "cameras/ev_a1");
  ASSERT_EQ(truth[0].labels.size(), view.rows());
  EXPECT_DOUBLE_EQ(truth[0].labels[3].ball.x_px, view.at(3, view.column("u_px")));
  EXPECT_DOUBLE_EQ(truth[0].labels[3].ball.vy_px_per_ms, view.at(3, view.column("vv_px_per_ms")));
  EXPECT_THROW(loadRecordingCameras(dir, LabelSource::Truth, {"ev_zz"}), Error);
  // An event file cut at a word's boundary reads without an error; its count in
  // recording.yaml tells.
  const fs::path raw = dir / "events/ev_a1.raw";
  const auto size = fs::file_size(raw);
  ASSERT_GT(size, 20000U);
  fs::resize_file(raw, size - 4096);  // whole 16-bit words off its end
  try {
    (void)loadRecordingCameras(dir, LabelSource::Truth);
    FAIL() << "a truncated file read as whole";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("but recording.yaml says it held"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace rallies::detect
