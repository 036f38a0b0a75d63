// Assembling a recording folder from real cameras' files: every file checked against the rig and
// read through once (counts and time span), then copied or linked, and recording.yaml written.
#include "rallies/sim/import.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <system_error>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <yaml-cpp/yaml.h>

#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/io/raw_header.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::sim {

namespace fs = std::filesystem;

namespace {

const CameraModel& rigCamera(const Rig& rig, const std::string& name, CameraKind kind,
                             const fs::path& rig_file) {
  const auto it = std::find_if(rig.cameras.begin(), rig.cameras.end(),
                               [&](const CameraModel& m) { return m.name == name; });
  if (it == rig.cameras.end())
    throw Error(fmt::format("camera '{}' is not in the rig {}", name, rig_file.string()));
  if (it->kind != kind)
    throw Error(fmt::format("camera '{}' is not {} camera in the rig {}", name,
                            kind == CameraKind::Event ? "an event" : "a frame", rig_file.string()));
  return *it;
}

void checkTime(TimeUs t, const fs::path& file) {
  if (t < 0 || t > kMaxRecordingTimeUs)
    throw Error(fmt::format("{}: time {} us lies outside [0, 1e15] us", file.string(), t));
}

ImportedFile scanEvents(const std::string& camera, const fs::path& file, const CameraModel& cam,
                        const ImportConfig& cfg, std::vector<TimeUs>& rising_edges) {
  io::ReadOptions o;
  o.evt21_legacy = cfg.evt21_legacy;
  std::unique_ptr<io::EventReader> reader;
  try {
    reader = io::openEventFile(file, o);
  } catch (const Error& first) {
    // Old RAW and DAT headers give no sensor size: the rig's camera gives it.
    o.geometry = SensorGeometry{cam.width_px, cam.height_px};
    try {
      reader = io::openEventFile(file, o);
    } catch (const Error&) {
      throw first;
    }
  }
  const bool sizeless = o.geometry.has_value();
  const auto& info = reader->info();
  if (info.geometry.width_px != cam.width_px || info.geometry.height_px != cam.height_px)
    throw Error(fmt::format("{}: a {}x{} sensor, but camera '{}' is {}x{} in the rig",
                            file.string(), info.geometry.width_px, info.geometry.height_px, camera,
                            cam.width_px, cam.height_px));
  if (const std::string named = info.cameraName(); !named.empty() && named != camera)
    throw Error(fmt::format("{}: holds the events of camera '{}', not of '{}'", file.string(),
                            named, camera));
  ImportedFile out;
  out.camera = camera;
  out.source = file;
  std::vector<std::string> why;
  if (sizeless) why.push_back("the header gives no sensor size; the rig's");
  if (info.format == io::EventFormat::Evt21 &&
      !io::rawFormat(io::readRawHeader(file), file.string()).byte_order_given)
    why.push_back(fmt::format("the header gives no EVT 2.1 byte order; {} ({})",
                              info.legacy_byte_order ? "legacy" : "normal",
                              info.byte_order_from_data ? "from the data" : "as given"));
  if (!why.empty()) out.converted = "EVT 3.0: " + fmt::format("{}", fmt::join(why, "; "));
  out.first_us = std::numeric_limits<TimeUs>::max();
  out.last_us = std::numeric_limits<TimeUs>::min();
  io::EventChunk chunk;
  try {
    while (reader->next(chunk)) {
      for (const auto& e : chunk.events) {
        out.first_us = std::min(out.first_us, e.t_us);
        out.last_us = std::max(out.last_us, e.t_us);
      }
      out.count += chunk.events.size();
      out.triggers += chunk.triggers.size();
      for (const auto& tr : chunk.triggers)
        if (tr.p == 1) rising_edges.push_back(tr.t_us);
    }
  } catch (const Error& e) {
    // What the import chose is the likelier cause than damage: a byte order against the
    // header's, or the rig's sensor size for a file that gives none.
    if (info.format == io::EventFormat::Evt21 && cfg.evt21_legacy) {
      const io::RawFormat rf = io::rawFormat(io::readRawHeader(file), file.string());
      if (rf.byte_order_given && rf.legacy_byte_order != *cfg.evt21_legacy)
        throw Error(fmt::format(
            "{} (its header gives the {} byte order, which --evt21-byte-order {} overrode: "
            "leave the option out)",
            e.what(), rf.legacy_byte_order ? "legacy" : "normal",
            *cfg.evt21_legacy ? "legacy" : "normal"));
    }
    if (sizeless)
      throw Error(fmt::format(
          "{} (the file's header gives no sensor size, and camera '{}' is {}x{} in the rig: is "
          "that its size? If it is, `rallies convert {} OUT.raw --skip-invalid --geometry {}x{}` "
          "keeps what can be read)",
          e.what(), camera, cam.width_px, cam.height_px, file.string(), cam.width_px,
          cam.height_px));
    throw Error(std::string(e.what()) +
                " (to import what can be read, first run `rallies convert " + file.string() +
                " OUT.raw --skip-invalid`)");
  }
  if (out.count == 0) throw Error(file.string() + ": holds no events");
  checkTime(out.first_us, file);
  checkTime(out.last_us, file);
  return out;
}

// The median of each frame's trigger time minus the nearest edge (`edges` sorted, not empty).
double triggerOffset(const std::vector<TimeUs>& frames, const std::vector<TimeUs>& edges) {
  std::vector<double> d;
  d.reserve(frames.size());
  for (const TimeUs t : frames) {
    const auto it = std::lower_bound(edges.begin(), edges.end(), t);
    TimeUs best = it == edges.end() ? edges.back() : *it;
    if (it != edges.begin() && (it == edges.end() || t - *(it - 1) < *it - t)) best = *(it - 1);
    d.push_back(double(t - best));
  }
  std::nth_element(d.begin(), d.begin() + std::ptrdiff_t(d.size() / 2), d.end());
  return d[d.size() / 2];
}

ImportedFile scanFrames(
    const std::string& camera, const fs::path& file, const CameraModel& cam,
    const std::vector<std::pair<std::string, std::vector<TimeUs>>>& edges_by_camera) {
  const io::Hdf5FrameReader reader(file);
  const auto& info = reader.info();
  if (info.width_px != cam.width_px || info.height_px != cam.height_px)
    throw Error(fmt::format("{}: {}x{} frames, but camera '{}' is {}x{} in the rig", file.string(),
                            info.width_px, info.height_px, camera, cam.width_px, cam.height_px));
  if (!info.camera_name.empty() && info.camera_name != camera)
    throw Error(fmt::format("{}: holds the frames of camera '{}', not of '{}'", file.string(),
                            info.camera_name, camera));
  // The mosaic and the exposure the labelling takes from the file: they must be the rig's (a
  // pattern of another camera finds no ball; another exposure moves every frame's time).
  if (!cam.bayer_pattern.empty() && info.bayer_pattern != cam.bayer_pattern)
    throw Error(fmt::format(
        "{}: a {} mosaic, but camera '{}' is {} in the rig (rallies import-frames --bayer sets "
        "the file's)",
        file.string(), info.bayer_pattern, camera, cam.bayer_pattern));
  if (info.exposure_us > 0 && cam.exposure_us > 0 &&
      std::abs(info.exposure_us - cam.exposure_us) > 0.5)
    throw Error(fmt::format(
        "{}: frames exposed {:g} us, but camera '{}' is exposed {:g} us in the rig (rallies "
        "import-frames --exposure-us sets the file's; 0, its default, leaves it to the rig)",
        file.string(), info.exposure_us, camera, cam.exposure_us));
  if (reader.frameCount() == 0) throw Error(file.string() + ": holds no frames");
  // The trigger's spacing against the camera's rate: times in another unit (ns, ms) or another
  // camera's file would pass every other check.
  if (reader.frameCount() > 2 && cam.frame_rate_hz > 0) {
    std::vector<double> gaps;
    const auto& tt = reader.triggerTimes();
    for (std::size_t i = 1; i < tt.size(); ++i) gaps.push_back(double(tt[i] - tt[i - 1]));
    std::nth_element(gaps.begin(), gaps.begin() + std::ptrdiff_t(gaps.size() / 2), gaps.end());
    const double median_us = gaps[gaps.size() / 2], period_us = 1e6 / cam.frame_rate_hz;
    if (median_us < 0.8 * period_us || median_us > 1.25 * period_us)
      throw Error(fmt::format(
          "{}: its triggers are a median {:.0f} us apart, but camera '{}' runs at {:g} Hz in "
          "the rig ({:.0f} us): times in another unit than microseconds, or another camera's "
          "file?",
          file.string(), median_us, camera, cam.frame_rate_hz, period_us));
  }
  ImportedFile out;
  out.camera = camera;
  out.source = file;
  out.count = reader.frameCount();
  out.first_us = reader.triggerTimes().front();
  out.last_us = reader.triggerTimes().back();
  checkTime(out.first_us, file);
  checkTime(out.last_us, file);
  // Against each event camera's own edges: the one furthest off is reported.
  for (const auto& [event_camera, edges] : edges_by_camera) {
    const double offset = triggerOffset(reader.triggerTimes(), edges);
    if (!out.trigger_offset_us || std::abs(offset) > std::abs(*out.trigger_offset_us)) {
      out.trigger_offset_us = offset;
      out.trigger_offset_camera = event_camera;
    }
  }
  return out;
}

void place(const fs::path& source, const fs::path& target, bool symlink) {
  std::error_code ec;
  if (symlink) {
    fs::create_symlink(fs::absolute(source).lexically_normal(), target, ec);
  } else {
    fs::copy_file(source, target, ec);
  }
  if (ec)
    throw Error(fmt::format("cannot {} {} to {}: {}", symlink ? "link" : "copy", source.string(),
                            target.string(), ec.message()));
}

void writeMeta(const fs::path& dir, const ImportConfig& cfg, const ImportSummary& s) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "rallies_version" << YAML::Value << cfg.version;
  y << YAML::Key << "lab" << YAML::Value << cfg.lab;
  y << YAML::Key << "source" << YAML::Value << "import";
  y << YAML::Key << "start_us" << YAML::Value << s.start_us;
  y << YAML::Key << "end_us" << YAML::Value << s.end_us;
  y << YAML::Key << "duration_s" << YAML::Value << double(s.end_us - s.start_us) * 1e-6;
  y << YAML::Key << "rig" << YAML::Value << "rig.yaml";
  const auto list = [&](const char* key, const char* count_key,
                        const std::vector<ImportedFile>& files) {
    y << YAML::Key << key << YAML::Value << YAML::BeginSeq;
    for (const auto& f : files) {
      y << YAML::BeginMap << YAML::Key << "name" << YAML::Value << f.camera << YAML::Key << "file"
        << YAML::Value << f.file << YAML::Key << count_key << YAML::Value << f.count << YAML::Key
        << "first_us" << YAML::Value << f.first_us << YAML::Key << "last_us" << YAML::Value
        << f.last_us << YAML::Key << "source" << YAML::Value
        << fs::absolute(f.source).lexically_normal().string();
      if (!f.converted.empty()) y << YAML::Key << "converted" << YAML::Value << f.converted;
      if (f.trigger_offset_us) {
        y << YAML::Key << "trigger_offset_us" << YAML::Value << *f.trigger_offset_us;
        y << YAML::Key << "trigger_offset_camera" << YAML::Value << f.trigger_offset_camera;
      }
      y << YAML::EndMap;
    }
    y << YAML::EndSeq;
  };
  list("event_cameras", "events", s.event_files);
  list("frame_cameras", "frames", s.frame_files);
  y << YAML::EndMap;
  std::ofstream meta(dir / "recording.yaml");
  meta << "# Recording assembled by rallies import\n" << y.c_str() << "\n";
  if (!meta) throw Error("cannot write '" + (dir / "recording.yaml").string() + "'");
}

}  // namespace

ImportSummary importRecording(const ImportConfig& cfg, const fs::path& dir,
                              const std::function<void(const ImportedFile&)>& progress) {
  if (!validLabName(cfg.lab))
    throw Error("lab name '" + cfg.lab + "': use 1 to 32 letters, digits, '_' or '-'");
  if (cfg.event_files.empty()) throw Error("import: give at least one event camera's file");
  std::error_code ec;
  if (fs::exists(dir, ec) && !(fs::is_directory(dir, ec) && fs::is_empty(dir, ec)))
    throw Error("'" + dir.string() + "' exists and is not an empty folder");
  const Rig rig = loadRig(cfg.rig_file);
  std::vector<std::string> seen;
  const auto once = [&](const std::string& camera) {
    if (std::find(seen.begin(), seen.end(), camera) != seen.end())
      throw Error("camera '" + camera + "' is given twice");
    seen.push_back(camera);
  };

  ImportSummary s;
  // Each event file's rising trigger edges, sorted (cameras without triggers left out).
  std::vector<std::pair<std::string, std::vector<TimeUs>>> edges_by_camera;
  for (const auto& [camera, file] : cfg.event_files) {
    once(camera);
    if (!fs::exists(file)) throw Error("'" + file.string() + "': no such file");
    if (!fs::is_regular_file(file)) throw Error("'" + file.string() + "' is not a file");
    std::vector<TimeUs> edges;
    ImportedFile f = scanEvents(
        camera, file, rigCamera(rig, camera, CameraKind::Event, cfg.rig_file), cfg, edges);
    if (!edges.empty()) {
      std::sort(edges.begin(), edges.end());
      edges_by_camera.emplace_back(camera, std::move(edges));
    }
    std::string ext = file.extension().string();
    for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
    f.file = "events/" + camera + (ext.empty() || !f.converted.empty() ? ".raw" : ext);
    s.event_files.push_back(std::move(f));
    if (progress) progress(s.event_files.back());
  }
  // Each event camera's edges against the others': on one clock the same trigger lands within
  // microseconds in every camera (a camera shifted by whole trigger periods passes unseen).
  for (auto& f : s.event_files) {
    const auto own = std::find_if(edges_by_camera.begin(), edges_by_camera.end(),
                                  [&](const auto& e) { return e.first == f.camera; });
    if (own == edges_by_camera.end()) continue;
    for (const auto& [other, edges] : edges_by_camera) {
      if (other == f.camera) continue;
      const double offset = triggerOffset(own->second, edges);
      if (!f.trigger_offset_us || std::abs(offset) > std::abs(*f.trigger_offset_us)) {
        f.trigger_offset_us = offset;
        f.trigger_offset_camera = other;
      }
    }
  }
  for (const auto& [camera, file] : cfg.frame_files) {
    once(camera);
    if (!fs::exists(file)) throw Error("'" + file.string() + "': no such file");
    if (!fs::is_regular_file(file)) throw Error("'" + file.string() + "' is not a file");
    ImportedFile f = scanFrames(
        camera, file, rigCamera(rig, camera, CameraKind::Frame, cfg.rig_file), edges_by_camera);
    f.file = "frames/" + camera + ".h5";
    s.frame_files.push_back(std::move(f));
    if (progress) progress(s.frame_files.back());
  }
  for (auto& f : s.event_files) {
    f.shares_time = s.event_files.size() + s.frame_files.size() == 1;
    for (const auto* files : {&s.event_files, &s.frame_files})
      for (const auto& g : *files)
        if (&g != &f && g.first_us <= f.last_us && f.first_us <= g.last_us) f.shares_time = true;
  }
  s.start_us = std::numeric_limits<TimeUs>::max();
  s.end_us = std::numeric_limits<TimeUs>::min();
  for (const auto* files : {&s.event_files, &s.frame_files})
    for (const auto& f : *files) {
      s.start_us = std::min(s.start_us, f.first_us);
      s.end_us = std::max(s.end_us, f.last_us + 1);
    }

  // The topmost folder this import creates (parents of `dir` included), removed on failure.
  fs::path made;
  for (fs::path p = fs::absolute(dir); !p.empty() && !fs::exists(p, ec); p = p.parent_path()) {
    made = p;
    if (p == p.parent_path()) break;
  }
  try {
    fs::create_directories(dir / "events");
    if (!s.frame_files.empty()) fs::create_directories(dir / "frames");
    saveRig(rig, dir / "rig.yaml");
    for (const auto* files : {&s.event_files, &s.frame_files})
      for (const auto& f : *files) {
        if (!f.converted.empty()) {
          const CameraModel& cam = rig.camera(f.camera);
          io::ReadOptions o;
          o.evt21_legacy = cfg.evt21_legacy;
          o.geometry = SensorGeometry{cam.width_px, cam.height_px};
          (void)io::convertEventFile(f.source, dir / f.file, io::EventFormat::Evt3, o);
        } else {
          place(f.source, dir / f.file, cfg.symlink);
        }
      }
    writeMeta(dir, cfg, s);
    (void)readRecordingInfo(dir);
  } catch (...) {
    if (!made.empty()) {
      fs::remove_all(made, ec);
    } else {
      for (const auto& entry : fs::directory_iterator(dir, ec)) fs::remove_all(entry.path(), ec);
    }
    throw;
  }
  return s;
}

}  // namespace rallies::sim
