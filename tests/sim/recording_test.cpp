// A short recording written to disk and read back: layout, events, truth, stats.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <tuple>

#include <sstream>

#include <gtest/gtest.h>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/recording_stats.hpp"
#include "rallies/sim/scene.hpp"
#include "rallies/sim/truth.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::sim {
namespace {

namespace fs = std::filesystem;

/// A small rig: one low-resolution event camera above the table.
Rig smallRig() {
  Rig rig;
  rig.name = "small";
  CameraModel c;
  c.name = "ev_top";
  c.kind = CameraKind::Event;
  c.width_px = 200;
  c.height_px = 120;
  c.fx_px = c.fy_px = 110;
  c.cx_px = 100;
  c.cy_px = 60;
  c.world_from_camera = lookAt(Vec3(0, 0, 3.2), Vec3(0, 0, 0), Vec3::UnitX());
  rig.cameras.push_back(c);
  return rig;
}

RecordingConfig smallConfig() {
  RecordingConfig cfg;
  cfg.rig = smallRig();
  cfg.preset_name = "elite";
  cfg.preset = loadPreset(fs::path(RALLIES_SOURCE_DIR) / "configs/presets/elite.yaml");
  cfg.seed = 11;
  cfg.max_duration_s = 0.6;
  cfg.version = "test";
  cfg.event_files = EventFileKind::Both;
  return cfg;
}

class RecordingTest : public ::testing::Test {
 protected:
  test_support::TempDir tmp_{"rec"};
  fs::path dir_ = tmp_.path();
};

// A folder of recordings given where one recording is read: the error says what it holds.
TEST_F(RecordingTest, AFolderOfRecordingsIsNamedAsSuch) {
  const auto message = [](const fs::path& dir) {
    try {
      readRecordingInfo(dir);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(dir_).find("is not a recording (no recording.yaml)"), std::string::npos);
  for (const char* name : {"rally_00001", "rally_00000"}) {
    fs::create_directories(dir_ / name);
    std::ofstream(dir_ / name / "recording.yaml") << "{}\n";
  }
  const std::string two = message(dir_);
  EXPECT_NE(two.find("a folder of 2 recordings (" + (dir_ / "rally_00000").string() + ", ...)"),
            std::string::npos)
      << two;
}

TEST_F(RecordingTest, WritesAReadableRecordingWithTruth) {
  const auto summary = writeRecording(smallConfig(), dir_ / "rally_00000");
  ASSERT_EQ(summary.cameras.size(), 1u);
  EXPECT_NEAR(summary.duration_s, 0.6, 1e-6);
  const auto info = readRecordingInfo(dir_ / "rally_00000");
  EXPECT_EQ(info.rig.cameras.size(), 1u);
  ASSERT_EQ(info.event_files.size(), 1u);
  EXPECT_EQ(info.event_files[0].first, "ev_top");
  // Both files hold the same, time-ordered events and the 200 Hz triggers.
  const auto raw = io::readEventFile(dir_ / "rally_00000/events/ev_top.raw");
  const auto h5 = io::readEventFile(dir_ / "rally_00000/events/ev_top.hdf5");
  EXPECT_EQ(raw.events.size(), summary.cameras[0].events);
  EXPECT_EQ(raw.events, h5.events);
  EXPECT_TRUE(std::is_sorted(raw.events.begin(), raw.events.end(),
                             [](const Event& a, const Event& b) { return a.t_us < b.t_us; }));
  EXPECT_EQ(raw.triggers.size(), 2u * 120u);  // rising and falling edge every 5 ms over 0.6 s
  // Truth: 1 kHz ball states and the camera's view of the ball.
  const auto ball = io::readTable(dir_ / "rally_00000/truth.h5", "ball");
  EXPECT_EQ(ball.rows(), 601u);
  const auto view = io::readTable(dir_ / "rally_00000/truth.h5", "cameras/ev_top");
  EXPECT_EQ(view.rows(), 601u);
  // Stats see the same events, and the ball makes some of them.
  const auto st = recordingStats(dir_ / "rally_00000");
  ASSERT_EQ(st.cameras.size(), 1u);
  EXPECT_EQ(st.cameras[0].events, raw.events.size());
  EXPECT_GT(st.cameras[0].ball_events, 0u);
  EXPECT_LT(st.cameras[0].ball_events, st.cameras[0].events);
  EXPECT_NEAR(st.cameras[0].mean_rate_mevps, double(raw.events.size()) / 0.6 * 1e-6, 1e-9);
  EXPECT_GE(st.cameras[0].max_rate_100ms_mevps, st.cameras[0].mean_rate_mevps * 0.99);
  // The 10 ms series: 60 bins holding every event, the ball's among them, and its largest ten
  // consecutive bins are at least the largest 100 ms window.
  const auto& series = st.cameras[0].events_10ms;
  ASSERT_EQ(series.size(), 60u);
  ASSERT_EQ(st.cameras[0].ball_events_10ms.size(), 60u);
  std::uint64_t in_series = 0, ball_in_series = 0, best10 = 0;
  for (std::size_t b = 0; b < series.size(); ++b) {
    in_series += series[b];
    ball_in_series += st.cameras[0].ball_events_10ms[b];
    EXPECT_LE(st.cameras[0].ball_events_10ms[b], series[b]);
    if (b + 10 <= series.size()) {
      std::uint64_t w = 0;
      for (std::size_t k = b; k < b + 10; ++k) w += series[k];
      best10 = std::max(best10, w);
    }
  }
  EXPECT_EQ(in_series, raw.events.size());
  EXPECT_EQ(ball_in_series, st.cameras[0].ball_events);
  EXPECT_GE(double(best10) / 0.1 * 1e-6, st.cameras[0].max_rate_100ms_mevps - 1e-9);
  {
    // A length that is no multiple of 100 ms (a real camera's): the window ending at the end
    // counts too, so the last events are not left out of the maximum.
    const fs::path cut = dir_ / "cut";
    fs::copy(dir_ / "rally_00000", cut, fs::copy_options::recursive);
    const auto cut_info = readRecordingInfo(cut);
    std::stringstream yaml;
    yaml << std::ifstream(cut / "recording.yaml").rdbuf();
    std::string text = yaml.str();
    const std::string key = "end_us: " + std::to_string(cut_info.end_us);
    ASSERT_NE(text.find(key), std::string::npos);
    const TimeUs end = cut_info.end_us - 35000;
    text.replace(text.find(key), key.size(), "end_us: " + std::to_string(end));
    std::ofstream(cut / "recording.yaml") << text;
    // By hand: the five whole windows from the start and the one ending at the end.
    const TimeUs span = end - cut_info.start_us;
    std::vector<std::uint64_t> windows(6, 0);
    for (const auto& e : raw.events) {
      const TimeUs rel = e.t_us - cut_info.start_us;
      if (rel < 500000) ++windows[std::size_t(rel / 100000)];
      if (rel >= span - 100000 && rel <= span) ++windows[5];
    }
    const auto sc = recordingStats(cut);
    EXPECT_DOUBLE_EQ(sc.cameras[0].max_rate_100ms_mevps,
                     double(*std::max_element(windows.begin(), windows.end())) / 0.1 * 1e-6);
    EXPECT_GE(sc.cameras[0].max_rate_100ms_mevps, double(windows[5]) / 0.1 * 1e-6);
    fs::remove_all(cut);
  }
  EXPECT_EQ(st.preset, "elite");
  EXPECT_EQ(findRecordings(dir_).size(), 1u);
  // One recording of one camera: the median of the per-camera maxima is that camera's.
  const auto ds = datasetStats({dir_ / "rally_00000"});
  EXPECT_DOUBLE_EQ(ds.median_max_rate_100ms_mevps, st.cameras[0].max_rate_100ms_mevps);
  EXPECT_DOUBLE_EQ(ds.max_rate_100ms_mevps, st.cameras[0].max_rate_100ms_mevps);
  // ... and the highest recording's mean rate is its mean rate.
  EXPECT_DOUBLE_EQ(ds.max_recording_rate_mevps, st.cameras[0].mean_rate_mevps);
  EXPECT_DOUBLE_EQ(ds.max_recording_rate_mevps, ds.mean_rate_mevps);
  // The truth readers see the same table: states on the 1 kHz rows, contacts in time order.
  const TruthBall truth = TruthBall::read(dir_ / "rally_00000");
  EXPECT_EQ(truth.rows(), ball.rows());
  const std::size_t r = 300;
  const auto st300 = truth.at(truth.time(r));
  EXPECT_DOUBLE_EQ(st300.p_m.x(), ball.at(r, ball.column("x_m")));
  EXPECT_DOUBLE_EQ(st300.v_mps.z(), ball.at(r, ball.column("vz_mps")));
  EXPECT_DOUBLE_EQ(st300.w_radps.y(), ball.at(r, ball.column("wy_radps")));
  const auto contacts = readTruthContacts(dir_ / "rally_00000");
  EXPECT_EQ(contacts.size(), io::readTable(dir_ / "rally_00000/truth.h5", "contacts").rows());
  for (std::size_t k = 1; k < contacts.size(); ++k)
    EXPECT_LE(contacts[k - 1].t_us, contacts[k].t_us);
  for (const auto& c : contacts) {
    if (c.type == physics::ContactType::Table) {
      EXPECT_NEAR(c.p_m.z(), kBallRadiusM, 1e-3);
    }
  }
  EXPECT_THROW(TruthBall::read(dir_), Error);  // not a recording
}

TEST(DatasetStats, CombinesRecordingsOfDifferentRates) {
  // Two recordings: one camera at 1 Mev/s for 2 s (maximum 1.5 over 100 ms), and two cameras for
  // 1 s at 0.5 and 2.5 Mev/s (maxima 0.8 and 4.0).
  const auto camera = [](const char* name, double rate, double duration, double max_rate) {
    CameraStats c;
    c.name = name;
    c.duration_s = duration;
    c.events = std::uint64_t(rate * 1e6 * duration);
    c.ball_events = c.events / 10;
    c.mean_rate_mevps = rate;
    c.max_rate_100ms_mevps = max_rate;
    return c;
  };
  RecordingStats a, b;
  a.duration_s = 2;
  a.max_speed_mps = 12;
  a.cameras = {camera("ev_a1", 1.0, 2, 1.5)};
  b.duration_s = 1;
  b.max_spin_rps = 80;
  b.cameras = {camera("ev_a1", 0.5, 1, 0.8), camera("ev_b2", 2.5, 1, 4.0)};
  const DatasetStats ds = datasetStats({a, b});
  ASSERT_EQ(ds.recordings.size(), 2u);
  EXPECT_DOUBLE_EQ(ds.duration_s, 3.0);
  EXPECT_NEAR(ds.mean_rate_mevps, (2.0 + 0.5 + 2.5) / 4.0, 1e-12);  // events over camera-seconds
  EXPECT_DOUBLE_EQ(ds.max_rate_100ms_mevps, 4.0);
  EXPECT_DOUBLE_EQ(ds.median_max_rate_100ms_mevps, 1.5);  // of 0.8, 1.5, 4.0
  EXPECT_NEAR(ds.max_recording_rate_mevps, 1.5, 1e-12);   // b: 3 M events over 2 camera-seconds
  EXPECT_NEAR(ds.ball_share, 0.1, 1e-6);
  EXPECT_DOUBLE_EQ(ds.max_speed_mps, 12);
  EXPECT_DOUBLE_EQ(ds.max_spin_rps, 80);
}

TEST(DatasetStats, SeriesFileHoldsEveryBinOfEveryCamera) {
  RecordingStats r;
  r.dir = "data/rally_00003";
  CameraStats a, b;
  a.name = "ev_a1";
  a.events_10ms = {1200, 0, 35};
  a.ball_events_10ms = {100, 0, 35};
  b.name = "ev_b2";
  b.events_10ms = {7};
  b.ball_events_10ms = {0};
  r.cameras = {a, b};
  const DatasetStats ds = datasetStats({r});
  const test_support::TempDir tmp("series");
  const auto path = tmp / "series.csv";
  writeEventSeries(ds, path);
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(),
            "recording,camera,t_ms,events,ball_events,rate_mevps\n"
            "rally_00003,ev_a1,0,1200,100,0.1200\n"
            "rally_00003,ev_a1,10,0,0,0.0000\n"
            "rally_00003,ev_a1,20,35,35,0.0035\n"
            "rally_00003,ev_b2,0,7,0,0.0007\n");
  EXPECT_THROW(writeEventSeries(ds, "/nonexistent-dir/series.csv"), Error);
}

TEST(TruthBall, InterpolatesLinearlyAndHoldsAtTheEnds) {
  io::Table t{{"t_us", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "wx_radps", "wy_radps",
               "wz_radps"},
              {}};
  t.addRow({1000, 0, 0, 0, 1, 2, 3, 10, 20, 30});
  t.addRow({2000, 1, -2, 4, 3, 2, 1, 30, 20, 10});
  const TruthBall b(t);
  EXPECT_TRUE(b.covers(1500));
  EXPECT_FALSE(b.covers(999));
  EXPECT_FALSE(b.covers(2001));
  const auto mid = b.at(1250);
  EXPECT_NEAR(mid.p_m.x(), 0.25, 1e-12);
  EXPECT_NEAR(mid.p_m.y(), -0.5, 1e-12);
  EXPECT_NEAR(mid.v_mps.x(), 1.5, 1e-12);
  EXPECT_NEAR(mid.w_radps.z(), 25.0, 1e-12);
  EXPECT_NEAR(b.at(0).p_m.z(), 0.0, 1e-12);     // held before the first row
  EXPECT_NEAR(b.at(9000).p_m.z(), 4.0, 1e-12);  // and after the last
  io::Table one = t;
  one.values.resize(one.columns.size());
  EXPECT_THROW(TruthBall{one}, Error);
  io::Table no_spin{{"t_us", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps"}, {}};
  EXPECT_THROW(TruthBall{no_spin}, Error);
}

TEST(TruthContacts, RejectsAnUnknownContactType) {
  const test_support::TempDir tmp("truth_contacts");
  const fs::path& dir = tmp.path();
  io::Table c{{"t_us", "type", "x_m", "y_m", "z_m", "vx_in_mps", "vy_in_mps", "vz_in_mps",
               "vx_out_mps", "vy_out_mps", "vz_out_mps"},
              {}};
  c.addRow({2000, 0, 0.1, 0.2, 0.02, 1, 0, -2, 1, 0, 2});
  c.addRow({1000, 3, 1.5, 0, 0.3, -5, 0, 0, 5, 0, 1});
  io::writeTables(dir / "truth.h5", {{"contacts", c}});
  const auto ok = readTruthContacts(dir);
  ASSERT_EQ(ok.size(), 2u);
  EXPECT_EQ(ok[0].type, physics::ContactType::Racket);  // sorted by time
  EXPECT_EQ(ok[1].type, physics::ContactType::Table);
  EXPECT_DOUBLE_EQ(ok[1].v_out_mps.z(), 2.0);
  c.addRow({3000, 7, 0, 0, 0, 0, 0, 0, 0, 0, 0});
  io::writeTables(dir / "truth.h5", {{"contacts", c}});
  EXPECT_THROW(readTruthContacts(dir), Error);
}

// Each event camera's pixel model is written with the recording and read back as it was drawn.
TEST_F(RecordingTest, RecordsEachEventCamerasSensorParameters) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.1;
  cfg.randomise_sensor = false;
  cfg.sensor.contrast_on = 0.41;
  cfg.sensor.contrast_off = 0.37;
  cfg.sensor.cutoff_hz = 321.5;
  cfg.sensor.refractory_us = 77;
  cfg.sensor.shot_noise_rate_hz = 0.123;
  writeRecording(cfg, dir_ / "fixed");
  const auto fixed = readRecordingInfo(dir_ / "fixed");
  ASSERT_EQ(fixed.event_sensors.size(), fixed.event_files.size());
  ASSERT_TRUE(fixed.event_sensors[0].has_value());
  const EventSensorConfig& s = *fixed.event_sensors[0];
  EXPECT_DOUBLE_EQ(s.contrast_on, 0.41);
  EXPECT_DOUBLE_EQ(s.contrast_off, 0.37);
  EXPECT_DOUBLE_EQ(s.cutoff_hz, 321.5);
  EXPECT_EQ(s.refractory_us, 77);
  EXPECT_DOUBLE_EQ(s.shot_noise_rate_hz, 0.123);
  // Drawn parameters come back inside the ranges they were drawn from, and differ from the base.
  cfg.randomise_sensor = true;
  writeRecording(cfg, dir_ / "drawn");
  const auto drawn = readRecordingInfo(dir_ / "drawn");
  ASSERT_TRUE(drawn.event_sensors.at(0).has_value());
  const EventSensorConfig& d = *drawn.event_sensors[0];
  const EventSensorRanges r = labSensorRanges('A');
  EXPECT_GE(d.contrast_on, r.contrast_lo);
  EXPECT_LE(d.contrast_on, r.contrast_hi);
  EXPECT_GE(d.cutoff_hz, r.cutoff_lo_hz);
  EXPECT_LE(d.cutoff_hz, r.cutoff_hi_hz);
  EXPECT_NE(d.cutoff_hz, 321.5);
  // A recording.yaml without the sensor entries (not made by the simulator) reads without them.
  std::ifstream in(dir_ / "fixed/recording.yaml");
  std::ostringstream kept;
  std::string line;
  bool skipping = false;
  while (std::getline(in, line)) {
    const auto indent = line.find_first_not_of(' ');
    if (line.find("sensor:") != std::string::npos) {
      skipping = true;
      continue;
    }
    if (skipping && indent != std::string::npos && indent > 4) continue;
    skipping = false;
    kept << line << "\n";
  }
  in.close();
  std::ofstream(dir_ / "fixed/recording.yaml") << kept.str();
  const auto bare = readRecordingInfo(dir_ / "fixed");
  ASSERT_EQ(bare.event_sensors.size(), 1u);
  EXPECT_FALSE(bare.event_sensors[0].has_value());
}

TEST_F(RecordingTest, AMalformedRecordingYamlIsAnErrorNamingTheLine) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.05;
  writeRecording(cfg, dir_ / "good");
  std::stringstream text;
  text << std::ifstream(dir_ / "good/recording.yaml").rdbuf();
  const std::string good = text.str();
  const auto withYaml = [&](const std::string& from, const std::string& to) {
    const auto at = good.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    std::string bad = good;
    bad.replace(at, from.size(), to);
    std::ofstream(dir_ / "good/recording.yaml") << bad;
    try {
      (void)readRecordingInfo(dir_ / "good");
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(withYaml("end_us: 50000", "end_us: 1e23").find("end_us must lie in [0, 1e15] us"),
            std::string::npos);
  EXPECT_NE(withYaml("start_us: 0", "start_us: 90000").find("end_us (50000) is before start_us"),
            std::string::npos);
  // The event camera's name: twice, or not in the rig.
  const std::string entry = good.substr(good.find("  - name: ev_top"));
  const std::string cam = entry.substr(0, entry.find("\n    sensor:"));
  EXPECT_NE(withYaml(cam, cam + "\n" + cam).find("camera 'ev_top' is listed twice"),
            std::string::npos);
  EXPECT_NE(withYaml("  - name: ev_top", "  - name: ev_gone").find("not in the recording's rig"),
            std::string::npos);
  // A file of another camera (the simulator writes the camera's name into it).
  {
    std::stringstream raw;
    raw << std::ifstream(dir_ / "good/events/ev_top.raw", std::ios::binary).rdbuf();
    std::string bytes = raw.str();
    const std::string from = "% camera_name ev_top", to = "% camera_name ev_two";
    ASSERT_NE(bytes.find(from), std::string::npos);
    bytes.replace(bytes.find(from), from.size(), to);
    std::ofstream(dir_ / "good/events/other.raw", std::ios::binary) << bytes;
  }
  EXPECT_NE(withYaml("file: events/ev_top.raw", "file: events/other.raw")
                .find("holds the events of camera 'ev_two', not of 'ev_top'"),
            std::string::npos);
  std::ofstream(dir_ / "good/recording.yaml") << good;
  EXPECT_NO_THROW((void)readRecordingInfo(dir_ / "good"));
  // 50 ms, shorter than one 100 ms window: the recording's mean is its only window's rate.
  const auto st = recordingStats(dir_ / "good");
  ASSERT_EQ(st.cameras.size(), 1u);
  EXPECT_DOUBLE_EQ(st.cameras[0].max_rate_100ms_mevps, st.cameras[0].mean_rate_mevps);
}

TEST_F(RecordingTest, DeterministicBySeed) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.2;
  cfg.event_files = EventFileKind::Evt3;
  writeRecording(cfg, dir_ / "a");
  writeRecording(cfg, dir_ / "b");
  EXPECT_EQ(io::readEventFile(dir_ / "a/events/ev_top.raw").events,
            io::readEventFile(dir_ / "b/events/ev_top.raw").events);
}

TEST_F(RecordingTest, OlderRawVersionsHoldTheSameEvents) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.1;
  cfg.event_files = EventFileKind::Evt3;
  writeRecording(cfg, dir_ / "evt3");
  const auto events = io::readEventFile(dir_ / "evt3/events/ev_top.raw");
  ASSERT_FALSE(events.events.empty());
  for (const auto& [version, format, legacy] :
       {std::tuple{RawVersion::Evt2, io::EventFormat::Evt2, false},
        std::tuple{RawVersion::Evt21, io::EventFormat::Evt21, false},
        std::tuple{RawVersion::Evt21Legacy, io::EventFormat::Evt21, true}}) {
    cfg.raw_version = version;
    const fs::path dir = dir_ / ("v" + std::to_string(int(version)));
    writeRecording(cfg, dir);
    const fs::path file = readRecordingInfo(dir).event_files.at(0).second;
    const auto reader = io::openEventFile(file);
    EXPECT_EQ(reader->info().format, format);
    EXPECT_EQ(reader->info().legacy_byte_order, legacy);
    const auto back = io::readEventFile(file);
    EXPECT_EQ(back.events, events.events) << int(version);
    EXPECT_EQ(back.triggers, events.triggers) << int(version);
  }
}

// A camera records the same whichever other cameras are simulated with it: its sensor draw and
// noise are keyed on its place among the rig's event cameras, not among those chosen.
TEST_F(RecordingTest, ACameraRecordsTheSameWhateverOthersAreChosen) {
  auto cfg = smallConfig();
  CameraModel second = cfg.rig.cameras[0];
  second.name = "ev_side";
  second.world_from_camera = lookAt(Vec3(0, -3.0, 1.5), Vec3(0, 0, 0.2));
  cfg.rig.cameras.push_back(second);
  cfg.max_duration_s = 0.1;
  cfg.event_files = EventFileKind::Evt3;
  cfg.event_cameras = {"ev_top", "ev_side"};
  writeRecording(cfg, dir_ / "both");
  cfg.event_cameras = {"ev_side"};
  writeRecording(cfg, dir_ / "one");
  const auto both = readRecordingInfo(dir_ / "both"), one = readRecordingInfo(dir_ / "one");
  ASSERT_EQ(both.event_sensors.size(), 2u);
  ASSERT_EQ(one.event_sensors.size(), 1u);
  EXPECT_EQ(both.event_sensors[1]->contrast_on, one.event_sensors[0]->contrast_on);
  EXPECT_EQ(both.event_sensors[1]->refractory_us, one.event_sensors[0]->refractory_us);
  EXPECT_EQ(io::readEventFile(dir_ / "both/events/ev_side.raw").events,
            io::readEventFile(dir_ / "one/events/ev_side.raw").events);
}

// With a maximum duration, the shots listed are those the recording holds.
TEST_F(RecordingTest, AShortenedRecordingListsOnlyItsOwnShots) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.05;  // before the serve's hit: the toss only
  cfg.event_files = EventFileKind::Evt3;
  const auto summary = writeRecording(cfg, dir_ / "short");
  const auto shots = io::readTable(dir_ / "short/truth.h5", "shots");
  EXPECT_EQ(shots.rows(), summary.shots);
  const auto ball = io::readTable(dir_ / "short/truth.h5", "ball");
  const double t_last = ball.at(ball.rows() - 1, ball.column("t_us"));
  const auto t = shots.column("t_us");
  for (std::size_t r = 0; r < shots.rows(); ++r) EXPECT_LE(shots.at(r, t), t_last);
  cfg.max_duration_s = 1.5;
  const auto longer = writeRecording(cfg, dir_ / "longer");
  EXPECT_LT(summary.shots, longer.shots);
}

// Lighting randomisation: a factor per rally, drawn in the range by (seed, rally), written to the
// metadata, and changing what the cameras see; a bad range fails before anything is written.
TEST_F(RecordingTest, LightScaleIsDrawnPerRallyAndRecorded) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.1;
  cfg.event_files = EventFileKind::Evt3;
  const auto lightOf = [](const fs::path& dir) {
    return config::Node::loadFile(dir / "recording.yaml")["light_scale"].asDouble();
  };
  writeRecording(cfg, dir_ / "plain");
  EXPECT_DOUBLE_EQ(lightOf(dir_ / "plain"), 1.0);
  cfg.light_scale_lo = cfg.light_scale_hi = 0.5;
  writeRecording(cfg, dir_ / "half");
  EXPECT_DOUBLE_EQ(lightOf(dir_ / "half"), 0.5);
  EXPECT_NE(io::readEventFile(dir_ / "plain/events/ev_top.raw").events,
            io::readEventFile(dir_ / "half/events/ev_top.raw").events);
  cfg.light_scale_lo = 0.4;
  cfg.light_scale_hi = 0.9;
  std::vector<double> drawn;
  for (std::size_t rally = 0; rally < 3; ++rally) {
    cfg.rally_index = rally;
    const fs::path dir = dir_ / ("r" + std::to_string(rally));
    writeRecording(cfg, dir);
    drawn.push_back(lightOf(dir));
    EXPECT_GE(drawn.back(), 0.4);
    EXPECT_LE(drawn.back(), 0.9);
  }
  EXPECT_NE(drawn[0], drawn[1]);
  cfg.rally_index = 1;
  writeRecording(cfg, dir_ / "again");
  EXPECT_DOUBLE_EQ(lightOf(dir_ / "again"), drawn[1]);
  cfg.light_scale_lo = 0.9;
  cfg.light_scale_hi = 0.4;
  EXPECT_THROW(writeRecording(cfg, dir_ / "bad"), Error);
  EXPECT_FALSE(fs::exists(dir_ / "bad"));
  cfg.light_scale_lo = cfg.light_scale_hi = 0.0;
  EXPECT_THROW(writeRecording(cfg, dir_ / "bad"), Error);
}

// Colour randomisation: the drawn colours stay in their documented ranges (a blue-to-green table,
// tinted grey floor and walls), differ between draws, and leave the rest of the look alone.
TEST(RandomiseLook, DrawsTableFloorAndWallsInTheirRanges) {
  std::mt19937_64 rng(5);
  const LabLook base = labLook('A');
  std::vector<double> tables;
  for (int i = 0; i < 200; ++i) {
    const LabLook l = randomiseLook(base, rng);
    EXPECT_GE(luminance(l.table_rgb), 0.06 - 1e-9);
    EXPECT_LE(luminance(l.table_rgb), 0.25 + 1e-9);
    EXPECT_LT(l.table_rgb.x(), std::max(l.table_rgb.y(), l.table_rgb.z()));  // blue or green
    EXPECT_GE(luminance(l.floor_rgb), 0.08 - 1e-9);
    EXPECT_LE(luminance(l.floor_rgb), 0.35 + 1e-9);
    EXPECT_GE(luminance(l.wall_rgb), 0.03 - 1e-9);
    EXPECT_LE(luminance(l.wall_rgb), 0.2 + 1e-9);
    for (int c = 0; c < 3; ++c) {  // a tint of at most +-25 % around a grey
      EXPECT_LE(l.floor_rgb[c], 1.25 / 0.75 * l.floor_rgb.minCoeff() + 1e-9);
    }
    EXPECT_EQ(l.ball_rgb, base.ball_rgb);
    EXPECT_EQ(l.light_level, base.light_level);
    tables.push_back(luminance(l.table_rgb));
  }
  EXPECT_LT(*std::min_element(tables.begin(), tables.end()), 0.08);
  EXPECT_GT(*std::max_element(tables.begin(), tables.end()), 0.23);
}

// Light randomisation: a unit direction 50 to 85 degrees above the horizon from every side, an
// ambient share in 0.4 to 0.7, and nothing else changed.
TEST(RandomiseLight, DrawsDirectionAndAmbientInTheirRanges) {
  std::mt19937_64 rng(9);
  const LabLook base = labLook('A');
  double min_el = 90, max_el = 0, min_amb = 1, max_amb = 0;
  int quadrants[4] = {0, 0, 0, 0};
  for (int i = 0; i < 400; ++i) {
    const LabLook l = randomiseLight(base, rng);
    EXPECT_NEAR(l.light_dir.norm(), 1.0, 1e-12);
    const double el = std::asin(l.light_dir.z()) * 180.0 / kPi;
    EXPECT_GE(el, 50.0 - 1e-9);
    EXPECT_LE(el, 85.0 + 1e-9);
    ++quadrants[(l.light_dir.x() >= 0 ? 0 : 1) + (l.light_dir.y() >= 0 ? 0 : 2)];
    EXPECT_GE(l.ambient, 0.4);
    EXPECT_LE(l.ambient, 0.7);
    min_el = std::min(min_el, el);
    max_el = std::max(max_el, el);
    min_amb = std::min(min_amb, l.ambient);
    max_amb = std::max(max_amb, l.ambient);
    EXPECT_EQ(l.table_rgb, base.table_rgb);
    EXPECT_EQ(l.ball_rgb, base.ball_rgb);
    EXPECT_EQ(l.light_level, base.light_level);
  }
  EXPECT_LT(min_el, 53.0);
  EXPECT_GT(max_el, 82.0);
  EXPECT_LT(min_amb, 0.43);
  EXPECT_GT(max_amb, 0.67);
  for (const int q : quadrants) EXPECT_GT(q, 60);
}

TEST_F(RecordingTest, BallBrightnessIsDrawnPerRallyAndRecorded) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.1;
  cfg.event_files = EventFileKind::Evt3;
  const auto meta = [](const fs::path& dir) {
    return config::Node::loadFile(dir / "recording.yaml");
  };
  writeRecording(cfg, dir_ / "plain");
  EXPECT_DOUBLE_EQ(meta(dir_ / "plain")["ball_brightness"].asDouble(), 1.0);
  const auto orange = meta(dir_ / "plain")["look"]["ball_rgb"].asDoubles(3);
  EXPECT_DOUBLE_EQ(orange[0], labLook('A').ball_rgb.x());
  cfg.ball_brightness_lo = 0.3;
  cfg.ball_brightness_hi = 0.9;
  std::vector<double> drawn;
  for (std::size_t rally = 0; rally < 3; ++rally) {
    cfg.rally_index = rally;
    const fs::path dir = dir_ / ("r" + std::to_string(rally));
    writeRecording(cfg, dir);
    drawn.push_back(meta(dir)["ball_brightness"].asDouble());
    EXPECT_GE(drawn.back(), 0.3);
    EXPECT_LE(drawn.back(), 0.9);
    const auto rgb = meta(dir)["look"]["ball_rgb"].asDoubles(3);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(rgb[std::size_t(c)], orange[std::size_t(c)] * drawn.back(), 1e-9);
  }
  EXPECT_NE(drawn[0], drawn[1]);
  // Its own stream: the table and the light are those of the plain rally.
  EXPECT_EQ(meta(dir_ / "r0")["look"]["table_rgb"].asDoubles(3),
            meta(dir_ / "plain")["look"]["table_rgb"].asDoubles(3));
  EXPECT_DOUBLE_EQ(meta(dir_ / "r0")["light_scale"].asDouble(), 1.0);
  // A darker ball gives other events; the same rally gives the same ones.
  EXPECT_NE(io::readEventFile(dir_ / "plain/events/ev_top.raw").events,
            io::readEventFile(dir_ / "r0/events/ev_top.raw").events);
  cfg.rally_index = 0;
  writeRecording(cfg, dir_ / "again");
  EXPECT_EQ(io::readEventFile(dir_ / "again/events/ev_top.raw").events,
            io::readEventFile(dir_ / "r0/events/ev_top.raw").events);
  cfg.ball_brightness_lo = 0.9;
  cfg.ball_brightness_hi = 0.3;
  EXPECT_THROW(writeRecording(cfg, dir_ / "bad"), Error);
  cfg.ball_brightness_lo = 0.5;
  cfg.ball_brightness_hi = 2.0;
  EXPECT_THROW(writeRecording(cfg, dir_ / "bad2"), Error);
}

TEST_F(RecordingTest, RandomisedLightIsRecordedAndDeterministicAndKeepsTheColours) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.05;
  cfg.event_files = EventFileKind::Evt3;
  cfg.randomise_look = true;
  writeRecording(cfg, dir_ / "colours");
  cfg.randomise_light = true;
  writeRecording(cfg, dir_ / "a");
  writeRecording(cfg, dir_ / "b");
  const auto look = [](const fs::path& dir) {
    return config::Node::loadFile(dir / "recording.yaml")["look"];
  };
  EXPECT_EQ(look(dir_ / "a")["light_dir"].asDoubles(3), look(dir_ / "b")["light_dir"].asDoubles(3));
  EXPECT_EQ(look(dir_ / "a")["ambient"].asDouble(), look(dir_ / "b")["ambient"].asDouble());
  EXPECT_TRUE(look(dir_ / "a")["light_randomised"].asBool());
  EXPECT_FALSE(look(dir_ / "colours")["light_randomised"].asBool());
  EXPECT_EQ(look(dir_ / "colours")["ambient"].asDouble(), labLook('A').ambient);
  EXPECT_NE(look(dir_ / "a")["ambient"].asDouble(), labLook('A').ambient);
  // Its own random stream: the colours drawn with --randomise-look stay the same.
  EXPECT_EQ(look(dir_ / "a")["table_rgb"].asDoubles(3),
            look(dir_ / "colours")["table_rgb"].asDoubles(3));
  // Another light, other events.
  const auto bytes = [](const fs::path& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  EXPECT_NE(bytes(dir_ / "a/events/ev_top.raw"), bytes(dir_ / "colours/events/ev_top.raw"));
}

TEST_F(RecordingTest, SetLightIsUsedAndRecorded) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.05;
  cfg.event_files = EventFileKind::Evt3;
  writeRecording(cfg, dir_ / "lab");
  cfg.light_dir = Vec3(-0.3, 0.4, 1.0);
  cfg.ambient = 0.45;
  writeRecording(cfg, dir_ / "set");
  const auto look = [](const fs::path& dir) {
    return config::Node::loadFile(dir / "recording.yaml")["look"];
  };
  const auto d = look(dir_ / "set")["light_dir"].asDoubles(3);
  const Vec3 want = cfg.light_dir->normalized();
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(d[k], want[k], 1e-9);
  EXPECT_EQ(look(dir_ / "set")["ambient"].asDouble(), 0.45);
  EXPECT_EQ(look(dir_ / "lab")["ambient"].asDouble(), labLook('A').ambient);
  const auto bytes = [](const fs::path& f) {
    std::ifstream in(f, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  EXPECT_NE(bytes(dir_ / "set/events/ev_top.raw"), bytes(dir_ / "lab/events/ev_top.raw"));
  // A light below the horizon, or an ambient share outside [0, 1]: errors, nothing written.
  cfg.light_dir = Vec3(0.2, 0.1, -1.0);
  EXPECT_THROW(writeRecording(cfg, dir_ / "below"), Error);
  cfg.light_dir = Vec3(0.2, 0.1, 1.0);
  cfg.ambient = 1.5;
  EXPECT_THROW(writeRecording(cfg, dir_ / "bright"), Error);
  EXPECT_FALSE(fs::exists(dir_ / "below"));
  EXPECT_FALSE(fs::exists(dir_ / "bright"));
  // A direction whose norm overflows (or underflows) is the same direction (it had become zero:
  // no directional light).
  cfg.ambient = 0.45;
  for (const double scale : {1e300, 1e-300}) {
    cfg.light_dir = Vec3(-0.3, 0.4, 1.0) * scale;
    const fs::path out = dir_ / (scale > 1 ? "huge" : "tiny");
    writeRecording(cfg, out);
    const auto got = look(out)["light_dir"].asDoubles(3);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 1e-9) << scale;
  }
}

TEST_F(RecordingTest, RandomisedLookIsRecordedAndDeterministic) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.05;
  cfg.event_files = EventFileKind::Evt3;
  cfg.randomise_look = true;
  writeRecording(cfg, dir_ / "a");
  writeRecording(cfg, dir_ / "b");
  const auto look = [](const fs::path& dir) {
    return config::Node::loadFile(dir / "recording.yaml")["look"]["table_rgb"].asDoubles(3);
  };
  EXPECT_EQ(look(dir_ / "a"), look(dir_ / "b"));
  EXPECT_NE(look(dir_ / "a"), std::vector<double>({0.05, 0.12, 0.30}));  // lab A's own table
  cfg.rally_index = 1;
  writeRecording(cfg, dir_ / "c");
  EXPECT_NE(look(dir_ / "a"), look(dir_ / "c"));
}

// A recording whose frames were removed after labelling: an error where frames are needed, read
// without them where only events, labels and truth are.
TEST_F(RecordingTest, FramesRemovedAfterLabellingAreOptionalWhereOnlyEventsAreRead) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.1;
  CameraModel fr = cfg.rig.cameras.front();  // a frame camera in the rig, not simulated
  fr.name = "fr_gone";
  fr.kind = CameraKind::Frame;
  fr.frame_rate_hz = 200;
  fr.exposure_us = 1000;
  fr.bayer_pattern = "RGGB";
  cfg.rig.cameras.push_back(fr);
  const fs::path rec = dir_ / "rally_00000";
  (void)writeRecording(cfg, rec);
  // The frame camera the recording would have had, its file gone.
  std::string yaml;
  {
    std::ifstream in(rec / "recording.yaml");
    yaml.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string empty = "frame_cameras:\n  []";
  ASSERT_NE(yaml.find(empty), std::string::npos) << yaml;
  yaml.replace(yaml.find(empty), empty.size(),
               "frame_cameras:\n  - name: fr_gone\n    file: frames/fr_gone.h5");
  std::ofstream(rec / "recording.yaml") << yaml;
  try {
    (void)readRecordingInfo(rec);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fr_gone.h5' is missing"), std::string::npos) << e.what();
  }
  const RecordingInfo info = readRecordingInfo(rec, FrameFiles::Optional);
  EXPECT_TRUE(info.frame_files.empty());
  EXPECT_EQ(info.missing_frame_cameras, std::vector<std::string>{"fr_gone"});
  ASSERT_EQ(info.event_files.size(), 1u);
  EXPECT_EQ(recordingStats(rec).cameras.size(), 1u);  // the statistics need events only
}

TEST_F(RecordingTest, BadRequestsFailClearly) {
  auto cfg = smallConfig();
  cfg.max_duration_s = 0.05;
  cfg.event_cameras = {"nope"};
  EXPECT_THROW(writeRecording(cfg, dir_ / "x"), Error);
  EXPECT_FALSE(fs::exists(dir_ / "x"));  // nothing half-written left behind
  // A frame camera off the shared 200 Hz trigger the event cameras record.
  cfg = smallConfig();
  cfg.max_duration_s = 0.05;
  CameraModel fc = cfg.rig.cameras[0];
  fc.name = "fr_slow";
  fc.kind = CameraKind::Frame;
  fc.frame_rate_hz = 150;
  fc.exposure_us = 500;
  cfg.rig.cameras.push_back(fc);
  cfg.frames = true;
  try {
    writeRecording(cfg, dir_ / "y");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("fr_slow runs at 150"), std::string::npos) << e.what();
  }
  fs::create_directories(dir_ / "full");
  std::ofstream(dir_ / "full/file") << "x";
  try {
    writeRecording(smallConfig(), dir_ / "full");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not empty"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)readRecordingInfo(dir_ / "full"), Error);
  EXPECT_THROW((void)findRecordings(dir_ / "missing"), Error);
  // Data sets of data sets: found at any depth, a recording's own folders not searched.
  for (const char* sub : {"set_b/rally_00001", "set_a/rally_00000", "set_a/rally_00000/events/x"}) {
    fs::create_directories(dir_ / "nested" / sub);
    std::ofstream(dir_ / "nested" / sub / "recording.yaml") << "{}\n";
  }
  const auto nested = findRecordings(dir_ / "nested");
  ASSERT_EQ(nested.size(), 2u);
  EXPECT_EQ(nested[0], dir_ / "nested/set_a/rally_00000");
  EXPECT_EQ(nested[1], dir_ / "nested/set_b/rally_00001");
}

}  // namespace
}  // namespace rallies::sim

namespace rallies::sim {
namespace {

TEST(LabSensorRanges, TheDimmerLabHasMoreShotNoiseAndLowerThresholds) {
  const EventSensorRanges a = labSensorRanges('A');
  const EventSensorRanges b = labSensorRanges('B');
  EXPECT_GT(b.shot_lo_hz, a.shot_lo_hz);
  EXPECT_GT(b.shot_hi_hz, a.shot_hi_hz);
  // Lab A's cameras are the less sensitive ones (Table I's lower rates there).
  EXPECT_GT(a.contrast_lo, b.contrast_lo);
  EXPECT_GT(a.contrast_hi, b.contrast_hi);
  // Every draw from either is a valid sensor (randomise validates).
  std::mt19937_64 rng(3);
  for (int i = 0; i < 200; ++i) {
    EXPECT_NO_THROW(randomise(EventSensorConfig{}, rng, a));
    const EventSensorConfig c = randomise(EventSensorConfig{}, rng, b);
    EXPECT_GE(c.shot_noise_rate_hz, b.shot_lo_hz);
    EXPECT_LE(c.shot_noise_rate_hz, b.shot_hi_hz);
  }
  EXPECT_THROW(labSensorRanges('C'), Error);
}

TEST(LabSensorRanges, TheDetectorsDataKeepLabAsFormerContrast) {
  // scripts/detector-data passes these files for lab A so that it makes the data the shipped
  // model was trained on: lab A's ranges with the contrast it had then (0.3 to 0.55), and for the
  // wide sets the shot noise of both labs as well.
  const auto read = [](const std::string& name) {
    std::ifstream in(std::string(RALLIES_SOURCE_DIR) + "/configs/" + name);
    EXPECT_TRUE(in.good()) << name;
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  const EventSensorRanges a = labSensorRanges('A');
  const EventSensorRanges pinned =
      parseEventSensorRanges(read("sensor_ranges_detector_a.yaml"), "detector_a", a);
  EXPECT_EQ(pinned.contrast_lo, 0.3);
  EXPECT_EQ(pinned.contrast_hi, 0.55);
  EXPECT_EQ(pinned.shot_lo_hz, a.shot_lo_hz);
  EXPECT_EQ(pinned.shot_hi_hz, a.shot_hi_hz);
  EXPECT_EQ(pinned.cutoff_lo_hz, a.cutoff_lo_hz);
  EXPECT_EQ(pinned.refractory_hi_us, a.refractory_hi_us);
  const EventSensorRanges wide = parseEventSensorRanges(read("sensor_ranges_wide.yaml"), "wide", a);
  EXPECT_EQ(wide.contrast_lo, 0.3);
  EXPECT_EQ(wide.contrast_hi, 0.55);
  EXPECT_EQ(wide.shot_lo_hz, 0.02);
  EXPECT_EQ(wide.shot_hi_hz, 0.9);
}

}  // namespace
}  // namespace rallies::sim
