#include "rallies/label/labeller.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <sstream>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/sim/frame_camera_sim.hpp"
#include "rallies/sim/scene.hpp"

namespace fs = std::filesystem;

namespace rallies::label {

namespace {

using Clock = std::chrono::steady_clock;

/// The oldest frame the motion filter compares with, in trigger periods: across up to two
/// dropped frames. An older one (or none) and the next frame only primes the filter.
constexpr double kMaxMotionReferencePeriods = 3.5;
// Frames of different cameras whose trigger times differ by at most this are one trigger: real
// cameras on separate trigger inputs time the same pulse a few microseconds apart. (The ball
// moves 3 mm in 100 us at 30 m/s; a 200 Hz trigger is 5000 us apart.)
constexpr TimeUs kTriggerToleranceUs = 100;
// How far beyond the recording's span a frame may lie before its file is taken for one on another
// time base (one trigger period at 10 Hz).
constexpr TimeUs kFrameSpanToleranceUs = 100'000;

double since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

std::string withoutPrefix(std::string text, const std::string& prefix) {
  if (text.rfind(prefix, 0) == 0) text.erase(0, prefix.size());
  return text;
}

void readDetector(const config::Node& n, FrameDetectorConfig& d) {
  n.allowKeys({"blur_sigma_px", "gain", "hue_min", "hue_max", "saturation_min", "value_min",
               "motion_filter", "motion_threshold", "min_moving_fraction", "open_px", "close_px",
               "min_area_px", "min_circularity", "min_circularity_still", "min_distance_m",
               "max_distance_m", "radius_tolerance", "max_blur_px"});
  d.blur_sigma_px = n.number("blur_sigma_px", d.blur_sigma_px);
  // Upper bounds read at the key (its line): beyond them a value is a typo, not a setting.
  d.gain = n.numberInRange("gain", d.gain, 1e-6, 100);
  d.hue_min = n.integer("hue_min", d.hue_min);
  d.hue_max = n.integer("hue_max", d.hue_max);
  d.saturation_min = n.integer("saturation_min", d.saturation_min);
  d.value_min = n.integer("value_min", d.value_min);
  d.motion_filter = n.boolean("motion_filter", d.motion_filter);
  d.motion_threshold = n.numberInRange("motion_threshold", d.motion_threshold, 0, 255);
  d.min_moving_fraction = n.number("min_moving_fraction", d.min_moving_fraction);
  d.open_px = n.integer("open_px", d.open_px);
  d.close_px = n.integer("close_px", d.close_px);
  d.min_area_px = n.numberInRange("min_area_px", d.min_area_px, 1, 1e6);
  d.min_circularity = n.number("min_circularity", d.min_circularity);
  d.min_circularity_still = n.number("min_circularity_still", d.min_circularity_still);
  d.min_distance_m = n.numberInRange("min_distance_m", d.min_distance_m, 1e-3, 100);
  d.max_distance_m = n.numberInRange("max_distance_m", d.max_distance_m, 1e-3, 100);
  d.radius_tolerance = n.number("radius_tolerance", d.radius_tolerance);
  d.max_blur_px = n.numberInRange("max_blur_px", d.max_blur_px, 0, 1000);
  try {
    validate(d);
  } catch (const Error& e) {
    n.fail(withoutPrefix(e.what(), "frame detector: "));  // the node names the section
  }
}

void readSpin(const config::Node& n, SpinConfig& c) {
  constexpr double deg = kPi / 180.0;
  n.allowKeys({"enabled", "min_ball_radius_px", "dark_ratio", "limb_fraction", "min_dot_area_px",
               "max_dot_area_fraction", "hash_bin_deg", "pair_tolerance_deg", "inlier_deg",
               "min_inliers", "min_orientations", "max_spin_rps", "outlier_deg",
               "magnus_margin_mps2", "magnus_ratio", "pool_tolerance_us"});
  c.enabled = n.boolean("enabled", c.enabled);
  c.dots.min_ball_radius_px = n.number("min_ball_radius_px", c.dots.min_ball_radius_px);
  c.dots.dark_ratio = n.number("dark_ratio", c.dots.dark_ratio);
  c.dots.limb_fraction = n.number("limb_fraction", c.dots.limb_fraction);
  // The dot detector's own names (min_area_px, max_area_fraction) are not the keys: checked here.
  c.dots.min_area_px = n.numberInRange("min_dot_area_px", c.dots.min_area_px, 1, 1e6);
  c.dots.max_area_fraction =
      n.numberInRange("max_dot_area_fraction", c.dots.max_area_fraction, 1e-6, 1);
  c.hash_bin_rad = deg * n.number("hash_bin_deg", c.hash_bin_rad / deg);
  c.pair_tolerance_rad = deg * n.number("pair_tolerance_deg", c.pair_tolerance_rad / deg);
  c.inlier_rad = deg * n.number("inlier_deg", c.inlier_rad / deg);
  c.min_inliers = n.integer("min_inliers", c.min_inliers);
  c.min_orientations = n.integer("min_orientations", c.min_orientations);
  c.max_spin_rps = n.number("max_spin_rps", c.max_spin_rps);
  c.outlier_rad = deg * n.number("outlier_deg", c.outlier_rad / deg);
  c.magnus_margin_mps2 = n.numberInRange("magnus_margin_mps2", c.magnus_margin_mps2, 0, 1000);
  c.magnus_ratio = n.number("magnus_ratio", c.magnus_ratio);
  c.pool_tolerance_us = TimeUs(n.integer("pool_tolerance_us", int(c.pool_tolerance_us)));
  try {
    validate(c);
  } catch (const Error& e) {
    n.fail(withoutPrefix(e.what(), "spin: "));
  }
}

}  // namespace

LabelConfig parseLabelConfig(const std::string& text, const std::string& source) {
  const auto root = config::Node::parse(text, source);
  LabelConfig c;
  if (root.raw().IsNull()) return c;
  root.allowKeys({"detector", "black_level_dn", "triangulation", "contacts", "contact_detection",
                  "fit", "velocity", "label_rate_hz", "roi_tracking", "roi_margin_px",
                  "visibility_margin_px", "spin"});
  if (const auto d = root.get("detector")) readDetector(*d, c.detector);
  // Negative: 1/64 of full scale; else a level a 16-bit frame can hold.
  c.black_level_dn = root.numberInRange("black_level_dn", c.black_level_dn, -1e9, 65535);
  if (const auto t = root.get("triangulation")) {
    t->allowKeys({"inlier_px", "min_views", "sigma_px", "robust"});
    c.triangulation.inlier_px = t->numberInRange("inlier_px", c.triangulation.inlier_px, 0.1, 100);
    c.triangulation.min_views = t->integerInRange("min_views", c.triangulation.min_views, 2, 1000);
    c.detection_sigma_px = t->numberInRange("sigma_px", c.detection_sigma_px, 0.01, 10);
    c.triangulation.robust = t->boolean("robust", c.triangulation.robust);
  }
  if (root.has("contacts")) {
    const auto s = root["contacts"].asString();
    if (s == "recording")
      c.contacts = ContactSource::Recording;
    else if (s == "auto")
      c.contacts = ContactSource::Auto;
    else
      root["contacts"].fail("expected 'recording' or 'auto', got '" + s + "'");
  }
  if (const auto cd = root.get("contact_detection")) {
    cd->allowKeys({"break_m", "window", "confirm", "max_gap_ms", "table_band_m", "net_band_m",
                   "min_repeat_ms"});
    auto& d = c.contact_detection;
    d.break_m = cd->numberInRange("break_m", d.break_m, 1e-4, 1.0);
    d.window = cd->integerInRange("window", d.window, 4, 10000);
    d.confirm = cd->integerInRange("confirm", d.confirm, 1, 10000);
    d.max_gap_us =
        TimeUs(1000 * cd->numberInRange("max_gap_ms", double(d.max_gap_us) / 1000, 1, 1e4));
    d.table_band_m = cd->numberInRange("table_band_m", d.table_band_m, 0, 1);
    d.net_band_m = cd->numberInRange("net_band_m", d.net_band_m, 0, 1);
    d.min_repeat_us =
        TimeUs(1000 * cd->numberInRange("min_repeat_ms", double(d.min_repeat_us) / 1000, 0, 1000));
  }
  if (const auto f = root.get("fit")) {
    f->allowKeys({"degree", "min_points", "contact_guard_ms", "outlier_m", "extrapolate_ms"});
    auto& d = c.fit;
    d.degree = f->integer("degree", d.degree);
    if (d.degree < 1 || d.degree > 3) f->fail("degree must be 1, 2 or 3");
    d.min_points = f->integerInRange("min_points", d.min_points, 3, 100000);
    d.contact_guard_us = TimeUs(
        1000 * f->numberInRange("contact_guard_ms", double(d.contact_guard_us) / 1000, 0, 100));
    d.outlier_m = f->numberInRange("outlier_m", d.outlier_m, 1e-4, 10);
    d.extrapolate_us =
        TimeUs(1000 * f->numberInRange("extrapolate_ms", double(d.extrapolate_us) / 1000, 0, 1000));
  }
  if (root.has("velocity")) {
    const auto s = root["velocity"].asString();
    if (s == "backward_difference")
      c.velocity = VelocityMethod::BackwardDifference;
    else if (s == "analytic")
      c.velocity = VelocityMethod::Analytic;
    else
      root["velocity"].fail("expected 'backward_difference' or 'analytic', got '" + s + "'");
  }
  if (root.has("label_rate_hz")) {
    const double hz =
        config::inRange(root["label_rate_hz"], root["label_rate_hz"].asDouble(), 1, 1e6);
    // Labels on a whole-microsecond grid (the truth's and the events' unit): 1000, 500, 250 Hz
    // and so on, not 300 (3333.3 us).
    const double period = 1e6 / hz;
    if (std::abs(period - std::round(period)) > 1e-6)
      root["label_rate_hz"].fail("a label period of 1/" + (std::ostringstream() << hz).str() +
                                 " s = " + (std::ostringstream() << period).str() +
                                 " us is not a whole number of microseconds (1000, 500, 250, "
                                 "200 Hz and so on divide a second into whole microseconds)");
    c.label_period_us = TimeUs(std::llround(period));
  }
  c.roi_tracking = root.boolean("roi_tracking", c.roi_tracking);
  c.roi_margin_px = root.numberInRange("roi_margin_px", c.roi_margin_px, 0, 5000);
  // Negative: a ball this far outside the image still counts as visible (its disc reaches in).
  c.visibility_margin_px =
      root.numberInRange("visibility_margin_px", c.visibility_margin_px, -100, 1000);
  if (const auto sp = root.get("spin")) readSpin(*sp, c.spin);
  return c;
}

LabelConfig loadLabelConfig(const fs::path& file) {
  if (!fs::exists(file)) throw Error("label config '" + file.string() + "' does not exist");
  return parseLabelConfig(config::readTextFile(file, "label config"), file.string());
}

bool hasContactList(const fs::path& dir) {
  const fs::path truth = dir / "truth.h5";
  if (!fs::exists(truth)) return false;
  const auto names = io::listTables(truth);
  return std::find(names.begin(), names.end(), "contacts") != names.end();
}

std::vector<ContactEstimate> readRecordingContacts(const fs::path& dir) {
  std::vector<ContactEstimate> out;
  if (!hasContactList(dir)) return out;
  const io::Table t = io::readTable(dir / "truth.h5", "contacts");
  const auto ct = t.column("t_us"), cty = t.column("type"), cx = t.column("x_m"),
             cy = t.column("y_m"), cz = t.column("z_m");
  for (std::size_t r = 0; r < t.rows(); ++r) {
    ContactEstimate c;
    c.t_us = TimeUs(std::llround(t.at(r, ct)));
    const int type = int(t.at(r, cty));
    // physics::ContactType: Table 0, Net 1, Floor 2, Racket 3.
    c.kind = type == 0   ? ContactKind::Table
             : type == 1 ? ContactKind::Net
             : type == 2 ? ContactKind::Floor
             : type == 3 ? ContactKind::Racket
                         : ContactKind::Unknown;
    c.p_m = Vec3(t.at(r, cx), t.at(r, cy), t.at(r, cz));
    out.push_back(c);
  }
  return out;
}

bool hiddenByTableOrNet(const CameraModel& cam, const Vec3& p) {
  const TableGeometry table;
  const Vec3 o = cam.world_from_camera.t;
  const Vec3 d = p - o;
  // Table top: the plane z = surface over the table's rectangle.
  if (std::abs(d.z()) > 1e-12) {
    const double s = (table.surface_z_m - o.z()) / d.z();
    if (s > 0 && s < 1) {
      const Vec3 q = o + s * d;
      if (table.over(q.x(), q.y())) return true;
    }
  }
  // Net: the plane x = 0 between the surface and the net's top, across its width.
  if (std::abs(d.x()) > 1e-12) {
    const double s = -o.x() / d.x();
    if (s > 0 && s < 1) {
      const Vec3 q = o + s * d;
      if (std::abs(q.y()) <= table.netHalfWidth() && q.z() >= table.surface_z_m &&
          q.z() <= table.surface_z_m + table.net_height_m)
        return true;
    }
  }
  return false;
}

CameraLabels projectLabels(const CameraModel& cam, const std::vector<TrajectorySample>& traj,
                           double margin_px) {
  CameraLabels out;
  out.camera = cam.name;
  for (const auto& s : traj) {
    if (s.segment < 0) continue;
    EventLabel l;
    l.t_us = s.t_us;
    l.p_m = s.p_m;
    l.v_mps = s.v_mps;
    l.segment = s.segment;
    if (const auto pr = projectWithJacobian(cam, s.p_m)) {
      l.centre_px = pr->uv_px;
      l.velocity_px_per_ms = pr->J_px_per_m * s.v_mps * 1e-3;
      l.radius_px = apparentRadius(cam, s.p_m, kBallRadiusM);
      l.in_image = inImage(cam, pr->uv_px, margin_px);
      l.hidden_static = hiddenByTableOrNet(cam, s.p_m);
    }
    out.labels.push_back(l);
  }
  return out;
}

namespace {

/// The segment whose points cover t (-1: none).
int segmentAt(const std::vector<SegmentFit>& segs, TimeUs t) {
  for (std::size_t i = 0; i < segs.size(); ++i)
    if (t >= segs[i].first_point_us && t <= segs[i].last_point_us) return int(i);
  return -1;
}

/// Orientations from the dots of the detections, then one spin per segment.
void estimateSpins(const Rig& rig, const SpinConfig& cfg, const physics::FlightParams& flight,
                   LabelResult& res) {
  const DotPatternMatcher matcher(sim::ballDots(), cfg);
  // Pools of dots that share a trigger and a mid-exposure time.
  struct Pool {
    TimeUs t_us;
    int segment;
    std::vector<Vec3> dirs;
    std::vector<std::size_t> cams;
  };
  std::vector<Pool> pools;
  for (const auto& d : res.detections) {
    if (d.dots_px.empty()) continue;
    const TimeUs t = d.trigger_us + d.exposure_us / 2;
    const int seg = segmentAt(res.segments, t);
    if (seg < 0) continue;
    const CameraModel& cam = rig.cameras[d.camera];
    const Vec3 c = res.segments[std::size_t(seg)].position(double(t) * 1e-6);
    // Only the ball itself: its fitted centre must project onto the detection.
    const auto pr = projectWithJacobian(cam, c);
    if (!pr ||
        (pr->uv_px - d.candidate.centre_px).norm() > std::max(3.0, 0.25 * d.candidate.radius_px))
      continue;
    const auto dirs = dotDirections(cam, d.dots_px, d.candidate.centre_px, c);
    Pool* pool = nullptr;
    for (auto& p : pools)
      if (std::llabs(p.t_us - t) <= cfg.pool_tolerance_us && p.segment == seg) pool = &p;
    if (!pool) {
      pools.push_back({t, seg, {}, {}});
      pool = &pools.back();
    }
    pool->dirs.insert(pool->dirs.end(), dirs.begin(), dirs.end());
    pool->cams.push_back(d.camera);
  }
  std::vector<std::vector<TimedOrientation>> per(res.segments.size());
  for (const auto& p : pools) {
    OrientationRecord r;
    r.t_us = p.t_us;
    r.segment = p.segment;
    r.cameras = int(p.cams.size());
    r.estimate = matcher.match(p.dirs);
    if (r.estimate.ok) per[std::size_t(p.segment)].push_back({p.t_us, r.estimate.world_from_ball});
    res.orientations.push_back(r);
  }
  std::sort(res.orientations.begin(), res.orientations.end(),
            [](const auto& a, const auto& b) { return a.t_us < b.t_us; });
  res.spins.assign(res.segments.size(), SpinEstimate{});
  for (std::size_t s = 0; s < res.segments.size(); ++s) {
    if (per[s].empty()) continue;
    // The flight's motion where it was seen, from its fit, every 5 ms.
    FlightKinematics kin;
    TimeUs t0 = per[s].front().t_us, t1 = t0;
    for (const auto& o : per[s]) {
      t0 = std::min(t0, o.t_us);
      t1 = std::max(t1, o.t_us);
    }
    const SegmentFit& f = res.segments[s];
    for (TimeUs t = t0; t <= t1; t += 5000) {
      kin.v_mps.push_back(f.velocity(double(t) * 1e-6));
      kin.a_mps2.push_back(f.acceleration(double(t) * 1e-6));
    }
    res.spins[s] = regressSpin(per[s], cfg, flight, &kin);
  }
}

}  // namespace

LabelResult labelRecording(const sim::RecordingInfo& rec, const LabelConfig& cfg,
                           const std::function<void(double)>& progress) {
  const auto t_all = Clock::now();
  if (rec.frame_files.empty())
    throw Error(
        "recording '" + rec.dir.string() +
        "' has no frame files (simulate it with --frames, or give `rallies import` the frame "
        "files with --frames CAMERA=FILE)");
  LabelResult res;
  const Rig& rig = rec.rig;
  struct Cam {
    std::size_t rig_index;
    std::unique_ptr<io::Hdf5FrameReader> reader;
    std::unique_ptr<FrameBallDetector> detector;
    TimeUs exposure_us;
    std::vector<std::uint16_t> frame;  ///< the latest frame (only the rows read are current)
    bool partial = false;              ///< the latest read was a region
    std::uint64_t last_index = 0;
    std::optional<TimeUs> last_trigger_us;  ///< of the latest frame read
    bool triangulate = true;                ///< its mid-exposure time is the common one
  };
  std::vector<Cam> cams;
  for (const auto& [name, file] : rec.frame_files) {
    Cam c;
    const auto& model = rig.camera(name);
    c.rig_index = std::size_t(&model - rig.cameras.data());
    c.reader = std::make_unique<io::Hdf5FrameReader>(file);
    const auto& fi = c.reader->info();
    if (!fi.camera_name.empty() && fi.camera_name != name)
      throw Error(file.string() + ": holds the frames of camera '" + fi.camera_name +
                  "', but the recording lists it for '" + name + "'");
    if (fi.width_px != model.width_px || fi.height_px != model.height_px)
      throw Error(file.string() + ": frames are " + std::to_string(fi.width_px) + "x" +
                  std::to_string(fi.height_px) + " but the rig's camera '" + name + "' is " +
                  std::to_string(model.width_px) + "x" + std::to_string(model.height_px));
    BayerFormat bf;
    bf.width_px = fi.width_px;
    bf.height_px = fi.height_px;
    bf.bit_depth = fi.bit_depth;
    bf.pattern = fi.bayer_pattern;
    // Unset: the simulator's default for the file's bit depth (frame files do not store it).
    sim::FrameCameraSimOptions sim_frames;
    sim_frames.bit_depth = fi.bit_depth;
    sim_frames.black_level_dn = cfg.black_level_dn;
    bf.black_level_dn = sim::blackLevelDn(sim_frames);
    if (bf.black_level_dn >= std::ldexp(1.0, fi.bit_depth) - 1)
      throw Error("label config: black_level_dn " +
                  (std::ostringstream() << cfg.black_level_dn).str() +
                  " is not below the full scale of " + file.string() + "'s " +
                  std::to_string(fi.bit_depth) + "-bit frames");
    // Frames on another time base than the events (nanoseconds, another clock) would give no
    // point, or points of the wrong time: the frames must lie within the recording's span
    // (recording.yaml; an import spans every file).
    if (const auto& tt = c.reader->triggerTimes();
        !tt.empty() && (tt.front() < rec.start_us - kFrameSpanToleranceUs ||
                        tt.back() > rec.end_us + kFrameSpanToleranceUs))
      throw Error(file.string() + ": its " + std::to_string(tt.size()) + " frames lie at " +
                  std::to_string(tt.front()) + " to " + std::to_string(tt.back()) +
                  " us, beyond the recording's span (" + std::to_string(rec.start_us) + " to " +
                  std::to_string(rec.end_us) +
                  " us, recording.yaml): frame times on another clock, or in other units than "
                  "microseconds?");
    c.detector = std::make_unique<FrameBallDetector>(model, bf, cfg.detector);
    c.exposure_us = TimeUs(std::llround(fi.exposure_us > 0 ? fi.exposure_us : model.exposure_us));
    res.frame_cameras.push_back(name);
    cams.push_back(std::move(c));
  }
  {
    // The most common exposure: the triangulation's time base (the longest among ties).
    std::map<TimeUs, int> count;
    for (const auto& c : cams) ++count[c.exposure_us];
    int most = 0;
    for (const auto& [e, n] : count)
      if (n >= most) {
        most = n;
        res.exposure_us = e;
      }
    for (auto& c : cams) {
      c.triangulate = std::llabs(c.exposure_us - res.exposure_us) / 2 <=
                      cfg.triangulation_exposure_tolerance_us;
      if (c.triangulate) res.triangulation_cameras.push_back(rig.cameras[c.rig_index].name);
    }
    if (std::size_t(cfg.triangulation.min_views) > res.triangulation_cameras.size()) {
      std::string names;
      for (const auto& n : res.triangulation_cameras) names += (names.empty() ? "" : ", ") + n;
      throw Error("recording '" + rec.dir.string() + "': triangulation.min_views is " +
                  std::to_string(cfg.triangulation.min_views) + ", but only " +
                  std::to_string(res.triangulation_cameras.size()) +
                  " frame cameras can triangulate (" + names + "): no point could be made");
    }
  }

  // The shared trigger: every trigger time of any camera, in order, those within
  // kTriggerToleranceUs of the first of a group taken as one trigger (cameras on separate
  // trigger inputs jitter by microseconds). `triggers` holds each group's first time.
  std::vector<TimeUs> all;
  for (const auto& c : cams)
    all.insert(all.end(), c.reader->triggerTimes().begin(), c.reader->triggerTimes().end());
  std::sort(all.begin(), all.end());
  std::vector<TimeUs> triggers;
  for (const TimeUs t : all)
    if (triggers.empty() || t - triggers.back() > kTriggerToleranceUs) triggers.push_back(t);

  const std::span<const CameraModel> models(rig.cameras);
  std::vector<Observation> obs;
  std::vector<std::size_t> obs_detection;
  double period_us = 5000;
  if (triggers.size() > 1)
    period_us = double(triggers.back() - triggers.front()) / double(triggers.size() - 1);
  for (std::size_t k = 0; k < triggers.size(); ++k) {
    const TimeUs T = triggers[k];
    // Prediction from the last two points, for the regions of interest.
    std::optional<Vec3> predicted;
    Vec3 v_pred = Vec3::Zero();
    if (cfg.roi_tracking && !res.points.empty() &&
        double(T - res.points.back().t_us) < 1.6 * period_us) {
      const TrackPoint& a = res.points.back();
      if (res.points.size() > 1) {
        const TrackPoint& b = res.points[res.points.size() - 2];
        if (a.t_us - b.t_us < TimeUs(2.5 * period_us))
          v_pred = (a.p_m - b.p_m) / (double(a.t_us - b.t_us) * 1e-6);
      }
      predicted = a.p_m + v_pred * (double(T + res.exposure_us / 2 - a.t_us) * 1e-6);
    }
    obs.clear();
    obs_detection.clear();
    for (auto& c : cams) {
      // This camera's frame of the trigger: within the tolerance of its first time.
      std::optional<std::uint64_t> idx;
      if (const std::uint64_t i = c.reader->lowerBound(T);
          i < c.reader->frameCount() && c.reader->triggerTimes()[i] - T <= kTriggerToleranceUs)
        idx = i;
      // A dropped frame: the next one compares with the frame before it (the ball moved
      // further, a still orange object still did not), unless that one is too old to tell
      // the scene's motion from the ball's.
      if (!idx) continue;
      if (c.last_trigger_us &&
          double(T - *c.last_trigger_us) > kMaxMotionReferencePeriods * period_us)
        c.detector->reset();
      c.last_trigger_us = T;
      const auto t_det0 = Clock::now();
      std::optional<PixelBox> roi;
      std::optional<double> expected_r;
      const CameraModel& model = rig.cameras[c.rig_index];
      if (predicted) {
        if (const auto pr = projectWithJacobian(model, *predicted)) {
          const double r = apparentRadius(model, *predicted, kBallRadiusM);
          const double motion =
              (pr->J_px_per_m * v_pred).norm() * double(period_us + double(c.exposure_us)) * 1e-6;
          const double half = cfg.roi_margin_px + 4 * r + motion;
          PixelBox b{int(std::floor(pr->uv_px.x() - half)), int(std::floor(pr->uv_px.y() - half)),
                     int(std::ceil(pr->uv_px.x() + half)), int(std::ceil(pr->uv_px.y() + half))};
          b.x0 = std::max(b.x0, 0) & ~1;
          b.y0 = std::max(b.y0, 0) & ~1;
          b.x1 = std::min((b.x1 + 1) & ~1, model.width_px);
          b.y1 = std::min((b.y1 + 1) & ~1, model.height_px);
          roi = b.empty() ? PixelBox{0, 0, 2, 2} : b;  // ball predicted outside: skip the frame
          // Equal-area radius of the blurred image: a disc swept over the exposure.
          const double blur_px = (pr->J_px_per_m * v_pred).norm() * double(c.exposure_us) * 1e-6;
          expected_r = std::sqrt(r * r + 2.0 * r * blur_px / kPi);
        }
      }
      res.timings.detect_s += since(t_det0);
      const auto t_read = Clock::now();
      auto& frame = c.frame;
      frame.resize(std::size_t(model.width_px) * std::size_t(model.height_px));
      if (roi) {
        // Only the region: the file's tiled chunks keep this cheap.
        c.reader->readRegion(*idx, roi->x0, roi->y0, std::max(roi->x1, roi->x0 + 2),
                             std::max(roi->y1, roi->y0 + 2), frame);
        c.partial = true;
      } else {
        if (c.partial && *idx > 0 && c.last_index + 1 == *idx &&
            double(T - c.reader->triggerTimes()[std::size_t(*idx - 1)]) <=
                kMaxMotionReferencePeriods * period_us) {
          // The motion filter needs the whole previous frame (unless it is too old to use).
          c.reader->readFrame(*idx - 1, frame);
          c.detector->remember(frame);
        }
        c.reader->readFrame(*idx, frame);
        c.partial = false;
      }
      c.last_index = *idx;
      res.timings.read_s += since(t_read);
      const auto t_det = Clock::now();
      const auto cands = c.detector->detect(frame, roi, expected_r, !predicted.has_value());
      res.timings.detect_s += since(t_det);
      for (const auto& cand : cands) {
        FrameDetection d;
        d.camera = c.rig_index;
        d.trigger_us = c.reader->triggerTimes()[*idx];  // the camera's own
        d.candidate = cand;
        d.exposure_us = c.exposure_us;
        if (cfg.spin.enabled) d.dots_px = c.detector->findDots(frame, cand, cfg.spin.dots);
        if (c.triangulate) {
          obs.push_back({c.rig_index, cand.centre_px, cfg.detection_sigma_px});
          obs_detection.push_back(res.detections.size());
        }
        res.detections.push_back(d);
      }
    }
    const auto t_tri = Clock::now();
    if (obs.size() >= 2) {
      const Triangulation tr = triangulate(models, obs, cfg.triangulation);
      if (tr.ok()) {
        TrackPoint p;
        p.t_us = T + res.exposure_us / 2;
        p.p_m = tr.p_m;
        p.cov_m2 = tr.cov_m2;  // already in m^2: the observations carry their sigma
        p.views = tr.views;
        p.rms_px = tr.rms_px;
        res.points.push_back(p);
        for (std::size_t i = 0; i < obs.size(); ++i)
          if (tr.inlier[i]) res.detections[obs_detection[i]].used = true;
      }
    }
    res.timings.triangulate_s += since(t_tri);
    if (progress && (k % 50 == 0 || k + 1 == triggers.size()))
      progress(0.95 * double(k + 1) / double(triggers.size()));
  }
  for (const auto& c : cams) {
    res.frames += c.detector->stats().frames;
    res.full_frames += c.detector->stats().full_frames;
    res.pixels_processed += c.detector->stats().pixels_processed;
  }

  // Contacts, segments, fits, upsampling, back-projection.
  const auto t_fit = Clock::now();
  res.recording_contacts = readRecordingContacts(rec.dir);
  res.auto_contacts = detectContacts(res.points, cfg.contact_detection, &res.point_outliers);
  std::vector<TrackPoint> clean;
  {
    std::vector<bool> out(res.points.size(), false);
    for (std::size_t i : res.point_outliers) out[i] = true;
    for (std::size_t i = 0; i < res.points.size(); ++i)
      if (!out[i]) clean.push_back(res.points[i]);
  }
  const bool use_recording =
      cfg.contacts == ContactSource::Recording && !res.recording_contacts.empty();
  res.contacts_used = use_recording ? ContactSource::Recording : ContactSource::Auto;
  FitConfig fit = cfg.fit;
  // Found contacts miss those inside a gap of the track (the search restarts after it): split
  // there too where the two sides are not one flight. Recorded contacts leave nothing out.
  if (!use_recording) fit.split_gaps_over_us = cfg.contact_detection.max_gap_us;
  res.segments =
      fitSegments(clean, use_recording ? res.recording_contacts : res.auto_contacts, fit);
  if (!res.segments.empty()) {
    // Within the recording: the segments' extrapolation may reach beyond its ends, where no
    // event camera recorded.
    res.trajectory = upsample(res.segments, std::max(res.segments.front().start_us, rec.start_us),
                              std::min(res.segments.back().end_us, rec.end_us), cfg.label_period_us,
                              cfg.velocity);
  }
  res.timings.fit_s = since(t_fit);
  const auto t_spin = Clock::now();
  if (cfg.spin.enabled) estimateSpins(rig, cfg.spin, physics::FlightParams{}, res);
  res.timings.spin_s = since(t_spin);
  for (std::size_t i : rig.indicesOf(CameraKind::Event)) {
    res.cameras.push_back(projectLabels(rig.cameras[i], res.trajectory, cfg.visibility_margin_px));
    for (auto& l : res.cameras.back().labels)
      if (l.segment >= 0 && std::size_t(l.segment) < res.spins.size() &&
          res.spins[std::size_t(l.segment)].status == SpinStatus::Ok)
        l.w_radps = res.spins[std::size_t(l.segment)].w_radps;
  }
  res.timings.total_s = since(t_all);
  if (progress) progress(1.0);
  return res;
}

fs::path writeLabels(const fs::path& dir, const LabelResult& res, const Rig& rig) {
  std::vector<io::NamedTable> tables;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  {
    io::Table t{{"t_us", "x_m", "y_m", "z_m", "vx_mps", "vy_mps", "vz_mps", "segment"}, {}};
    for (const auto& s : res.trajectory) {
      if (s.segment < 0) {
        t.addRow({double(s.t_us), nan, nan, nan, nan, nan, nan, -1});
      } else {
        t.addRow({double(s.t_us), s.p_m.x(), s.p_m.y(), s.p_m.z(), s.v_mps.x(), s.v_mps.y(),
                  s.v_mps.z(), double(s.segment)});
      }
    }
    tables.push_back({"trajectory", std::move(t)});
  }
  {
    io::Table t{
        {"t_us", "x_m", "y_m", "z_m", "var_x_m2", "var_y_m2", "var_z_m2", "views", "rms_px"}, {}};
    for (const auto& p : res.points)
      t.addRow({double(p.t_us), p.p_m.x(), p.p_m.y(), p.p_m.z(), p.cov_m2(0, 0), p.cov_m2(1, 1),
                p.cov_m2(2, 2), double(p.views), p.rms_px});
    tables.push_back({"points", std::move(t)});
  }
  {
    io::Table t{{"start_us", "end_us", "first_point_us", "last_point_us", "points", "dropped",
                 "degree", "rms_x_m", "rms_y_m", "rms_z_m"},
                {}};
    for (const auto& s : res.segments)
      t.addRow({double(s.start_us), double(s.end_us), double(s.first_point_us),
                double(s.last_point_us), double(s.points), double(s.dropped), double(s.degree),
                s.rms_m.x(), s.rms_m.y(), s.rms_m.z()});
    tables.push_back({"segments", std::move(t)});
  }
  const auto contactTable = [](const std::vector<ContactEstimate>& cs) {
    io::Table t{{"t_us", "kind", "x_m", "y_m", "z_m"}, {}};
    for (const auto& c : cs)
      t.addRow({double(c.t_us), double(int(c.kind)), c.p_m.x(), c.p_m.y(), c.p_m.z()});
    return t;
  };
  tables.push_back({"contacts_auto", contactTable(res.auto_contacts)});
  {
    io::Table t{{"trigger_us", "u_px", "v_px", "r_px", "circularity", "used", "dots"}, {}};
    std::map<std::size_t, io::Table> per;
    for (const auto& d : res.detections) {
      auto it = per.try_emplace(d.camera, t).first;
      it->second.addRow({double(d.trigger_us), d.candidate.centre_px.x(), d.candidate.centre_px.y(),
                         d.candidate.radius_px, d.candidate.circularity, d.used ? 1.0 : 0.0,
                         double(d.dots_px.size())});
    }
    for (auto& [cam, table] : per)
      tables.push_back({"detections/" + rig.cameras[cam].name, std::move(table)});
  }
  {
    // status: 0 ok, 1 ambiguous (flagged), 2 too few orientations.
    io::Table t{{"segment", "status", "wx_radps", "wy_radps", "wz_radps", "orientations", "used",
                 "rms_deg", "candidates", "magnus_mismatch_mps2", "runner_up_mismatch_mps2"},
                {}};
    for (std::size_t i = 0; i < res.spins.size(); ++i) {
      const auto& e = res.spins[i];
      // NaN for what was not measured (a 0 would read as a perfect fit): the fit of a segment
      // with too few orientations, the runner-up of a single candidate.
      const bool has = e.status != SpinStatus::TooFew;
      t.addRow({double(i), double(int(e.status)), has ? e.w_radps.x() : nan,
                has ? e.w_radps.y() : nan, has ? e.w_radps.z() : nan, double(e.orientations),
                double(e.used), has ? e.rms_rad * 180.0 / kPi : nan, double(e.candidates),
                has ? e.magnus_mismatch_mps2 : nan,
                has && e.candidates >= 2 ? e.runner_up_mismatch_mps2 : nan});
    }
    tables.push_back({"spin", std::move(t)});
  }
  {
    io::Table t{
        {"t_us", "segment", "ok", "qw", "qx", "qy", "qz", "cameras", "dots", "inliers", "rms_deg"},
        {}};
    for (const auto& o : res.orientations) {
      const Eigen::Quaterniond q(o.estimate.world_from_ball);
      t.addRow({double(o.t_us), double(o.segment), o.estimate.ok ? 1.0 : 0.0, q.w(), q.x(), q.y(),
                q.z(), double(o.cameras), double(o.estimate.observed), double(o.estimate.inliers),
                o.estimate.rms_rad * 180.0 / kPi});
    }
    tables.push_back({"orientations", std::move(t)});
  }
  for (const auto& cl : res.cameras) {
    io::Table t{
        {"t_us", "x_px", "y_px", "r_px", "vx_px_per_ms", "vy_px_per_ms", "visible", "x_m", "y_m",
         "z_m", "vx_mps", "vy_mps", "vz_mps", "wx_radps", "wy_radps", "wz_radps", "segment"},
        {}};
    for (const auto& l : cl.labels)
      t.addRow({double(l.t_us), l.centre_px.x(), l.centre_px.y(), l.radius_px,
                l.velocity_px_per_ms.x(), l.velocity_px_per_ms.y(), l.visible() ? 1.0 : 0.0,
                l.p_m.x(), l.p_m.y(), l.p_m.z(), l.v_mps.x(), l.v_mps.y(), l.v_mps.z(),
                l.w_radps.x(), l.w_radps.y(), l.w_radps.z(), double(l.segment)});
    tables.push_back({"cameras/" + cl.camera, std::move(t)});
  }
  fs::create_directories(dir / "labels");
  const fs::path file = dir / "labels" / "labels.h5";
  io::writeTables(file, tables);
  return file;
}

}  // namespace rallies::label
