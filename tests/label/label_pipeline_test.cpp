// The labelling pipeline end to end on a short simulated recording (ball cannon, one bounce), its
// check against the exact truth, the label file, and robustness to a missing camera.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "rallies/core/error.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/label/check.hpp"
#include "rallies/label/labeller.hpp"
#include "rallies/sim/import.hpp"
#include "rallies/sim/preset.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/truth.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::label {
namespace {

namespace fs = std::filesystem;

CameraModel frameCamera(const std::string& name, const Vec3& at) {
  CameraModel c;
  c.name = name;
  c.kind = CameraKind::Frame;
  c.width_px = 640;
  c.height_px = 480;
  c.fx_px = c.fy_px = 560;
  c.cx_px = 320;
  c.cy_px = 240;
  c.distortion = RadTan{-0.05, 0.02, 0, 0};
  c.world_from_camera = lookAt(at, Vec3(-0.4, 0, 0.2));
  c.frame_rate_hz = 200;
  c.exposure_us = 1000;
  c.bayer_pattern = "RGGB";
  return c;
}

Rig testRig() {
  Rig rig;
  rig.name = "label_test";
  rig.cameras.push_back(frameCamera("fr_1", Vec3(-1.0, -2.6, 1.6)));
  rig.cameras.push_back(frameCamera("fr_2", Vec3(-1.0, 2.6, 1.5)));
  rig.cameras.push_back(frameCamera("fr_3", Vec3(1.8, -1.8, 1.9)));
  rig.cameras.push_back(frameCamera("fr_4", Vec3(-3.2, 0.3, 1.7)));
  // A spin camera: long lens, short exposure, the ball about 19 px in radius.
  CameraModel sp = frameCamera("sp_1", Vec3(-0.4, -1.8, 0.9));
  sp.fx_px = sp.fy_px = 1800;
  sp.distortion = RadTan{};
  sp.world_from_camera = lookAt(Vec3(-0.4, -1.8, 0.9), Vec3(-0.4, 0, 0.25));
  sp.exposure_us = 200;
  rig.cameras.push_back(sp);
  CameraModel ev;
  ev.name = "ev_1";
  ev.kind = CameraKind::Event;
  ev.width_px = 320;
  ev.height_px = 180;
  ev.fx_px = ev.fy_px = 240;
  ev.cx_px = 160;
  ev.cy_px = 90;
  ev.world_from_camera = lookAt(Vec3(0.5, -2.5, 2.2), Vec3(-0.2, 0, 0.1));
  rig.cameras.push_back(ev);
  return rig;
}

class LabelPipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test_support::tempPath("label_pipeline") / "rally_00000";
    fs::remove_all(dir_.parent_path());
    sim::RecordingConfig cfg;
    cfg.rig = testRig();
    cfg.preset_name = "robot";
    cfg.preset = sim::loadPreset(fs::path(RALLIES_SOURCE_DIR) / "configs/presets/robot.yaml");
    cfg.seed = 5;
    cfg.max_duration_s = 0.6;
    cfg.frames = true;
    cfg.threads = 2;
    cfg.version = "test";
    (void)sim::writeRecording(cfg, dir_);
  }
  static void TearDownTestSuite() {
    if (!std::getenv("RALLIES_KEEP_TEST_DATA")) fs::remove_all(dir_.parent_path());
  }
  static fs::path dir_;
};
fs::path LabelPipeline::dir_;

TEST_F(LabelPipeline, LabelsMatchTheTruth) {
  const auto info = sim::readRecordingInfo(dir_);
  ASSERT_EQ(info.frame_files.size(), 5u);
  LabelConfig cfg;
  cfg.contacts = ContactSource::Auto;
  const auto res = labelRecording(info, cfg);
  EXPECT_EQ(res.frame_cameras.size(), 5u);
  // The spin camera's short exposure keeps it out of the triangulation.
  EXPECT_EQ(res.triangulation_cameras.size(), 4u);
  EXPECT_GT(res.points.size(), 60u);
  EXPECT_LT(res.full_frames, res.frames / 4) << "tracking must search regions, not whole frames";
  const auto ck = checkLabels(info, res);
  const auto& all = ck.detection.back();
  EXPECT_GT(all.recall(), 0.9);
  EXPECT_GT(all.precision(), 0.99);
  EXPECT_LT(ck.triangulation_error_mm.mean, 3.0);
  // The points' covariances against their errors: about 3 on average (3 dof) for a consistent
  // covariance, 4 times that with the detection sigma applied twice.
  {
    const sim::TruthBall ball(io::readTable(dir_ / "truth.h5", "ball"));
    double nees = 0;
    int n = 0;
    for (const auto& p : res.points) {
      if (!ball.covers(p.t_us)) continue;
      const Vec3 e = p.p_m - ball.at(p.t_us).p_m;
      nees += e.dot(p.cov_m2.ldlt().solve(e));
      ++n;
    }
    ASSERT_GT(n, 50);
    // (Measured: 1.4 here, the detections' errors somewhat below the assumed 0.5 px; 5.5 with
    // the sigma applied twice.)
    EXPECT_LT(nees / n, 4.0);
    EXPECT_GT(nees / n, 0.3);
  }
  // Every miss and false candidate is listed.
  std::size_t misses = 0, falses = 0;
  for (const auto& e : ck.detection_errors)
    (e.kind == DetectionError::Kind::Miss ? misses : falses)++;
  EXPECT_EQ(misses, all.visible - all.found);
  EXPECT_EQ(falses, all.candidates - all.true_candidates);
  EXPECT_LT(ck.fit_rms_pooled_mm, 1.0);
  EXPECT_LT(ck.position_error_mm.mean, 2.0);
  EXPECT_LT(ck.velocity_error_mps.mean, 0.1);
  EXPECT_GT(ck.labelled_samples, ck.truth_samples * 8 / 10);
  // The cannon ball bounces once on the table: found automatically within 5 ms.
  EXPECT_EQ(ck.contacts.reference, 1);
  EXPECT_EQ(ck.contacts.found, 1);
  EXPECT_EQ(ck.contacts.false_found, 0);
  ASSERT_EQ(ck.event_cameras.size(), 1u);
  EXPECT_GT(ck.event_cameras[0].labels, 200u);
  EXPECT_LT(ck.event_cameras[0].centre_error_px.mean, 0.3);
  EXPECT_LT(ck.event_cameras[0].radius_error_px.mean, 0.3);
  EXPECT_LT(ck.event_cameras[0].velocity_angle_deg.mean, 3.0);

  // The spin camera sees one flight: its spin from the dots, against the truth.
  int spin_ok = 0;
  for (const auto& s : ck.spin) {
    if (s.status != SpinStatus::Ok) continue;
    ++spin_ok;
    EXPECT_GT(s.orientations, 8);
    EXPECT_LT(s.magnitude_error_pct, 10.0);
    EXPECT_LT(s.axis_error_deg, 10.0);
  }
  EXPECT_GE(spin_ok, 1);

  // The mean offsets are signed: no larger than the mean errors, and moving every answer by a
  // known step moves them by that step.
  EXPECT_LE(all.mean_offset_px.norm(), all.centre_error_px.mean + 1e-12);
  EXPECT_LE(ck.triangulation_mean_offset_mm.norm(), ck.triangulation_error_mm.mean + 1e-12);
  EXPECT_LE(ck.event_cameras[0].mean_offset_px.norm(),
            ck.event_cameras[0].centre_error_px.mean + 1e-12);
  {
    LabelResult moved = res;
    for (auto& d : moved.detections) d.candidate.centre_px += Vec2(0.25, -0.5);
    for (auto& p : moved.points) p.p_m += Vec3(0, 0, 0.001);
    for (auto& cl : moved.cameras)
      for (auto& l : cl.labels) l.centre_px += Vec2(-0.5, 0.25);
    const auto mk = checkLabels(info, moved);
    const Vec2 d_frame = mk.detection.back().mean_offset_px - all.mean_offset_px;
    EXPECT_NEAR(d_frame.x(), 0.25, 1e-9);
    EXPECT_NEAR(d_frame.y(), -0.5, 1e-9);
    const Vec3 d_tri = mk.triangulation_mean_offset_mm - ck.triangulation_mean_offset_mm;
    EXPECT_NEAR(d_tri.z(), 1.0, 1e-6);
    EXPECT_NEAR(d_tri.x(), 0.0, 1e-6);
    const Vec2 d_ev = mk.event_cameras[0].mean_offset_px - ck.event_cameras[0].mean_offset_px;
    EXPECT_NEAR(d_ev.x(), -0.5, 1e-9);
    EXPECT_NEAR(d_ev.y(), 0.25, 1e-9);
  }

  const fs::path file = writeLabels(dir_, res, info.rig);
  const io::Table t = io::readTable(file, "cameras/ev_1");
  EXPECT_EQ(t.rows(), res.cameras[0].labels.size());
  // The labels carry the spin of the flights that have one, NaN elsewhere.
  const auto cw = t.column("wx_radps"), cseg = t.column("segment");
  std::size_t with_spin = 0;
  for (std::size_t r = 0; r < t.rows(); ++r) {
    const int seg = int(t.at(r, cseg));
    const bool has = seg >= 0 && res.spins[std::size_t(seg)].status == SpinStatus::Ok;
    EXPECT_EQ(std::isfinite(t.at(r, cw)), has) << r;
    with_spin += has;
  }
  EXPECT_GT(with_spin, 50u);
  EXPECT_EQ(io::readTable(file, "spin").rows(), res.segments.size());
  EXPECT_EQ(io::readTable(file, "orientations").rows(), res.orientations.size());
  EXPECT_NO_THROW((void)t.column("vx_px_per_ms"));
  EXPECT_EQ(io::readTable(file, "trajectory").rows(), res.trajectory.size());
  // The trajectory stays within the recording, though a segment's labels reach 10 ms beyond
  // its points.
  ASSERT_FALSE(res.trajectory.empty());
  EXPECT_GE(res.trajectory.front().t_us, info.start_us);
  EXPECT_LE(res.trajectory.back().t_us, info.end_us);
  // The spin table has NaN, not 0, for what a segment without enough orientations lacks.
  const io::Table spin = io::readTable(file, "spin");
  const auto c_status = spin.column("status"), c_rms = spin.column("rms_deg"),
             c_runner = spin.column("runner_up_mismatch_mps2"), c_cands = spin.column("candidates");
  for (std::size_t r = 0; r < spin.rows(); ++r) {
    const bool too_few = int(spin.at(r, c_status)) == int(SpinStatus::TooFew);
    EXPECT_EQ(std::isfinite(spin.at(r, c_rms)), !too_few) << r;
    EXPECT_EQ(std::isfinite(spin.at(r, c_runner)), !too_few && spin.at(r, c_cands) >= 2) << r;
  }
}

TEST_F(LabelPipeline, TheContactListIsTheTruthsContacts) {
  EXPECT_TRUE(hasContactList(dir_));
  EXPECT_FALSE(readRecordingContacts(dir_).empty());  // the ball bounces
  EXPECT_EQ(readRecordingContacts(dir_).size(),
            io::readTable(dir_ / "truth.h5", "contacts").rows());
  // A recording without a truth (an imported one) has none.
  const fs::path bare = dir_.parent_path() / "bare";
  fs::create_directories(bare);
  EXPECT_FALSE(hasContactList(bare));
  EXPECT_TRUE(readRecordingContacts(bare).empty());
}

TEST_F(LabelPipeline, FramesBeyondTheRecordingAreAnError) {
  // Frames in nanoseconds, or of another clock, lie far beyond the recording's span.
  auto info = sim::readRecordingInfo(dir_);
  info.end_us = info.start_us + 1000;
  try {
    (void)labelRecording(info, LabelConfig{});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("beyond the recording's span"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find(info.frame_files.front().second.string()),
              std::string::npos)
        << e.what();
  }
}

TEST_F(LabelPipeline, ARecordingWithoutFramesIsAClearError) {
  auto info = sim::readRecordingInfo(dir_);
  info.frame_files.clear();
  try {
    (void)labelRecording(info, LabelConfig{});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no frame files"), std::string::npos) << e.what();
  }
}

TEST_F(LabelPipeline, MoreViewsThanCamerasIsAClearError) {
  const auto info = sim::readRecordingInfo(dir_);
  LabelConfig cfg;
  cfg.triangulation.min_views = 5;  // four cameras triangulate (the spin camera does not)
  try {
    (void)labelRecording(info, cfg);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("min_views is 5, but only 4 frame cameras"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(LabelPipeline, AnotherCamerasFrameFileIsAnError) {
  auto info = sim::readRecordingInfo(dir_);
  std::swap(info.frame_files[0].second, info.frame_files[1].second);
  try {
    (void)labelRecording(info, LabelConfig{});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("holds the frames of camera '" +
                                         info.frame_files[1].first + "'"),
              std::string::npos)
        << e.what();
  }
}

TEST_F(LabelPipeline, ABlackLevelAboveTheFramesFullScaleIsAnError) {
  const auto info = sim::readRecordingInfo(dir_);
  LabelConfig cfg;
  cfg.black_level_dn = 5000;  // within the config's range, above 12-bit frames' full scale
  try {
    (void)labelRecording(info, cfg);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("label config: black_level_dn 5000"), std::string::npos)
        << e.what();
  }
}

TEST_F(LabelPipeline, SurvivesAMissingCamera) {
  auto info = sim::readRecordingInfo(dir_);
  info.frame_files.erase(info.frame_files.begin() + 1);
  const auto res = labelRecording(info, LabelConfig{});
  const auto ck = checkLabels(info, res);
  EXPECT_LT(ck.triangulation_error_mm.mean, 4.0);
  EXPECT_LT(ck.position_error_mm.mean, 3.0);
  EXPECT_EQ(res.contacts_used, ContactSource::Recording);
}

TEST_F(LabelPipeline, ADroppedFrameDoesNotCostTheNextOne) {
  // Every frame searched whole, so each needs the motion filter: the frame after one that a
  // camera dropped compares with the frame before the drop instead of only priming the filter.
  auto info = sim::readRecordingInfo(dir_);
  info.frame_files.resize(2);  // enough to triangulate; the test looks at the first camera
  LabelConfig cfg;
  cfg.roi_tracking = false;
  const auto all = labelRecording(info, cfg);
  const auto& [name, file] = info.frame_files.front();
  const std::size_t cam = std::size_t(&info.rig.camera(name) - info.rig.cameras.data());
  const io::Hdf5FrameReader in(file);
  const fs::path gappy = test_support::tempPath("label_dropped_frames") / (name + ".h5");
  fs::create_directories(gappy.parent_path());
  std::vector<TimeUs> after;  // the trigger after each dropped frame
  {
    io::Hdf5FrameWriter out(gappy, in.info());
    for (std::uint64_t i = 0; i < in.frameCount(); ++i) {
      if (i % 10 == 5 && i + 1 < in.frameCount()) {
        after.push_back(in.triggerTimes()[i + 1]);
        continue;
      }
      out.write(in.triggerTimes()[i], in.readFrame(i));
    }
    out.close();
  }
  auto dropped = info;
  dropped.frame_files.front().second = gappy;
  const auto res = labelRecording(dropped, cfg);
  const auto found = [&](const LabelResult& r, TimeUs t) {
    return std::any_of(r.detections.begin(), r.detections.end(), [&](const FrameDetection& d) {
      return d.camera == cam && d.trigger_us == t;
    });
  };
  int before = 0, kept = 0;
  for (const TimeUs t : after) {
    if (!found(all, t)) continue;  // no ball found there with every frame present
    ++before;
    kept += found(res, t);
  }
  ASSERT_GE(before, 3) << "too few dropped frames next to a detected ball to tell";
  EXPECT_EQ(kept, before);

  // Four frames dropped in a row: the frame before them is 5 periods old, too old to tell the
  // scene's motion from the ball's, so the next frame only primes the filter again (no answer).
  const fs::path long_gaps = gappy.parent_path() / (name + "_long.h5");
  std::vector<TimeUs> after_long;
  {
    io::Hdf5FrameWriter out(long_gaps, in.info());
    for (std::uint64_t i = 0; i < in.frameCount(); ++i) {
      if (i % 20 >= 5 && i % 20 < 9 && i + 1 < in.frameCount()) {
        if (i % 20 == 8) after_long.push_back(in.triggerTimes()[i + 1]);
        continue;
      }
      out.write(in.triggerTimes()[i], in.readFrame(i));
    }
    out.close();
  }
  auto long_dropped = info;
  long_dropped.frame_files.front().second = long_gaps;
  const auto res_long = labelRecording(long_dropped, cfg);
  int seen = 0, primed = 0;
  for (const TimeUs t : after_long) {
    if (!found(all, t)) continue;
    ++seen;
    primed += !found(res_long, t);
  }
  ASSERT_GE(seen, 2) << "too few long gaps next to a detected ball to tell";
  EXPECT_EQ(primed, seen);
  fs::remove_all(gappy.parent_path());
}

TEST_F(LabelPipeline, TriggerTimesAFewMicrosecondsApartAreOneTrigger) {
  // Real cameras on separate trigger inputs time the same pulse a few microseconds apart: the
  // frames still meet at one trigger and triangulate (exact matching made no point at all).
  auto info = sim::readRecordingInfo(dir_);
  LabelConfig cfg;
  cfg.contacts = ContactSource::Auto;
  const auto exact = labelRecording(info, cfg);
  ASSERT_GT(exact.points.size(), 20u);
  const fs::path dir = test_support::tempPath("label_jitter");
  fs::create_directories(dir);
  auto jittered = info;
  for (std::size_t c = 0; c < jittered.frame_files.size(); ++c) {
    auto& [name, file] = jittered.frame_files[c];
    const io::Hdf5FrameReader in(file);
    const fs::path out = dir / (name + ".h5");
    io::Hdf5FrameWriter w(out, in.info());
    for (std::uint64_t i = 0; i < in.frameCount(); ++i)
      w.write(in.triggerTimes()[i] + TimeUs((i * 7 + c * 3) % 9), in.readFrame(i));
    w.close();
    file = out;
  }
  const auto res = labelRecording(jittered, cfg);
  EXPECT_EQ(res.points.size(), exact.points.size());
  ASSERT_EQ(res.trajectory.size(), exact.trajectory.size());
  double worst_mm = 0;
  for (std::size_t i = 0; i < res.trajectory.size(); ++i)
    worst_mm = std::max(worst_mm, 1e3 * (res.trajectory[i].p_m - exact.trajectory[i].p_m).norm());
  EXPECT_LT(worst_mm, 2.0);
  fs::remove_all(dir);
}

TEST_F(LabelPipeline, ARecordingAssembledFromItsFilesLabelsTheSame) {
  // What a lab of one's own does: its cameras' files and rig through `rallies import`, no truth.
  const auto info = sim::readRecordingInfo(dir_);
  sim::ImportConfig ic;
  ic.rig_file = dir_ / "rig.yaml";
  ic.lab = "own";
  ic.event_files = info.event_files;
  ic.frame_files = info.frame_files;
  ic.symlink = true;
  ic.version = "test";
  const fs::path own = test_support::tempPath("label_imported");
  fs::remove_all(own);
  (void)sim::importRecording(ic, own);
  const auto imported = sim::readRecordingInfo(own);
  LabelConfig cfg;
  cfg.contacts = ContactSource::Auto;  // the import has no truth to take contacts from
  const auto a = labelRecording(info, cfg);
  const auto b = labelRecording(imported, cfg);
  EXPECT_EQ(b.detections.size(), a.detections.size());
  EXPECT_EQ(b.points.size(), a.points.size());
  ASSERT_FALSE(b.trajectory.empty());
  // The import's span runs from its first event or frame to its last, so it may lack a sample
  // at either end of the simulated span; every sample it has is the original's.
  EXPECT_LE(a.trajectory.size() - b.trajectory.size(), 2u);
  std::size_t same = 0;
  for (const auto& s : b.trajectory) {
    const auto it = std::find_if(a.trajectory.begin(), a.trajectory.end(),
                                 [&](const TrajectorySample& x) { return x.t_us == s.t_us; });
    ASSERT_NE(it, a.trajectory.end()) << s.t_us;
    same += it->p_m == s.p_m && it->v_mps == s.v_mps && it->segment == s.segment;
  }
  EXPECT_EQ(same, b.trajectory.size());
  ASSERT_EQ(b.cameras.size(), a.cameras.size());
  fs::remove_all(own);
}

TEST(LabelConfigFile, ReadsValuesAndRejectsMistakes) {
  const auto c = parseLabelConfig(
      "detector: {hue_min: 3, saturation_min: 150}\ncontacts: auto\nvelocity: analytic\n"
      "fit: {degree: 2}\nlabel_rate_hz: 500\n",
      "test.yaml");
  EXPECT_EQ(c.detector.hue_min, 3);
  EXPECT_EQ(c.detector.saturation_min, 150);
  EXPECT_EQ(c.contacts, ContactSource::Auto);
  EXPECT_EQ(c.velocity, VelocityMethod::Analytic);
  EXPECT_EQ(c.fit.degree, 2);
  EXPECT_EQ(c.label_period_us, 2000);
  const auto error = [](const std::string& text) {
    try {
      (void)parseLabelConfig(text, "bad.yaml");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_NE(error("detectr: {}\n").find("detectr"), std::string::npos);
  EXPECT_NE(error("contacts: hand\n").find("'recording' or 'auto'"), std::string::npos);
  EXPECT_NE(error("fit: {degree: 5}\n").find("degree"), std::string::npos);
  EXPECT_NE(error("detector: {hue_min: 40, hue_max: 10}\n").find("hue"), std::string::npos);
  // A section's own check names the section once.
  EXPECT_EQ(error("detector: {hue_min: 40, hue_max: 10}\n").find("frame detector"),
            std::string::npos);
  const std::string spin = error("spin:\n  min_inliers: 1\n");
  EXPECT_NE(spin.find("bad.yaml:2: spin: min_inliers"), std::string::npos) << spin;
  EXPECT_EQ(spin.find("spin: spin:"), std::string::npos) << spin;
  EXPECT_NE(error("label_rate_hz: 0\n").find("label_rate_hz"), std::string::npos);
  // Labels on a whole-microsecond grid only: 300 Hz would be 3333.3 us.
  EXPECT_NE(error("label_rate_hz: 300\n").find("3333.33 us is not a whole number"),
            std::string::npos);
  EXPECT_EQ(parseLabelConfig("label_rate_hz: 250\n", "ok.yaml").label_period_us, 4000);
  // A value out of range names its line and key.
  EXPECT_NE(error("contacts: auto\ntriangulation:\n  robust: true\n  inlier_px: 500\n")
                .find("bad.yaml:4: triangulation.inlier_px: value 500 out of range"),
            std::string::npos);
  EXPECT_NE(error("roi_margin_px: 6000\n").find("bad.yaml:1: roi_margin_px: value 6000"),
            std::string::npos);
  EXPECT_NE(error("visibility_margin_px: -100000\n").find("visibility_margin_px"),
            std::string::npos);
  EXPECT_NE(error("black_level_dn: 1e12\n").find("bad.yaml:1: black_level_dn: value 1e+12"),
            std::string::npos);
  EXPECT_NE(error("fit: {degree: 2}\nfit: {degree: 3}\n").find("bad.yaml:2: key 'fit' given twice"),
            std::string::npos);
  // The spin section's dot keys are named as written, at their own lines; values no lab uses
  // (a typo's 1e300) are refused at theirs.
  const std::string dots = error("spin:\n  enabled: true\n  min_dot_area_px: 0\n");
  EXPECT_NE(dots.find("bad.yaml:3: spin.min_dot_area_px: value 0 out of range"), std::string::npos)
      << dots;
  EXPECT_NE(error("spin:\n  max_dot_area_fraction: 2\n").find("spin.max_dot_area_fraction"),
            std::string::npos);
  for (const char* text :
       {"detector:\n  gain: 1e300\n", "detector:\n  min_area_px: 1e300\n",
        "detector:\n  max_distance_m: 1e300\n", "detector:\n  motion_threshold: 1e300\n",
        "spin:\n  magnus_margin_mps2: 1e300\n"}) {
    const std::string msg = error(text);
    EXPECT_NE(msg.find("bad.yaml:2: "), std::string::npos) << text << ": " << msg;
    EXPECT_NE(msg.find("value 1e+300 out of range"), std::string::npos) << text << ": " << msg;
  }
  EXPECT_NE(error("fit:\n  min_points: 2000000000\n").find("bad.yaml:2: fit.min_points"),
            std::string::npos);
  EXPECT_NE(error("contact_detection:\n  break_m: 0.01\n  window: 2000000000\n")
                .find("bad.yaml:3: contact_detection.window"),
            std::string::npos);
  EXPECT_NE(error("contact_detection:\n  confirm: 0\n").find("contact_detection.confirm"),
            std::string::npos);
  // Empty, or comments only: the defaults.
  EXPECT_EQ(parseLabelConfig("# nothing set\n", "empty.yaml").fit.degree, LabelConfig{}.fit.degree);
  EXPECT_THROW((void)loadLabelConfig("/nonexistent/label.yaml"), Error);
  // From a file, the lines are the file's own (comments included).
  const test_support::TempDir tmp("label_config");
  const auto file = tmp.path() / "c.yaml";
  std::ofstream(file) << "# one\n# two\n\n# four\ntriangulation:\n  # six\n  inlier_px: 500\n";
  try {
    (void)loadLabelConfig(file);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("c.yaml:7: triangulation.inlier_px"), std::string::npos)
        << e.what();
  }
}

TEST(Visibility, TheTableHidesABallBelowItFromACameraAbove) {
  CameraModel cam = frameCamera("c", Vec3(0, -0.2, 3.0));
  cam.world_from_camera = lookAt(Vec3(0.3, -0.2, 3.0), Vec3(0.3, 0, 0));
  EXPECT_TRUE(hiddenByTableOrNet(cam, Vec3(0.3, 0.1, -0.3)));
  EXPECT_FALSE(hiddenByTableOrNet(cam, Vec3(0.3, 0.1, 0.3)));
  // Behind the net, seen from low at one end.
  cam.world_from_camera = lookAt(Vec3(-2.5, 0, 0.08), Vec3(0, 0, 0.08));
  EXPECT_TRUE(hiddenByTableOrNet(cam, Vec3(1.0, 0.0, 0.06)));
  EXPECT_FALSE(hiddenByTableOrNet(cam, Vec3(1.0, 0.0, 0.5)));
}

TEST(ProjectLabels, ImageVelocityIsTheDerivativeOfTheProjection) {
  const CameraModel cam = testRig().cameras.back();
  std::vector<TrajectorySample> traj(1);
  traj[0].t_us = 1000;
  traj[0].p_m = Vec3(-0.2, 0.1, 0.3);
  traj[0].v_mps = Vec3(5.0, -1.0, 2.0);
  traj[0].segment = 0;
  const auto labels = projectLabels(cam, traj);
  ASSERT_EQ(labels.labels.size(), 1u);
  const double h = 1e-6;
  const Vec2 fd = (*project(cam, traj[0].p_m + traj[0].v_mps * h) -
                   *project(cam, traj[0].p_m - traj[0].v_mps * h)) /
                  (2 * h) * 1e-3;
  EXPECT_LT((labels.labels[0].velocity_px_per_ms - fd).norm(), 1e-5);
  EXPECT_NEAR(labels.labels[0].radius_px, apparentRadius(cam, traj[0].p_m, kBallRadiusM), 1e-12);
  EXPECT_TRUE(labels.labels[0].visible());
}

}  // namespace
}  // namespace rallies::label

namespace rallies::label {
namespace {

TEST(LabelConfigFile, TheShippedConfigHoldsTheDefaults) {
  const auto c = loadLabelConfig(std::filesystem::path(RALLIES_SOURCE_DIR) / "configs/label.yaml");
  const LabelConfig d;
  EXPECT_EQ(c.detector.hue_min, d.detector.hue_min);
  EXPECT_EQ(c.detector.hue_max, d.detector.hue_max);
  EXPECT_EQ(c.detector.saturation_min, d.detector.saturation_min);
  EXPECT_EQ(c.detector.value_min, d.detector.value_min);
  EXPECT_EQ(c.detector.close_px, d.detector.close_px);
  EXPECT_EQ(c.detector.open_px, d.detector.open_px);
  EXPECT_DOUBLE_EQ(c.detector.min_circularity, d.detector.min_circularity);
  EXPECT_DOUBLE_EQ(c.detector.min_circularity_still, d.detector.min_circularity_still);
  EXPECT_DOUBLE_EQ(c.detector.min_area_px, d.detector.min_area_px);
  EXPECT_DOUBLE_EQ(c.detector.max_distance_m, d.detector.max_distance_m);
  EXPECT_DOUBLE_EQ(c.detector.radius_tolerance, d.detector.radius_tolerance);
  EXPECT_DOUBLE_EQ(c.detector.min_moving_fraction, d.detector.min_moving_fraction);
  EXPECT_DOUBLE_EQ(c.triangulation.inlier_px, d.triangulation.inlier_px);
  EXPECT_DOUBLE_EQ(c.detection_sigma_px, d.detection_sigma_px);
  EXPECT_EQ(c.contacts, d.contacts);
  EXPECT_DOUBLE_EQ(c.contact_detection.break_m, d.contact_detection.break_m);
  EXPECT_EQ(c.contact_detection.max_gap_us, d.contact_detection.max_gap_us);
  EXPECT_EQ(c.fit.degree, d.fit.degree);
  EXPECT_EQ(c.fit.contact_guard_us, d.fit.contact_guard_us);
  EXPECT_EQ(c.fit.extrapolate_us, d.fit.extrapolate_us);
  EXPECT_EQ(c.velocity, d.velocity);
  EXPECT_EQ(c.label_period_us, d.label_period_us);
  EXPECT_DOUBLE_EQ(c.roi_margin_px, d.roi_margin_px);
  EXPECT_EQ(c.spin.enabled, d.spin.enabled);
  EXPECT_DOUBLE_EQ(c.spin.dots.min_ball_radius_px, d.spin.dots.min_ball_radius_px);
  EXPECT_DOUBLE_EQ(c.spin.dots.dark_ratio, d.spin.dots.dark_ratio);
  EXPECT_DOUBLE_EQ(c.spin.dots.limb_fraction, d.spin.dots.limb_fraction);
  EXPECT_DOUBLE_EQ(c.spin.dots.min_area_px, d.spin.dots.min_area_px);
  EXPECT_DOUBLE_EQ(c.spin.dots.max_area_fraction, d.spin.dots.max_area_fraction);
  EXPECT_NEAR(c.spin.hash_bin_rad, d.spin.hash_bin_rad, 1e-12);
  EXPECT_NEAR(c.spin.pair_tolerance_rad, d.spin.pair_tolerance_rad, 1e-12);
  EXPECT_NEAR(c.spin.inlier_rad, d.spin.inlier_rad, 1e-12);
  EXPECT_EQ(c.spin.min_inliers, d.spin.min_inliers);
  EXPECT_EQ(c.spin.min_orientations, d.spin.min_orientations);
  EXPECT_DOUBLE_EQ(c.spin.max_spin_rps, d.spin.max_spin_rps);
  EXPECT_NEAR(c.spin.outlier_rad, d.spin.outlier_rad, 1e-12);
  EXPECT_DOUBLE_EQ(c.spin.magnus_margin_mps2, d.spin.magnus_margin_mps2);
  EXPECT_DOUBLE_EQ(c.spin.magnus_ratio, d.spin.magnus_ratio);
  EXPECT_EQ(c.spin.pool_tolerance_us, d.spin.pool_tolerance_us);
}

}  // namespace
}  // namespace rallies::label
