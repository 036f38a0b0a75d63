// rallies import (sim::importRecording): a simulated recording's own files, assembled again
// from outside, read back as the same recording without its truth; every mismatch with the rig
// is an error naming the file or camera, and a failed import leaves nothing behind.
#include "rallies/sim/import.hpp"

#include <fstream>
#include <functional>
#include <iterator>
#include <sstream>

#include <gtest/gtest.h>

#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/io/dat.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/test_support/dat_file.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::sim {
namespace {

namespace fs = std::filesystem;

class Import : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test_support::TempDir("import");
    Rig rig;
    rig.name = "small";
    CameraModel ev;
    ev.name = "ev_top";
    ev.kind = CameraKind::Event;
    ev.width_px = 200;
    ev.height_px = 120;
    ev.fx_px = ev.fy_px = 110;
    ev.cx_px = 100;
    ev.cy_px = 60;
    ev.world_from_camera = lookAt(Vec3(0, 0, 3.2), Vec3(0, 0, 0), Vec3::UnitX());
    rig.cameras.push_back(ev);
    CameraModel fr = ev;
    fr.name = "fr_top";
    fr.kind = CameraKind::Frame;
    fr.frame_rate_hz = 200;
    fr.exposure_us = 1000;
    fr.bayer_pattern = "RGGB";
    rig.cameras.push_back(fr);
    RecordingConfig cfg;
    cfg.rig = rig;
    cfg.preset_name = "elite";
    cfg.preset = loadPreset(fs::path(RALLIES_SOURCE_DIR) / "configs/presets/elite.yaml");
    cfg.seed = 11;
    cfg.max_duration_s = 0.1;
    cfg.version = "test";
    cfg.frames = true;
    cfg.event_files = EventFileKind::Both;
    (void)writeRecording(cfg, sim());
  }
  static void TearDownTestSuite() { delete dir_; }
  static fs::path sim() { return dir_->path() / "sim"; }
  static fs::path path(const std::string& name) { return dir_->path() / name; }

  static ImportConfig config() {
    ImportConfig c;
    c.rig_file = sim() / "rig.yaml";
    c.lab = "tuebingen";
    c.event_files = {{"ev_top", sim() / "events/ev_top.raw"}};
    c.frame_files = {{"fr_top", sim() / "frames/fr_top.h5"}};
    c.version = "test";
    return c;
  }
  /// The simulated frame file rewritten to `to`, its description edited by `edit` and each
  /// trigger time mapped by `time`.
  static void copyFrames(const fs::path& to, const std::function<void(io::FrameFileInfo&)>& edit,
                         const std::function<TimeUs(TimeUs)>& time) {
    const io::Hdf5FrameReader in(sim() / "frames/fr_top.h5");
    io::FrameFileInfo info = in.info();
    edit(info);
    io::Hdf5FrameWriter w(to, info);
    for (std::uint64_t k = 0; k < in.frameCount(); ++k)
      w.write(time(in.triggerTimes()[k]), in.readFrame(k));
    w.close();
  }
  static std::string errorOf(const ImportConfig& c, const fs::path& out) {
    try {
      (void)importRecording(c, out);
    } catch (const Error& e) {
      return e.what();
    }
    return "no error";
  }
  static test_support::TempDir* dir_;
};
test_support::TempDir* Import::dir_ = nullptr;

TEST_F(Import, TheRecordingReadsBackWithTheSameFilesAndTimes) {
  const fs::path out = path("own");
  std::vector<std::string> heard;
  const ImportSummary s =
      importRecording(config(), out, [&](const ImportedFile& f) { heard.push_back(f.camera); });
  EXPECT_EQ(heard, (std::vector<std::string>{"ev_top", "fr_top"}));
  const RecordingInfo original = readRecordingInfo(sim());
  const RecordingInfo info = readRecordingInfo(out);
  EXPECT_EQ(info.lab, "tuebingen");
  EXPECT_TRUE(info.preset.empty());
  EXPECT_FALSE(info.has_seed);  // a real recording has no simulator seed
  EXPECT_TRUE(original.has_seed);
  EXPECT_EQ(info.rig.cameras.size(), original.rig.cameras.size());
  EXPECT_FALSE(fs::exists(out / "truth.h5"));
  ASSERT_EQ(info.event_files.size(), 1u);
  ASSERT_EQ(info.frame_files.size(), 1u);
  EXPECT_EQ(info.event_files[0].first, "ev_top");
  EXPECT_EQ(info.frame_files[0].first, "fr_top");

  // The events and frames are the original's, and the span covers them all.
  const auto events = io::readEventFile(info.event_files[0].second).events;
  EXPECT_EQ(events, io::readEventFile(original.event_files[0].second).events);
  ASSERT_FALSE(events.empty());
  ASSERT_EQ(s.event_files.size(), 1u);
  EXPECT_EQ(s.event_files[0].count, events.size());
  EXPECT_EQ(s.event_files[0].first_us, events.front().t_us);
  EXPECT_EQ(s.event_files[0].last_us, events.back().t_us);
  const io::Hdf5FrameReader frames(info.frame_files[0].second);
  const io::Hdf5FrameReader frames0(original.frame_files[0].second);
  ASSERT_EQ(frames.frameCount(), frames0.frameCount());
  EXPECT_EQ(frames.readFrame(3), frames0.readFrame(3));
  EXPECT_EQ(info.start_us, std::min(events.front().t_us, frames.triggerTimes().front()));
  EXPECT_EQ(info.end_us, std::max(events.back().t_us, frames.triggerTimes().back()) + 1);
  // The frames' triggers are the ones the event camera recorded.
  EXPECT_GT(s.event_files[0].triggers, 0u);
  ASSERT_TRUE(s.frame_files[0].trigger_offset_us.has_value());
  EXPECT_EQ(*s.frame_files[0].trigger_offset_us, 0.0);
  EXPECT_GE(info.start_us, original.start_us);
  EXPECT_LE(info.end_us, original.end_us + 1);

  // A RAW header without the sensor's size (older firmware): the rig's camera gives it.
  {
    std::ifstream in(sim() / "events/ev_top.raw", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (const std::string line :
         {"% format EVT3;height=120;width=200\n", "% geometry 200x120\n"}) {
      ASSERT_NE(bytes.find(line), std::string::npos) << line;
      bytes.erase(bytes.find(line), line.size());
    }
    std::ofstream(path("sizeless.raw"), std::ios::binary) << bytes;
    ImportConfig sizeless = config();
    sizeless.event_files = {{"ev_top", path("sizeless.raw")}};
    const ImportSummary si = importRecording(sizeless, path("sizeless"));
    ASSERT_EQ(si.event_files.size(), 1u);
    EXPECT_NE(si.event_files[0].converted.find("no sensor size"), std::string::npos);
    const RecordingInfo sized = readRecordingInfo(path("sizeless"));
    ASSERT_EQ(sized.event_files.size(), 1u);
    EXPECT_EQ(sized.event_files[0].second, path("sizeless/events/ev_top.raw"));
    EXPECT_EQ(io::readEventFile(sized.event_files[0].second).events, events);
    EXPECT_EQ(io::openEventFile(sized.event_files[0].second)->info().geometry,
              (SensorGeometry{200, 120}));
  }

  // Frames timed 1.5 ms late: the offset says so.
  {
    copyFrames(
        path("late.h5"), [](io::FrameFileInfo&) {}, [](TimeUs t) { return t + 1500; });
    ImportConfig lc = config();
    lc.frame_files = {{"fr_top", path("late.h5")}};
    const ImportSummary ls = importRecording(lc, path("late"));
    ASSERT_TRUE(ls.frame_files[0].trigger_offset_us.has_value());
    EXPECT_EQ(*ls.frame_files[0].trigger_offset_us, 1500.0);
    EXPECT_EQ(ls.frame_files[0].trigger_offset_camera, "ev_top");
  }
  // An event camera on a clock 1.5 ms ahead: named with the offset.
  {
    auto shifted = io::readEventFile(sim() / "events/ev_top.raw");
    for (auto& e : shifted.events) e.t_us += 1500;
    for (auto& t : shifted.triggers) t.t_us += 1500;
    auto w = io::createEventWriter(path("ahead.raw"), io::EventFormat::Evt3,
                                   SensorGeometry{200, 120}, {});
    w->write(shifted.events, shifted.triggers);
    w->close();
    ImportConfig ac = config();
    ac.event_files = {{"ev_top", path("ahead.raw")}};
    const ImportSummary as = importRecording(ac, path("ahead"));
    ASSERT_TRUE(as.frame_files[0].trigger_offset_us.has_value());
    EXPECT_EQ(*as.frame_files[0].trigger_offset_us, -1500.0);
    EXPECT_EQ(as.frame_files[0].trigger_offset_camera, "ev_top");
    EXPECT_FALSE(as.event_files[0].trigger_offset_us.has_value());  // the only event camera
    // Beside an event camera on the frames' clock: the two cameras' edges are 1.5 ms apart.
    {
      Rig two = loadRig(sim() / "rig.yaml");
      CameraModel copy = two.cameras[0];
      copy.name = "ev_two";
      two.cameras.push_back(copy);
      saveRig(two, path("two_rig.yaml"));
      ImportConfig tc = config();
      tc.rig_file = path("two_rig.yaml");
      tc.event_files = {{"ev_top", sim() / "events/ev_top.raw"}, {"ev_two", path("ahead.raw")}};
      const ImportSummary ts = importRecording(tc, path("two"));
      ASSERT_EQ(ts.event_files.size(), 2u);
      ASSERT_TRUE(ts.event_files[1].trigger_offset_us.has_value());
      EXPECT_EQ(*ts.event_files[1].trigger_offset_us, 1500.0);
      EXPECT_EQ(ts.event_files[1].trigger_offset_camera, "ev_top");
      EXPECT_EQ(*ts.event_files[0].trigger_offset_us, -1500.0);
      EXPECT_EQ(*ts.frame_files[0].trigger_offset_us, -1500.0);  // the camera furthest off
      EXPECT_EQ(ts.frame_files[0].trigger_offset_camera, "ev_two");
    }
    EXPECT_TRUE(as.event_files[0].shares_time);
    EXPECT_TRUE(s.event_files[0].shares_time);
    // Ten seconds ahead: its events meet no frame's time.
    for (auto& e : shifted.events) e.t_us += 10'000'000;
    for (auto& t : shifted.triggers) t.t_us += 10'000'000;
    auto far =
        io::createEventWriter(path("far.raw"), io::EventFormat::Evt3, SensorGeometry{200, 120}, {});
    far->write(shifted.events, shifted.triggers);
    far->close();
    ac.event_files = {{"ev_top", path("far.raw")}};
    EXPECT_FALSE(importRecording(ac, path("far")).event_files[0].shares_time);
  }

  // EVT 2.1 in the legacy byte order with a header that does not say so: read as the import was
  // told, and converted, since later readers would not be told.
  {
    const fs::path legacy = path("legacy21.raw");
    (void)io::convertEventFile(sim() / "events/ev_top.raw", legacy, io::EventFormat::Evt21, {},
                               true);
    std::ifstream in(legacy, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    const std::string key = ";endianness=legacy";
    ASSERT_NE(bytes.find(key), std::string::npos);
    bytes.erase(bytes.find(key), key.size());
    std::ofstream(legacy, std::ios::binary | std::ios::trunc) << bytes;
    ImportConfig c21 = config();
    c21.event_files = {{"ev_top", legacy}};
    c21.evt21_legacy = true;
    const ImportSummary s21 = importRecording(c21, path("legacy21"));
    EXPECT_NE(s21.event_files[0].converted.find("legacy (as given)"), std::string::npos)
        << s21.event_files[0].converted;
    const auto back = io::readEventFile(readRecordingInfo(path("legacy21")).event_files[0].second);
    EXPECT_EQ(back.events, events);
    // With the header naming the order, the file is copied as it is.
    ImportConfig named = config();
    named.event_files = {{"ev_top", path("named21.raw")}};
    named.evt21_legacy = true;
    (void)io::convertEventFile(sim() / "events/ev_top.raw", path("named21.raw"),
                               io::EventFormat::Evt21, {}, true);
    const ImportSummary sn = importRecording(named, path("named21"));
    EXPECT_TRUE(sn.event_files[0].converted.empty()) << sn.event_files[0].converted;
  }

  // Linked instead of copied; other formats by their extension.
  ImportConfig c = config();
  c.symlink = true;
  c.event_files = {{"ev_top", sim() / "events/ev_top.hdf5"}};
  (void)importRecording(c, path("linked"));
  EXPECT_TRUE(fs::is_symlink(path("linked/events/ev_top.hdf5")));
  EXPECT_EQ(io::readEventFile(path("linked/events/ev_top.hdf5")).events, events);
}

TEST_F(Import, MismatchesWithTheRigAreErrorsAndLeaveNothing) {
  ImportConfig c = config();
  c.event_files = {{"ev_gone", sim() / "events/ev_top.raw"}};
  EXPECT_NE(errorOf(c, path("x")).find("camera 'ev_gone' is not in the rig"), std::string::npos);
  c = config();
  c.event_files = {{"fr_top", sim() / "events/ev_top.raw"}};
  c.frame_files.clear();
  EXPECT_NE(errorOf(c, path("x")).find("camera 'fr_top' is not an event camera"),
            std::string::npos);
  c = config();
  c.frame_files = {{"ev_top", sim() / "frames/fr_top.h5"}};
  EXPECT_NE(errorOf(c, path("x")).find("camera 'ev_top' is given twice"), std::string::npos);
  c = config();
  c.frame_files = {{"fr_top", sim() / "events/ev_top.raw"}};
  EXPECT_NE(errorOf(c, path("x")).find("ev_top.raw"), std::string::npos);
  c = config();
  c.lab = "my lab";
  EXPECT_NE(errorOf(c, path("x")).find("lab name 'my lab'"), std::string::npos);
  c = config();
  c.event_files.clear();
  EXPECT_NE(errorOf(c, path("x")).find("at least one event camera"), std::string::npos);
  c = config();
  c.event_files = {{"ev_top", sim() / "events"}};
  EXPECT_NE(errorOf(c, path("x")).find("is not a file"), std::string::npos);

  // A rig whose camera has another sensor size than the file.
  Rig rig = loadRig(sim() / "rig.yaml");
  rig.cameras[0].width_px = 320;
  rig.cameras[0].cx_px = 160;
  saveRig(rig, path("wide_rig.yaml"));
  c = config();
  c.rig_file = path("wide_rig.yaml");
  const std::string wide = errorOf(c, path("x"));
  EXPECT_NE(wide.find("camera 'ev_top' is 320x120 in the rig"), std::string::npos) << wide;
  // A file whose header names another camera.
  {
    std::ifstream in(sim() / "events/ev_top.raw", std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const std::string from = "% camera_name ev_top", to = "% camera_name ev_two";
    ASSERT_NE(bytes.find(from), std::string::npos);
    bytes.replace(bytes.find(from), from.size(), to);
    std::ofstream(path("other.raw"), std::ios::binary) << bytes;
  }
  c = config();
  c.event_files = {{"ev_top", path("other.raw")}};
  EXPECT_NE(errorOf(c, path("x")).find("holds the events of camera 'ev_two', not of 'ev_top'"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(path("x")));

  // Frame times in nanoseconds: their spacing is not the camera's rate.
  {
    copyFrames(
        path("ns.h5"), [](io::FrameFileInfo&) {}, [](TimeUs t) { return t * 1000; });
    c = config();
    c.frame_files = {{"fr_top", path("ns.h5")}};
    const std::string msg = errorOf(c, path("x"));
    EXPECT_NE(msg.find("its triggers are a median 5000000 us apart, but camera 'fr_top' runs at "
                       "200 Hz in the rig (5000 us)"),
              std::string::npos)
        << msg;
  }

  // Frames of another mosaic or exposure than the rig's camera (the labelling takes both from
  // the file: the first finds no ball, the second moves every frame's time).
  {
    for (const bool bayer : {true, false}) {
      const fs::path f = path(bayer ? "bggr.h5" : "short.h5");
      copyFrames(
          f,
          [&](io::FrameFileInfo& info) {
            if (bayer)
              info.bayer_pattern = "BGGR";
            else
              info.exposure_us = 200;
          },
          [](TimeUs t) { return t; });
      c = config();
      c.frame_files = {{"fr_top", f}};
      const std::string msg = errorOf(c, path("x"));
      EXPECT_NE(msg.find(bayer ? "a BGGR mosaic, but camera 'fr_top' is RGGB in the rig"
                               : "frames exposed 200 us, but camera 'fr_top' is exposed 1000 us"),
                std::string::npos)
          << msg;
    }
    EXPECT_FALSE(fs::exists(path("x")));
  }

  // A read error names what the import chose where that is the likelier cause than damage: a
  // byte order against the header's; the rig's sensor size for a file that gives none.
  {
    (void)io::convertEventFile(sim() / "events/ev_top.raw", path("legacy.raw"),
                               io::EventFormat::Evt21, {}, true);
    c = config();
    c.event_files = {{"ev_top", path("legacy.raw")}};
    c.evt21_legacy = false;
    const std::string msg = errorOf(c, path("x"));
    EXPECT_NE(msg.find("its header gives the legacy byte order, which --evt21-byte-order normal "
                       "overrode: leave the option out"),
              std::string::npos)
        << msg;
    std::vector<std::pair<std::uint32_t, std::uint32_t>> records;
    for (std::uint32_t i = 0; i < 100; ++i)
      records.emplace_back(i * 10, io::dat::cdData(150 + i % 20, 100 + i % 40, 1));
    std::ofstream(path("sizeless.dat"), std::ios::binary)
        << test_support::datFile("% Version 2\n", records);
    c = config();
    c.event_files = {{"ev_top", path("sizeless.dat")}};
    const std::string dat_msg = errorOf(c, path("x"));
    EXPECT_NE(dat_msg.find("the file's header gives no sensor size, and camera 'ev_top' is "
                           "200x120 in the rig: is that its size?"),
              std::string::npos)
        << dat_msg;
    EXPECT_FALSE(fs::exists(path("x")));
  }

  // An existing recording is not overwritten.
  fs::create_directories(path("full"));
  std::ofstream(path("full/recording.yaml")) << "lab: A\n";
  EXPECT_NE(errorOf(config(), path("full")).find("exists and is not an empty folder"),
            std::string::npos);
  std::ifstream in(path("full/recording.yaml"));
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(in), {}), "lab: A\n");
}

TEST_F(Import, LabNamesBeyondTheSimulatedOnesReadBack) {
  EXPECT_TRUE(validLabName("A"));
  EXPECT_TRUE(validLabName("lab-3_tue"));
  EXPECT_FALSE(validLabName(""));
  EXPECT_FALSE(validLabName("a/b"));
  EXPECT_FALSE(validLabName(std::string(33, 'x')));
}

}  // namespace
}  // namespace rallies::sim
