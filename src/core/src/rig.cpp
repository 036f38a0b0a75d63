#include "rallies/core/rig.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"

namespace rallies {

std::vector<std::size_t> Rig::indicesOf(CameraKind kind) const {
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].kind == kind) out.push_back(i);
  }
  return out;
}

const CameraModel& Rig::camera(const std::string& cam_name) const {
  for (const auto& c : cameras) {
    if (c.name == cam_name) return c;
  }
  throw Error("rig '" + name + "' has no camera named '" + cam_name + "'");
}

namespace {

CameraModel parseCamera(const config::Node& n) {
  n.allowKeys({"name", "kind", "resolution", "intrinsics", "distortion_model", "distortion",
               "position", "look_at", "up", "rotation", "frame_rate_hz", "exposure_us", "bayer"});
  CameraModel c;
  c.name = n["name"].asString();
  // A camera's name names its files in a recording (events/NAME.raw, frames/NAME.h5).
  if (!validCameraName(c.name))
    n["name"].fail("camera name '" + c.name +
                   "': use 1 to 64 letters, digits, '_', '-' or '.' (not first); it names the "
                   "camera's files");
  const std::string kind = n["kind"].asString();
  if (kind == "event") {
    c.kind = CameraKind::Event;
  } else if (kind == "frame") {
    c.kind = CameraKind::Frame;
  } else {
    n["kind"].fail("expected 'event' or 'frame', got '" + kind + "'");
  }
  const auto res = n["resolution"].asDoubles(2);
  if (res[0] != std::floor(res[0]) || res[1] != std::floor(res[1]) || res[0] <= 0 || res[1] <= 0 ||
      res[0] > kMaxResolutionPx || res[1] > kMaxResolutionPx) {
    n["resolution"].fail(fmt::format("expected two positive integers [width, height], at most {}",
                                     kMaxResolutionPx));
  }
  c.width_px = static_cast<int>(res[0]);
  c.height_px = static_cast<int>(res[1]);
  const auto k = n["intrinsics"].asDoubles(4);
  if (!(k[0] > 0) || !(k[1] > 0)) {
    n["intrinsics"].fail("focal lengths fx, fy must be positive");
  }
  // A focal length is about the image's size in pixels (a 90 to 10 degree view); beyond these
  // bounds the number is a typo, and the distortion check would be the one to fail on it.
  if (k[0] < kMinFocalPx || k[1] < kMinFocalPx || k[0] > kMaxFocalPx || k[1] > kMaxFocalPx) {
    n["intrinsics"].fail(
        fmt::format("focal lengths fx = {:g}, fy = {:g} px: expected {:g} to {:g} px", k[0], k[1],
                    kMinFocalPx, kMaxFocalPx));
  }
  c.fx_px = k[0];
  c.fy_px = k[1];
  c.cx_px = k[2];
  c.cy_px = k[3];
  const std::string model = n.string("distortion_model", "radtan");
  if (model != "radtan") {
    n["distortion_model"].fail("only 'radtan' (pinhole-radtan) is supported, got '" + model + "'");
  }
  if (const auto d = n.get("distortion")) {
    const auto v = d->asDoubles(4);
    c.distortion = RadTan{v[0], v[1], v[2], v[3]};
  }
  const Vec3 position = n["position"].asVec3();
  if (position.cwiseAbs().maxCoeff() > kMaxLabDistanceM) {
    n["position"].fail(
        fmt::format("more than {:g} m from the world's origin (a lab's cameras are "
                    "within metres of its table)",
                    kMaxLabDistanceM));
  }
  if (n.has("rotation") == n.has("look_at")) {
    n.fail("give exactly one of 'rotation' (world from camera) and 'look_at'");
  }
  if (const auto r = n.get("rotation")) {
    if (!r->isSequence() || r->size() != 3) r->fail("expected 3 rows of 3 numbers");
    Mat3 R;
    for (int i = 0; i < 3; ++i) {
      const auto row = r->at(static_cast<std::size_t>(i)).asDoubles(3);
      for (int j = 0; j < 3; ++j) R(i, j) = row[static_cast<std::size_t>(j)];
    }
    const double err = (R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff();
    if (err > 1e-6) {
      std::ostringstream os;
      os << "rotation is not orthonormal (max |R^T R - I| = " << err << ")";
      r->fail(os.str());
    }
    if (R.determinant() < 0) r->fail("rotation has determinant -1 (a reflection, not a rotation)");
    c.world_from_camera = Pose{R, position};
  } else {
    const Vec3 target = n["look_at"].asVec3();
    if (target.cwiseAbs().maxCoeff() > kMaxLabDistanceM) {
      n["look_at"].fail(fmt::format("more than {:g} m from the world's origin", kMaxLabDistanceM));
    }
    const Vec3 up = n.has("up") ? n["up"].asVec3() : Vec3::UnitZ();
    try {
      c.world_from_camera = lookAt(position, target, up);
    } catch (const Error& e) {
      n["look_at"].fail(e.what());
    }
  }
  if (c.kind == CameraKind::Frame) {
    c.frame_rate_hz = n["frame_rate_hz"].asDouble();
    c.exposure_us = n["exposure_us"].asDouble();
    c.bayer_pattern = n.string("bayer", "RGGB");
    static const std::set<std::string> patterns{"RGGB", "BGGR", "GRBG", "GBRG"};
    if (!patterns.count(c.bayer_pattern)) {
      n["bayer"].fail("expected one of RGGB, BGGR, GRBG, GBRG");
    }
  } else if (n.has("frame_rate_hz") || n.has("exposure_us") || n.has("bayer")) {
    n.fail("frame_rate_hz, exposure_us and bayer apply to frame cameras only");
  }
  try {
    validate(c);
  } catch (const Error& e) {
    n.fail(e.what());
  }
  return c;
}

}  // namespace

Rig parseRig(const std::string& yaml_text, const std::string& source) {
  const config::Node root = config::Node::parse(yaml_text, source);
  root.allowKeys({"name", "description", "play_volume", "cameras"});
  Rig rig;
  rig.name = root["name"].asString();
  rig.description = root.string("description", "");
  if (const auto v = root.get("play_volume")) {
    v->allowKeys({"min", "max", "exclude_under_table"});
    rig.volume.min_m = (*v)["min"].asVec3();
    rig.volume.max_m = (*v)["max"].asVec3();
    rig.volume.exclude_under_table = v->boolean("exclude_under_table", true);
    if ((rig.volume.max_m - rig.volume.min_m).minCoeff() <= 0) {
      v->fail("max must exceed min on every axis");
    }
    for (const char* key : {"min", "max"}) {
      if ((*v)[key].asVec3().cwiseAbs().maxCoeff() > kMaxLabDistanceM) {
        (*v)[key].fail(
            fmt::format("more than {:g} m from the world's origin (the box of ball "
                        "positions around the table)",
                        kMaxLabDistanceM));
      }
    }
  }
  const config::Node cams = root["cameras"];
  if (!cams.isSequence() || cams.size() == 0) cams.fail("expected a non-empty list of cameras");
  std::set<std::string> names;
  for (std::size_t i = 0; i < cams.size(); ++i) {
    CameraModel c = parseCamera(cams.at(i));
    if (!names.insert(c.name).second) cams.at(i).fail("duplicate camera name '" + c.name + "'");
    rig.cameras.push_back(std::move(c));
  }
  return rig;
}

bool validCameraName(const std::string& name) {
  return !name.empty() && name.size() <= 64 && name.front() != '.' &&
         std::all_of(name.begin(), name.end(), [](char ch) {
           return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-' ||
                  ch == '.';
         });
}

Rig loadRig(const std::filesystem::path& file) {
  return parseRig(config::readTextFile(file, "rig file", config::Defaults::None), file.string());
}

namespace {
std::string vec(const Eigen::Ref<const Eigen::VectorXd>& v) {
  std::ostringstream os;
  os << std::setprecision(17) << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v[i];
  os << "]";
  return os.str();
}
std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    if (ch == '\n') {
      out += "\\n";
      continue;
    }
    if (ch == '\t') {
      out += "\\t";
      continue;
    }
    if (ch == '"' || ch == '\\') out += '\\';
    out += ch;
  }
  return out + "\"";
}
}  // namespace

std::string rigToYaml(const Rig& rig) {
  std::ostringstream os;
  os << std::setprecision(17);
  os << "name: " << quoted(rig.name) << "\n";
  if (!rig.description.empty()) os << "description: " << quoted(rig.description) << "\n";
  os << "play_volume:\n  min: " << vec(rig.volume.min_m) << "\n  max: " << vec(rig.volume.max_m)
     << "\n  exclude_under_table: " << (rig.volume.exclude_under_table ? "true" : "false")
     << "\ncameras:\n";
  for (const auto& c : rig.cameras) {
    os << "  - name: " << quoted(c.name) << "\n    kind: " << toString(c.kind)
       << "\n    resolution: [" << c.width_px << ", " << c.height_px << "]"
       << "\n    intrinsics: " << vec(Eigen::Vector4d(c.fx_px, c.fy_px, c.cx_px, c.cy_px))
       << "\n    distortion_model: radtan\n    distortion: "
       << vec(Eigen::Vector4d(c.distortion.k1, c.distortion.k2, c.distortion.p1, c.distortion.p2))
       << "\n    position: " << vec(c.world_from_camera.t) << "\n    rotation:\n";
    for (int i = 0; i < 3; ++i) {
      os << "      - " << vec(c.world_from_camera.R.row(i).transpose()) << "\n";
    }
    if (c.kind == CameraKind::Frame) {
      os << "    frame_rate_hz: " << c.frame_rate_hz << "\n    exposure_us: " << c.exposure_us
         << "\n    bayer: " << c.bayer_pattern << "\n";
    }
  }
  return os.str();
}

void saveRig(const Rig& rig, const std::filesystem::path& file) {
  std::ofstream out(file);
  if (!out) throw Error("cannot write rig file '" + file.string() + "'");
  out << rigToYaml(rig);
  if (!out) throw Error("failed writing rig file '" + file.string() + "'");
}

void validate(const Rig& rig) {
  std::set<std::string> names;
  for (const auto& c : rig.cameras) {
    validate(c);
    if (!names.insert(c.name).second) {
      throw Error("rig '" + rig.name + "': duplicate camera name '" + c.name + "'");
    }
  }
}

Coverage computeCoverage(const Rig& rig, double step_m, double margin_px) {
  if (!(step_m > 0) || !std::isfinite(step_m)) {
    throw Error("coverage grid step must be a positive number of metres");
  }
  Coverage cov;
  cov.step_m = step_m;
  const Vec3 lo = rig.volume.min_m;
  const Vec3 span = rig.volume.max_m - lo;
  double n_points = 1;
  for (int a = 0; a < 3; ++a) {
    // Intervals per axis; the small tolerance keeps 2.0 / 0.1 at 20 intervals, not 21.
    const double intervals = std::max(1.0, std::ceil(span[a] / step_m - 1e-9));
    n_points *= intervals + 1;
    if (n_points > 2e7) {
      std::ostringstream os;
      os << "coverage grid step " << step_m << " m gives more than 2e7 points over the rig's "
         << span.x() << " x " << span.y() << " x " << span.z()
         << " m play volume; use a coarser step";
      throw Error(os.str());
    }
    cov.size[a] = static_cast<int>(intervals) + 1;
    cov.spacing_m[a] = span[a] / intervals;
  }
  cov.min_event = 1 << 30;
  cov.min_frame = 1 << 30;
  int n3 = 0;
  int n2 = 0;
  const TableGeometry table;
  for (int i = 0; i < cov.size.x(); ++i) {
    for (int j = 0; j < cov.size.y(); ++j) {
      for (int k = 0; k < cov.size.z(); ++k) {
        const Vec3 p = lo + cov.spacing_m.cwiseProduct(Vec3(i, j, k));
        if (rig.volume.exclude_under_table && p.z() < table.surface_z_m &&
            table.over(p.x(), p.y())) {
          continue;
        }
        CoveragePoint cp{p, 0, 0};
        for (const auto& c : rig.cameras) {
          if (!sees(c, p, margin_px)) continue;
          (c.kind == CameraKind::Event ? cp.event_cameras : cp.frame_cameras)++;
        }
        cov.min_event = std::min(cov.min_event, cp.event_cameras);
        cov.min_frame = std::min(cov.min_frame, cp.frame_cameras);
        n3 += cp.frame_cameras >= 3;
        n2 += cp.event_cameras >= 2;
        cov.points.push_back(cp);
      }
    }
  }
  if (cov.points.empty()) throw Error("coverage grid is empty (every point lies under the table)");
  cov.share_frame_at_least_3 = double(n3) / double(cov.points.size());
  cov.share_event_at_least_2 = double(n2) / double(cov.points.size());
  return cov;
}

}  // namespace rallies
