#include "rallies/sim/recording.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cmath>
#include <fstream>
#include <optional>
#include <random>
#include <sstream>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/io/hdf5_tables.hpp"

namespace rallies::sim {

namespace fs = std::filesystem;

namespace {

std::uint64_t mix(std::uint64_t a, std::uint64_t b) {
  // splitmix64 of a combination: independent streams per (seed, rally, camera).
  std::uint64_t z = a * 0x9E3779B97F4A7C15ull + b + 0x632BE59BD9B4E019ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

/// A per-rally factor of a domain randomisation: lo when the range is a point, else drawn
/// uniformly in [lo, hi] from its own stream of (seed, rally).
double drawnFactor(double lo, double hi, std::uint64_t seed, std::size_t rally,
                   std::uint64_t stream) {
  if (!(hi > lo)) return lo;
  std::mt19937_64 rng(mix(mix(seed, rally), stream));
  return lo + (hi - lo) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
}

/// Throws unless 0 < lo <= hi <= max.
void checkFactorRange(const char* what, double lo, double hi, double max) {
  if (!(lo > 0.0 && lo <= hi && hi <= max)) {
    std::ostringstream m;
    m << what << " range [" << lo << ", " << hi << "]: need 0 < low <= high <= " << max;
    throw Error(m.str());
  }
}

TimeUs toUs(double t_s) {
  return TimeUs(std::llround(t_s * 1e6));
}

void emitSensor(YAML::Emitter& y, const EventSensorConfig& c) {
  y << YAML::BeginMap;
  y << YAML::Key << "contrast_on" << YAML::Value << c.contrast_on;
  y << YAML::Key << "contrast_off" << YAML::Value << c.contrast_off;
  y << YAML::Key << "threshold_mismatch" << YAML::Value << c.threshold_mismatch;
  y << YAML::Key << "refractory_us" << YAML::Value << c.refractory_us;
  y << YAML::Key << "cutoff_hz" << YAML::Value << c.cutoff_hz;
  y << YAML::Key << "shot_noise_rate_hz" << YAML::Value << c.shot_noise_rate_hz;
  y << YAML::Key << "leak_rate_hz" << YAML::Value << c.leak_rate_hz;
  y << YAML::Key << "hot_pixel_fraction" << YAML::Value << c.hot_pixel_fraction;
  y << YAML::Key << "hot_pixel_rate_hz" << YAML::Value << c.hot_pixel_rate_hz;
  y << YAML::EndMap;
}

}  // namespace

std::vector<PlayerAnimator> makePlayers(const Rally& rally, std::uint64_t seed) {
  std::mt19937_64 rng(mix(seed, rally.index + 1000003));
  std::vector<PlayerAnimator> players;
  players.emplace_back(Side::A, rally.rackets[0], randomPlayerLook(rng));
  players.emplace_back(Side::B, rally.rackets[1], randomPlayerLook(rng));
  return players;
}

std::vector<PlayerAnimator> makePlayers(const Rally& rally, std::uint64_t seed,
                                        const RallyPreset& preset,
                                        RacketTimeline::Handover handover) {
  if (!preset.show_players) return {};
  // Looks are drawn for both sides in the same order whoever stands there, so that a preset's
  // people do not change with the other side's kind.
  std::mt19937_64 rng(mix(seed, rally.index + 1000003));
  const std::array<PlayerLook, 2> looks{randomPlayerLook(rng), randomPlayerLook(rng)};
  std::vector<PlayerAnimator> players;
  for (const Side side : {Side::A, Side::B}) {
    const std::size_t i = indexOf(side);
    switch (preset.players[i]) {
      case PlayerKind::Human:
        players.emplace_back(side, rally.rackets[i], looks[i], handover);
        break;
      case PlayerKind::Cannon:
        players.emplace_back(side, std::vector<RacketHit>{}, looks[i]);
        break;
      case PlayerKind::Robot:
        break;
    }
  }
  return players;
}

std::vector<RobotAnimator> makeRobots(const Rally& rally, const RallyPreset& preset) {
  std::vector<RobotAnimator> robots;
  if (!preset.show_players) return robots;
  for (const Side side : {Side::A, Side::B}) {
    const std::size_t i = indexOf(side);
    if (preset.players[i] == PlayerKind::Robot) {
      robots.emplace_back(side, rally.rackets[i], rally.trajectory.startTime(),
                          rally.trajectory.endTime());
    }
  }
  return robots;
}

std::vector<Primitive> presetStatics(const RallyPreset& preset) {
  if (!preset.hasCannon()) return {};
  return cannonPrimitives(preset.cannon);
}

EventSensorRanges labSensorRanges(char lab) {
  // Chosen with the players' motion and the labs' light so that the event rates come near the
  // paper's Table I (docs/simulation.md): lab A's cameras less sensitive (contrast 0.4 to 0.7)
  // than lab B's (0.3 to 0.55), which is dimmer and noisier.
  EventSensorRanges r;
  r.contrast_lo = 0.4;
  r.contrast_hi = 0.7;
  r.shot_hi_hz = 0.3;
  if (lab == 'B') {
    r.contrast_lo = 0.3;
    r.contrast_hi = 0.55;
    r.shot_lo_hz = 0.15;
    r.shot_hi_hz = 0.9;
  } else if (lab != 'A') {
    throw Error(std::string("unknown lab '") + lab + "' (expected A or B)");
  }
  return r;
}

namespace {
RecordingSummary writeRecordingInto(const RecordingConfig& cfg, const fs::path& dir,
                                    const std::function<void(double)>& progress);
}  // namespace

RecordingSummary writeRecording(const RecordingConfig& cfg, const fs::path& dir,
                                const std::function<void(double)>& progress) {
  if (fs::exists(dir) && !fs::is_empty(dir)) {
    throw Error("recording folder '" + dir.string() + "' exists and is not empty");
  }
  const bool existed = fs::exists(dir);
  try {
    return writeRecordingInto(cfg, dir, progress);
  } catch (...) {
    // No half-written recording is left behind (a rerun would find the folder not empty).
    std::error_code ec;
    if (existed) {
      for (const auto& entry : fs::directory_iterator(dir, ec)) fs::remove_all(entry.path(), ec);
    } else {
      fs::remove_all(dir, ec);
    }
    throw;
  }
}

namespace {
RecordingSummary writeRecordingInto(const RecordingConfig& cfg, const fs::path& dir,
                                    const std::function<void(double)>& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  checkFactorRange("light scale", cfg.light_scale_lo, cfg.light_scale_hi, 4.0);
  checkFactorRange("ball brightness", cfg.ball_brightness_lo, cfg.ball_brightness_hi, 1.5);
  if (cfg.light_dir) {
    const Vec3& d = *cfg.light_dir;
    if (!(d.allFinite() && d.z() > 0.0))
      throw Error(
          fmt::format("light direction ({:g}, {:g}, {:g}): needs a positive z (a light "
                      "above the horizon)",
                      d.x(), d.y(), d.z()));
  }
  if (cfg.ambient && !(*cfg.ambient >= 0.0 && *cfg.ambient <= 1.0))
    throw Error("ambient share " + std::to_string(*cfg.ambient) + ": needs 0 <= ambient <= 1");
  if (fs::exists(dir) && !fs::is_empty(dir)) {
    throw Error("recording folder '" + dir.string() + "' exists and is not empty");
  }
  fs::create_directories(dir / "events");

  const RallyGenerator gen(cfg.preset, cfg.environment, cfg.seed);
  const Rally rally = gen.generate(cfg.rally_index);
  LabLook look = labLook(cfg.lab);
  const double light_scale =
      drawnFactor(cfg.light_scale_lo, cfg.light_scale_hi, cfg.seed, cfg.rally_index, 0x4c494748);
  look.light_level *= light_scale;
  if (cfg.randomise_look) {
    std::mt19937_64 rng(mix(mix(cfg.seed, cfg.rally_index), 0x4c4f4f4b));
    look = randomiseLook(look, rng);
  }
  // Scaled to its largest component first: a direction of 1e300 or 1e-300 would overflow or
  // underflow its norm, and normalized() would give zero (no directional light, unsaid).
  if (cfg.light_dir) {
    const Vec3& d = *cfg.light_dir;
    look.light_dir = (d / d.cwiseAbs().maxCoeff()).normalized();
  }
  if (cfg.ambient) look.ambient = *cfg.ambient;
  if (cfg.randomise_light) {
    std::mt19937_64 rng(mix(mix(cfg.seed, cfg.rally_index), 0x53554e));
    look = randomiseLight(look, rng);
  }
  const double ball_brightness = drawnFactor(cfg.ball_brightness_lo, cfg.ball_brightness_hi,
                                             cfg.seed, cfg.rally_index, 0x42414c4c);
  look.ball_rgb *= ball_brightness;
  const DynamicScene scene(
      rally, makePlayers(rally, cfg.seed, cfg.preset, cfg.racket_handover), look,
      makeRobots(rally, cfg.preset),
      makeWalkers(cfg.preset.background_people, look, mix(mix(cfg.seed, rally.index), 0x5741)));
  std::vector<Primitive> statics = staticScene(look);
  for (const auto& p : presetStatics(cfg.preset)) statics.push_back(p);
  const double t_start = rally.trajectory.startTime();
  double t_end = rally.trajectory.endTime();
  if (cfg.max_duration_s > 0) t_end = std::min(t_end, t_start + cfg.max_duration_s);
  const TimeUs t0 = toUs(t_start), t1 = toUs(t_end);
  if (t0 < 0) throw Error("rally starts before time zero");

  // Which event cameras, and each one's place among the rig's event cameras: its streams (sensor
  // draw, noise) are keyed on that, so a camera records the same whichever others are chosen.
  std::vector<std::size_t> cams, cam_keys;
  {
    const auto all = cfg.rig.indicesOf(CameraKind::Event);
    for (std::size_t j = 0; j < all.size(); ++j) {
      const auto& name = cfg.rig.cameras[all[j]].name;
      if (cfg.event_cameras.empty() || std::find(cfg.event_cameras.begin(), cfg.event_cameras.end(),
                                                 name) != cfg.event_cameras.end()) {
        cams.push_back(all[j]);
        cam_keys.push_back(j);
      }
    }
  }
  // An unknown name, or a camera of the other kind: an Error naming it.
  for (const auto& want : cfg.event_cameras)
    if (cfg.rig.camera(want).kind != CameraKind::Event)
      throw Error("camera '" + want + "' is a frame camera, not an event camera (--frame-cameras)");
  if (cams.empty()) throw Error("the rig has no event camera to simulate");

  // Sensor parameters per camera, deterministic by (seed, rally, camera).
  std::vector<EventSensorConfig> sensors;
  const EventSensorRanges ranges = cfg.ranges ? *cfg.ranges : labSensorRanges(cfg.lab);
  for (std::size_t k = 0; k < cams.size(); ++k) {
    std::mt19937_64 rng(mix(mix(cfg.seed, cfg.rally_index), 17 + cam_keys[k]));
    sensors.push_back(cfg.randomise_sensor ? randomise(cfg.sensor, rng, ranges) : cfg.sensor);
  }

  RecordingSummary summary;
  summary.dir = dir;
  summary.duration_s = t_end - t_start;
  // The shots the recording holds (with --max-duration, those before its end).
  for (const auto& s : rally.shots) {
    if (s.t_s > t_end) continue;
    ++summary.shots;
    summary.max_speed_mps = std::max(summary.max_speed_mps, s.speed_mps);
    summary.max_spin_rps = std::max(summary.max_spin_rps, s.spin_rps);
  }
  summary.cameras.resize(cams.size());

  // Truth tables.
  std::vector<io::NamedTable> tables;
  {
    io::Table ball{{"t_us", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "wx_radps",
                    "wy_radps", "wz_radps"},
                   {}};
    const double dt = 1.0 / cfg.truth_rate_hz;
    for (double t = t_start; t <= t_end + 1e-9; t += dt) {
      const auto s = rally.trajectory.stateAt(std::min(t, t_end));
      ball.addRow({double(toUs(t)), s.p_m.x(), s.p_m.y(), s.p_m.z(), s.v_mps.x(), s.v_mps.y(),
                   s.v_mps.z(), s.w_radps.x(), s.w_radps.y(), s.w_radps.z()});
    }
    tables.push_back({"ball", std::move(ball)});
    io::Table contacts{{"t_us", "type", "x_m", "y_m", "z_m", "vx_in_mps", "vy_in_mps", "vz_in_mps",
                        "vx_out_mps", "vy_out_mps", "vz_out_mps"},
                       {}};
    for (const auto& c : rally.contacts) {
      if (c.t_s > t_end) break;
      contacts.addRow({double(toUs(c.t_s)), double(int(c.type)), c.before.p_m.x(), c.before.p_m.y(),
                       c.before.p_m.z(), c.before.v_mps.x(), c.before.v_mps.y(), c.before.v_mps.z(),
                       c.after.v_mps.x(), c.after.v_mps.y(), c.after.v_mps.z()});
    }
    tables.push_back({"contacts", std::move(contacts)});
    io::Table shots{{"t_us", "hitter", "kind", "outcome", "speed_mps", "spin_rps", "wx_radps",
                     "wy_radps", "wz_radps", "target_x_m", "target_y_m", "target_z_m"},
                    {}};
    for (const auto& s : rally.shots) {
      if (s.t_s > t_end) continue;
      shots.addRow({double(toUs(s.t_s)), double(int(s.hitter)), double(int(s.kind)),
                    double(int(s.outcome)), s.speed_mps, s.spin_rps, s.spin_radps.x(),
                    s.spin_radps.y(), s.spin_radps.z(), s.target_m.x(), s.target_m.y(),
                    s.target_m.z()});
    }
    tables.push_back({"shots", std::move(shots)});
  }

  // Frame cameras (optional).
  std::vector<std::size_t> frame_cams;
  if (cfg.frames) {
    for (std::size_t i : cfg.rig.indicesOf(CameraKind::Frame)) {
      const auto& name = cfg.rig.cameras[i].name;
      if (cfg.frame_cameras.empty() || std::find(cfg.frame_cameras.begin(), cfg.frame_cameras.end(),
                                                 name) != cfg.frame_cameras.end()) {
        frame_cams.push_back(i);
      }
    }
    for (const auto& want : cfg.frame_cameras)
      if (cfg.rig.camera(want).kind != CameraKind::Frame)
        throw Error("camera '" + want + "' is an event camera, not a frame camera (--cameras)");
    // The event cameras record the frame trigger: every frame camera must run on it.
    for (std::size_t i : frame_cams) {
      const CameraModel& fc = cfg.rig.cameras[i];
      if (cfg.event_options.trigger_rate_hz > 0 &&
          std::abs(fc.frame_rate_hz - cfg.event_options.trigger_rate_hz) > 1e-9)
        throw Error("frame camera " + fc.name + " runs at " + std::to_string(fc.frame_rate_hz) +
                    " Hz but the shared frame trigger the event cameras record is at " +
                    std::to_string(cfg.event_options.trigger_rate_hz) + " Hz");
    }
    fs::create_directories(dir / "frames");
  }
  summary.frame_cameras.resize(frame_cams.size());

  // Truth of what each camera sees of the ball.
  std::vector<io::Table> views(cams.size());
  std::vector<io::Table> frame_views(frame_cams.size());
  const auto frameJob = [&](std::size_t f) {
    const CameraModel& cam = cfg.rig.cameras[frame_cams[f]];
    const CameraRenderer renderer(cam, statics, look);
    io::FrameFileInfo fi;
    fi.width_px = cam.width_px;
    fi.height_px = cam.height_px;
    fi.bit_depth = cfg.frame_options.bit_depth;
    fi.bayer_pattern = cam.bayer_pattern.empty() ? "RGGB" : cam.bayer_pattern;
    fi.camera_name = cam.name;
    fi.exposure_us =
        cfg.frame_options.exposure_us > 0 ? cfg.frame_options.exposure_us : cam.exposure_us;
    const fs::path path = dir / "frames" / (cam.name + ".h5");
    io::Hdf5FrameWriter writer(path, fi);
    const TimeUs period = TimeUs(std::llround(1e6 / cam.frame_rate_hz));
    std::uint64_t n = 0;
    // Truth of what the camera sees of the ball at mid-exposure, per frame.
    io::Table fv{{"trigger_us", "t_us", "u_px", "v_px", "r_px", "in_image", "occluded"}, {}};
    for (TimeUs t = ((t0 + period - 1) / period) * period; t + TimeUs(fi.exposure_us) <= t1;
         t += period) {
      const auto frame = renderBayerFrame(
          renderer, scene, double(t) * 1e-6, cfg.frame_options,
          mix(mix(cfg.seed, cfg.rally_index), 5000 + f * 100003 + std::uint64_t(t)));
      writer.write(t, frame);
      const double t_mid = double(t) * 1e-6 + 0.5 * fi.exposure_us * 1e-6;
      const BallView b = viewBall(renderer, scene, t_mid);
      fv.addRow({double(t), double(toUs(t_mid)), b.centre_px.x(), b.centre_px.y(), b.radius_px,
                 b.in_image ? 1.0 : 0.0, b.occluded});
      ++n;
    }
    frame_views[f] = std::move(fv);
    writer.close();
    CameraSummary& cs = summary.frame_cameras[f];
    cs.name = cam.name;
    cs.events = n;
    cs.file = "frames/" + cam.name + ".h5";
  };
  // Event cameras interleaved in chunks of simulated time (simulateEventCameras), the frame
  // cameras as whole jobs before them.
  std::vector<std::optional<CameraRenderer>> renderers(cams.size());
  const auto makeCamera = [&](std::size_t k) {
    renderers[k].emplace(cfg.rig.cameras[cams[k]], statics, look);
    return EventCameraSimulation(*renderers[k], scene, sensors[k],
                                 mix(mix(cfg.seed, cfg.rally_index), 101 + cam_keys[k]), t0, t1,
                                 cfg.event_options);
  };
  const auto cameraDone = [&](std::size_t k, EventCameraRecording&& rec) {
    const CameraModel& cam = cfg.rig.cameras[cams[k]];
    const CameraRenderer& renderer = *renderers[k];
    io::Metadata meta{{"camera_name", cam.name},
                      {"integrator_name", "rallies"},
                      {"plugin_name", "rallies_simulator"},
                      {"serial_number", "sim-" + cam.name}};
    const SensorGeometry geom{cam.width_px, cam.height_px};
    std::string file;
    const auto write = [&](const std::string& ext, io::EventFormat fmt, bool legacy) {
      const fs::path path = dir / "events" / (cam.name + ext);
      auto w = io::createEventWriter(path, fmt, geom, meta, legacy);
      w->write(rec.events, rec.triggers);
      w->close();
      if (file.empty()) file = "events/" + cam.name + ext;
    };
    const io::EventFormat raw = cfg.raw_version == RawVersion::Evt2   ? io::EventFormat::Evt2
                                : cfg.raw_version == RawVersion::Evt3 ? io::EventFormat::Evt3
                                                                      : io::EventFormat::Evt21;
    if (cfg.event_files != EventFileKind::Hdf5)
      write(".raw", raw, cfg.raw_version == RawVersion::Evt21Legacy);
    if (cfg.event_files != EventFileKind::Evt3) write(".hdf5", io::EventFormat::Hdf5, false);
    CameraSummary& cs = summary.cameras[k];
    cs.name = cam.name;
    cs.events = rec.events.size();
    cs.triggers = rec.triggers.size();
    cs.mean_rate_mevps =
        summary.duration_s > 0 ? double(rec.events.size()) / summary.duration_s * 1e-6 : 0.0;
    cs.file = file;
    cs.late_dropped = rec.sim.late_dropped;
    io::Table v{
        {"t_us", "u_px", "v_px", "r_px", "vu_px_per_ms", "vv_px_per_ms", "in_image", "occluded"},
        {}};
    const double dt = 1.0 / cfg.truth_rate_hz;
    for (double t = t_start; t <= t_end + 1e-9; t += dt) {
      const BallView b = viewBall(renderer, scene, std::min(t, t_end));
      v.addRow({double(toUs(t)), b.centre_px.x(), b.centre_px.y(), b.radius_px,
                b.velocity_px_per_ms.x(), b.velocity_px_per_ms.y(), b.in_image ? 1.0 : 0.0,
                b.occluded});
    }
    views[k] = std::move(v);
    renderers[k].reset();
  };
  std::vector<std::function<void()>> frame_jobs;
  for (std::size_t f = 0; f < frame_cams.size(); ++f) frame_jobs.push_back([&, f] { frameJob(f); });
  if (progress) progress(0.0);
  try {
    // The cameras are nearly all of the work: the tables after them count for the rest.
    std::function<void(double)> camera_progress;
    if (progress) camera_progress = [&](double f) { progress(0.97 * f); };
    simulateEventCameras(cams.size(), makeCamera, cameraDone, cfg.threads, frame_jobs,
                         kCameraChunkUs, camera_progress);
  } catch (const std::bad_alloc&) {
    // A rig's largest camera sets the memory: say which, not only "std::bad_alloc".
    const CameraModel* largest = nullptr;
    for (const auto* list : {&cams, &frame_cams}) {
      for (const std::size_t i : *list) {
        const CameraModel& c = cfg.rig.cameras[i];
        if (!largest || std::int64_t(c.width_px) * c.height_px >
                            std::int64_t(largest->width_px) * largest->height_px)
          largest = &c;
      }
    }
    throw Error(fmt::format(
        "{}: out of memory while simulating the cameras of rig '{}' (its largest, '{}', has "
        "{}x{} pixels; fewer cameras, --cameras, or fewer --jobs need less)",
        dir.string(), cfg.rig.name, largest ? largest->name : "-", largest ? largest->width_px : 0,
        largest ? largest->height_px : 0));
  } catch (const std::exception& e) {
    throw Error(dir.string() + ": " + e.what());
  }
  if (progress) progress(1.0);
  for (std::size_t k = 0; k < cams.size(); ++k) {
    tables.push_back({"cameras/" + cfg.rig.cameras[cams[k]].name, std::move(views[k])});
  }
  for (std::size_t f = 0; f < frame_cams.size(); ++f)
    tables.push_back(
        {"frame_cameras/" + cfg.rig.cameras[frame_cams[f]].name, std::move(frame_views[f])});
  io::writeTables(dir / "truth.h5", tables);
  saveRig(cfg.rig, dir / "rig.yaml");

  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "rallies_version" << YAML::Value << cfg.version;
  y << YAML::Key << "lab" << YAML::Value << std::string(1, cfg.lab);
  y << YAML::Key << "preset" << YAML::Value << cfg.preset_name;
  y << YAML::Key << "seed" << YAML::Value << cfg.seed;
  y << YAML::Key << "rally" << YAML::Value << cfg.rally_index;
  y << YAML::Key << "start_us" << YAML::Value << t0;
  y << YAML::Key << "end_us" << YAML::Value << t1;
  y << YAML::Key << "duration_s" << YAML::Value << summary.duration_s;
  y << YAML::Key << "shots" << YAML::Value << summary.shots;
  y << YAML::Key << "max_ball_speed_mps" << YAML::Value << summary.max_speed_mps;
  y << YAML::Key << "max_spin_rps" << YAML::Value << summary.max_spin_rps;
  y << YAML::Key << "light_scale" << YAML::Value << light_scale;
  y << YAML::Key << "ball_brightness" << YAML::Value << ball_brightness;
  {
    const auto rgb = [&](const char* key, const Vec3& c) {
      y << YAML::Key << key << YAML::Value << YAML::Flow << YAML::BeginSeq << c.x() << c.y()
        << c.z() << YAML::EndSeq;
    };
    y << YAML::Key << "look" << YAML::Value << YAML::BeginMap;
    rgb("table_rgb", look.table_rgb);
    rgb("floor_rgb", look.floor_rgb);
    rgb("wall_rgb", look.wall_rgb);
    rgb("ball_rgb", look.ball_rgb);
    y << YAML::Key << "randomised" << YAML::Value << cfg.randomise_look;
    const Vec3 light = look.light_dir.normalized();
    rgb("light_dir", light);
    y << YAML::Key << "ambient" << YAML::Value << look.ambient;
    y << YAML::Key << "light_randomised" << YAML::Value << cfg.randomise_light;
    y << YAML::EndMap;
  }
  // How the event cameras were stepped (EventCameraSimOptions::slow_tiles; rallies simulate
  // --no-slow-tiles gives the recordings made before it).
  y << YAML::Key << "slow_tiles" << YAML::Value << cfg.event_options.slow_tiles;
  // How the players' rackets hand over between close hits (RacketTimeline::Handover).
  y << YAML::Key << "racket_handover" << YAML::Value
    << (cfg.racket_handover == RacketTimeline::Handover::Legacy ? "legacy" : "blended");
  y << YAML::Key << "truth" << YAML::Value << "truth.h5";
  y << YAML::Key << "rig" << YAML::Value << "rig.yaml";
  y << YAML::Key << "event_cameras" << YAML::Value << YAML::BeginSeq;
  for (std::size_t k = 0; k < cams.size(); ++k) {
    y << YAML::BeginMap;
    y << YAML::Key << "name" << YAML::Value << summary.cameras[k].name;
    y << YAML::Key << "file" << YAML::Value << summary.cameras[k].file;
    y << YAML::Key << "events" << YAML::Value << summary.cameras[k].events;
    y << YAML::Key << "late_events_dropped" << YAML::Value << summary.cameras[k].late_dropped;
    y << YAML::Key << "sensor" << YAML::Value;
    emitSensor(y, sensors[k]);
    y << YAML::EndMap;
  }
  y << YAML::EndSeq;
  y << YAML::Key << "frame_cameras" << YAML::Value << YAML::BeginSeq;
  for (const auto& fc : summary.frame_cameras) {
    y << YAML::BeginMap << YAML::Key << "name" << YAML::Value << fc.name << YAML::Key << "file"
      << YAML::Value << fc.file << YAML::Key << "frames" << YAML::Value << fc.events
      << YAML::EndMap;
  }
  y << YAML::EndSeq << YAML::EndMap;
  std::ofstream meta(dir / "recording.yaml");
  meta << "# Simulated recording written by rallies simulate\n" << y.c_str() << "\n";
  if (!meta) throw Error("cannot write '" + (dir / "recording.yaml").string() + "'");
  summary.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  return summary;
}
}  // namespace

bool validLabName(const std::string& name) {
  return !name.empty() && name.size() <= 32 && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

namespace {

// The error for a folder without recording.yaml; a data-set folder (recordings one level down,
// as `rallies simulate --out` writes them) is named as such, with one of its recordings.
[[noreturn]] void notARecording(const fs::path& dir) {
  std::error_code ec;
  std::size_t inside = 0;
  fs::path example;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!fs::exists(e.path() / "recording.yaml")) continue;
    ++inside;
    if (example.empty() || e.path() < example) example = e.path();
  }
  if (inside > 0)
    throw Error("'" + dir.string() + "' is not a recording but a folder of " +
                std::to_string(inside) + (inside == 1 ? " recording" : " recordings") + " (" +
                example.string() + (inside == 1 ? "" : ", ...") + "): give one of them");
  throw Error("'" + dir.string() + "' is not a recording (no recording.yaml)");
}

}  // namespace

RecordingInfo readRecordingInfo(const fs::path& dir, FrameFiles frame_policy) {
  const fs::path meta = dir / "recording.yaml";
  if (!fs::exists(meta)) notARecording(dir);
  const auto root = config::Node::loadFile(meta);
  RecordingInfo info;
  info.dir = dir;
  // A and B are the simulated labs; an imported recording names its own (rallies import).
  info.lab = root["lab"].asString();
  if (!validLabName(info.lab))
    root["lab"].fail("lab '" + info.lab + "': expected 1 to 32 letters, digits, '_' or '-'");
  // What only the simulator knows (an imported recording has none of it).
  info.preset = root.string("preset", "");
  info.seed = root.get("seed") ? root["seed"].asUInt64() : 0;
  info.rally_index = root.get("rally") ? std::size_t(root["rally"].asUInt64()) : 0;
  info.has_seed = root.get("seed") && root.get("rally");
  info.truth_file = root.string("truth", "");
  // Times in microseconds, up to about 30 years: beyond that they would not fit the events'.
  const auto time = [&](const char* key) {
    const double v = root[key].asDouble();
    if (!(v >= 0 && v <= double(kMaxRecordingTimeUs)))
      root[key].fail(fmt::format("{} must lie in [0, 1e15] us, got {}", key, v));
    return TimeUs(v);
  };
  info.start_us = time("start_us");
  info.end_us = time("end_us");
  if (info.end_us < info.start_us)
    root["end_us"].fail(
        fmt::format("end_us ({}) is before start_us ({})", info.end_us, info.start_us));
  info.rig = loadRig(dir / root.string("rig", "rig.yaml"));
  // Every camera listed once, and one of the rig's, of its kind.
  const auto checkCamera = [&](const config::Node& c, CameraKind kind,
                               const std::vector<std::pair<std::string, fs::path>>& seen) {
    const std::string name = c["name"].asString();
    for (const auto& [other, file] : seen)
      if (other == name) c["name"].fail("camera '" + name + "' is listed twice");
    const auto it = std::find_if(info.rig.cameras.begin(), info.rig.cameras.end(),
                                 [&](const CameraModel& m) { return m.name == name; });
    if (it == info.rig.cameras.end())
      c["name"].fail("camera '" + name + "' is not in the recording's rig");
    if (it->kind != kind)
      c["name"].fail("camera '" + name + "' is not " +
                     (kind == CameraKind::Event ? "an event" : "a frame") + " camera in the rig");
  };
  const auto cams = root["event_cameras"];
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const auto c = cams.at(i);
    checkCamera(c, CameraKind::Event, info.event_files);
    const fs::path file = dir / c["file"].asString();
    if (!fs::exists(file)) c["file"].fail("file '" + file.string() + "' is missing");
    // The simulator names the camera in the file too: a file of another camera is refused.
    const auto reader = io::openEventFile(file);  // (a temporary would not outlive the loop)
    if (const std::string named = reader->info().cameraName();
        !named.empty() && named != c["name"].asString())
      c["file"].fail("file '" + file.string() + "' holds the events of camera '" + named +
                     "', not of '" + c["name"].asString() + "'");
    info.event_files.emplace_back(c["name"].asString(), file);
    const auto sensor = c.get("sensor");
    info.event_sensors.push_back(sensor ? std::optional(parseEventSensorConfig(*sensor))
                                        : std::nullopt);
    const auto count = c.get("events");
    info.event_counts.push_back(count ? std::optional(count->asUInt64()) : std::nullopt);
  }
  if (const auto frames = root.get("frame_cameras")) {
    for (std::size_t i = 0; i < frames->size(); ++i) {
      const auto c = frames->at(i);
      checkCamera(c, CameraKind::Frame, info.frame_files);
      const fs::path file = dir / c["file"].asString();
      if (!fs::exists(file)) {
        if (frame_policy == FrameFiles::Required)
          c["file"].fail("file '" + file.string() + "' is missing");
        info.missing_frame_cameras.push_back(c["name"].asString());
        continue;
      }
      info.frame_files.emplace_back(c["name"].asString(), file);
    }
  }
  return info;
}

std::string recordingId(const fs::path& dir) {
  const fs::path meta = dir / "recording.yaml";
  std::ifstream in(meta, std::ios::binary);
  if (!in) throw Error("'" + dir.string() + "' is not a recording (no recording.yaml)");
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a, 64 bit
  char buf[4096];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    for (std::streamsize i = 0; i < in.gcount(); ++i) {
      h ^= std::uint64_t(static_cast<unsigned char>(buf[i]));
      h *= 0x100000001b3ULL;
    }
  }
  return fmt::format("{:016x}", h);
}

fs::path eventFile(const RecordingInfo& info, const std::string& camera) {
  std::string names;
  for (const auto& [name, file] : info.event_files) {
    if (name == camera) return file;
    names += (names.empty() ? "" : ", ") + name;
  }
  throw Error(info.dir.string() + ": no event camera '" + camera + "' (it has " +
              (names.empty() ? std::string("none") : names) + ")");
}

std::vector<fs::path> findRecordings(const fs::path& given) {
  if (!fs::exists(given)) throw Error("'" + given.string() + "': no such folder");
  if (!fs::is_directory(given)) throw Error("'" + given.string() + "' is not a folder");
  // "DIR/" names DIR: without the separator, so that a recording's name is its folder's.
  fs::path dir = given.lexically_normal();
  if (dir.filename().empty() && dir.has_parent_path() && dir != dir.root_path())
    dir = dir.parent_path();
  if (fs::exists(dir / "recording.yaml")) return {dir};
  std::vector<fs::path> out;
  // Depth first: a recording's own folder is not searched further (its events/, frames/).
  for (auto it = fs::recursive_directory_iterator(dir); it != fs::recursive_directory_iterator();
       ++it) {
    if (!it->is_directory()) continue;
    if (fs::exists(it->path() / "recording.yaml")) {
      out.push_back(it->path());
      it.disable_recursion_pending();
    }
  }
  std::sort(out.begin(), out.end());
  if (out.empty()) {
    // Real event crops, or flights, given where recordings are wanted: say which they are.
    std::string hint;
    if (fs::exists(dir / "crops.bin") || fs::exists(dir / "gt.csv"))
      hint = " (it holds event crops: commands take them as --real-crops or --crops)";
    else if (fs::exists(dir / "index.csv"))
      hint = " (it holds flights: physics fit --trajectories and eval tracking --real take them)";
    throw Error("no recording found in '" + dir.string() + "'" + hint);
  }
  return out;
}

}  // namespace rallies::sim
