#include "rallies/detect/samples.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "rallies/core/error.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::detect {
namespace fs = std::filesystem;

namespace {

struct Map {
  double cx, cy, kx, ky;  // crop centre (sensor px) and signed zoom per axis
  double ox, oy;          // crop coordinate of the centre
};

Map makeMap(const InputSpec& spec, int x0, int y0, const CropTransform& tr) {
  Map m{};
  m.ox = (spec.width_px - 1) / 2.0;
  m.oy = (spec.height_px - 1) / 2.0;
  m.cx = x0 + m.ox;
  m.cy = y0 + m.oy;
  m.kx = tr.zoom * (tr.flip_x ? -1.0 : 1.0);
  m.ky = tr.zoom * (tr.flip_y ? -1.0 : 1.0);
  return m;
}

}  // namespace

void renderCrop(std::span<const Event> events, TimeUs t_ref_us, const InputSpec& spec, int x0,
                int y0, const CropTransform& transform, std::span<float> out) {
  if (out.size() != spec.size())
    throw Error("renderCrop: output holds " + std::to_string(out.size()) + " floats, expected " +
                std::to_string(spec.size()));
  if (spec.channels != 1 && spec.channels != 2)
    throw Error("renderCrop: " + std::to_string(spec.channels) + " channels (1 or 2)");
  std::fill(out.begin(), out.end(), 0.0F);
  const Map m = makeMap(spec, x0, y0, transform);
  const bool identity = transform.zoom == 1.0 && !transform.flip_x && !transform.flip_y;
  repr::SurfaceConfig sc;
  sc.tau_us = double(spec.window_us);
  sc.decay = spec.decay;
  const TimeUs t_lo = t_ref_us - spec.window_us;
  const std::size_t plane = std::size_t(spec.width_px) * spec.height_px;
  for (const Event& e : events) {
    if (e.t_us <= t_lo || e.t_us > t_ref_us) continue;
    long col = 0, row = 0;
    if (identity) {
      col = long(e.x) - x0;
      row = long(e.y) - y0;
    } else {
      col = std::lround((e.x - m.cx) * m.kx + m.ox);
      row = std::lround((e.y - m.cy) * m.ky + m.oy);
    }
    if (col < 0 || row < 0 || col >= spec.width_px || row >= spec.height_px) continue;
    const std::size_t pix = std::size_t(row) * spec.width_px + std::size_t(col);
    if (spec.channels == 1) {
      out[pix] = 1.0F;
    } else {
      out[(e.p > 0 ? plane : 0) + pix] = repr::decayValue(double(t_ref_us - e.t_us), sc);
    }
  }
}

int cropOrigin(double centre_px, int crop_px, int sensor_px) {
  return std::clamp(int(std::lround(centre_px - crop_px / 2.0)), 0,
                    std::max(0, sensor_px - crop_px));
}

BallTarget transformTarget(const BallTarget& ball, const InputSpec& spec, int x0, int y0,
                           const CropTransform& transform, PixelConvention pixels) {
  const Map m = makeMap(spec, x0, y0, transform);
  // The map works on pixel indices; a projected coordinate is the index plus half a pixel.
  const double half = pixelOffsetPx(pixels);
  BallTarget b = ball;
  b.x_px = (ball.x_px - half - m.cx) * m.kx + m.ox + half;
  b.y_px = (ball.y_px - half - m.cy) * m.ky + m.oy + half;
  b.r_px = ball.r_px * transform.zoom;
  b.vx_px_per_ms = ball.vx_px_per_ms * m.kx;
  b.vy_px_per_ms = ball.vy_px_per_ms * m.ky;
  return b;
}

std::span<const Event> CameraData::window(TimeUs t_us, TimeUs window_us) const {
  const auto lo = std::upper_bound(events.begin(), events.end(), t_us - window_us,
                                   [](TimeUs t, const Event& e) { return t < e.t_us; });
  const auto hi =
      std::upper_bound(lo, events.end(), t_us, [](TimeUs t, const Event& e) { return t < e.t_us; });
  return {lo, hi};
}

int eventsNear(std::span<const Event> events, double x_px, double y_px, double radius_px) {
  int n = 0;
  const double r2 = radius_px * radius_px;
  for (const Event& e : events) {
    const double dx = e.x - x_px, dy = e.y - y_px;
    if (dx * dx + dy * dy <= r2) ++n;
  }
  return n;
}

std::vector<CameraData> loadRecordingCameras(const fs::path& recording_dir, LabelSource labels,
                                             const std::vector<std::string>& only_cameras) {
  const sim::RecordingInfo info = sim::readRecordingInfo(recording_dir, sim::FrameFiles::Optional);
  const fs::path label_file = labels == LabelSource::Pipeline
                                  ? recording_dir / "labels" / "labels.h5"
                                  : recording_dir / "truth.h5";
  if (!fs::exists(label_file))
    throw Error(label_file.string() + ": missing" +
                (labels == LabelSource::Pipeline
                     ? " (run `rallies label " + recording_dir.string() + "` first)"
                     : std::string(" (the truth of a simulated recording; an imported one "
                                   "has none)")));
  for (const std::string& want : only_cameras) (void)sim::eventFile(info, want);
  std::vector<CameraData> out;
  for (std::size_t k = 0; k < info.event_files.size(); ++k) {
    const auto& [name, file] = info.event_files[k];
    if (!only_cameras.empty() &&
        std::find(only_cameras.begin(), only_cameras.end(), name) == only_cameras.end())
      continue;
    CameraData cam;
    cam.recording = recording_dir.filename().string();
    cam.camera = name;
    for (const CameraModel& c : info.rig.cameras)
      if (c.name == name) {
        cam.width_px = c.width_px;
        cam.height_px = c.height_px;
      }
    io::EventChunk chunk = io::readEventFile(file);
    // A file cut at a word's boundary reads without an error: its count, as recording.yaml
    // gives it, tells (training or scoring on part of a camera would go unnoticed).
    if (k < info.event_counts.size() && info.event_counts[k] &&
        *info.event_counts[k] != chunk.events.size())
      throw Error(file.string() + ": holds " + std::to_string(chunk.events.size()) +
                  " events, but recording.yaml says it held " +
                  std::to_string(*info.event_counts[k]) +
                  " when it was written (truncated or changed since?)");
    cam.events = std::move(chunk.events);
    const io::Table t = io::readTable(label_file, "cameras/" + name);
    const bool pipe = labels == LabelSource::Pipeline;
    const std::size_t ct = t.column("t_us");
    const std::size_t cx = t.column(pipe ? "x_px" : "u_px");
    const std::size_t cy = t.column(pipe ? "y_px" : "v_px");
    const std::size_t cr = t.column("r_px");
    const std::size_t cvx = t.column(pipe ? "vx_px_per_ms" : "vu_px_per_ms");
    const std::size_t cvy = t.column(pipe ? "vy_px_per_ms" : "vv_px_per_ms");
    const std::size_t cvis = t.column(pipe ? "visible" : "in_image");
    const std::size_t cocc = pipe ? 0 : t.column("occluded");
    cam.labels.reserve(t.rows());
    for (std::size_t i = 0; i < t.rows(); ++i) {
      CameraData::Label l;
      l.t_us = TimeUs(std::llround(t.at(i, ct)));
      l.ball = {t.at(i, cx), t.at(i, cy), t.at(i, cr), t.at(i, cvx), t.at(i, cvy), true};
      l.visible = t.at(i, cvis) > 0.5 && (pipe || t.at(i, cocc) < 0.5) &&
                  std::isfinite(l.ball.x_px) && std::isfinite(l.ball.y_px) && l.ball.r_px > 0;
      if (!std::isfinite(l.ball.vx_px_per_ms) || !std::isfinite(l.ball.vy_px_per_ms))
        l.ball.has_velocity = false;
      cam.labels.push_back(l);
    }
    out.push_back(std::move(cam));
  }
  if (out.empty())
    throw Error(recording_dir.string() + ": no event camera" +
                (only_cameras.empty() ? std::string() : " of those asked for"));
  return out;
}

RecordingSamples::RecordingSamples(std::vector<CameraData> cameras, RecordingSampleConfig config)
    : cameras_(std::move(cameras)), config_(config) {
  const int stride = std::max(1, config_.label_stride);
  for (std::uint32_t c = 0; c < cameras_.size(); ++c) {
    const CameraData& cam = cameras_[c];
    if (cam.events.empty()) continue;
    const TimeUs t_first = cam.events.front().t_us + config_.spec.window_us;
    for (std::uint32_t i = 0; i < cam.labels.size(); i += std::uint32_t(stride)) {
      const auto& l = cam.labels[i];
      if (l.t_us < t_first || l.t_us > cam.events.back().t_us) continue;
      if (!l.visible) {
        absent_.push_back({c, i});
        continue;
      }
      const auto w = cam.window(l.t_us, config_.spec.window_us);
      if (eventsNear(w, l.ball.x_px, l.ball.y_px, 1.5 * l.ball.r_px + 1.0) >=
          config_.min_support_events)
        positives_.push_back({c, i});
    }
  }
  if (positives_.empty())
    throw Error("training samples: no visible, event-supported ball label in " +
                std::to_string(cameras_.size()) + " camera(s)");
}

TrainingSample RecordingSamples::draw(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double u = u01(rng);
  const double p_absent = absent_.empty() ? 0.0 : 0.1;
  if (u < config_.p_negative) {
    const Ref r =
        positives_[std::uniform_int_distribution<std::size_t>(0, positives_.size() - 1)(rng)];
    return make(r, true, rng);
  }
  if (u < config_.p_negative + p_absent) {
    const Ref r = absent_[std::uniform_int_distribution<std::size_t>(0, absent_.size() - 1)(rng)];
    return make(r, true, rng);
  }
  const Ref r =
      positives_[std::uniform_int_distribution<std::size_t>(0, positives_.size() - 1)(rng)];
  return make(r, false, rng);
}

std::vector<Event> dropBallHalf(std::span<const Event> window, TimeUs t_ref_us,
                                const BallTarget& ball, double angle_rad, double offset_r,
                                double keep, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double ux = std::cos(angle_rad), uy = std::sin(angle_rad);
  const double vx = ball.has_velocity ? ball.vx_px_per_ms : 0.0;
  const double vy = ball.has_velocity ? ball.vy_px_per_ms : 0.0;
  const double reach = ball.r_px + 1.5, cut = offset_r * ball.r_px;
  std::vector<Event> kept;
  kept.reserve(window.size());
  for (const Event& e : window) {
    const double back_ms = 1e-3 * double(t_ref_us - e.t_us);
    const double rx = double(e.x) + 0.5 - (ball.x_px - vx * back_ms);
    const double ry = double(e.y) + 0.5 - (ball.y_px - vy * back_ms);
    const bool removable = rx * rx + ry * ry <= reach * reach && rx * ux + ry * uy > cut;
    if (removable && !(keep > 0.0 && u01(rng) < keep)) continue;
    kept.push_back(e);
  }
  return kept;
}

TrainingSample RecordingSamples::make(const Ref& ref, bool negative, std::mt19937_64& rng) const {
  const CameraData& cam = cameras_[ref.camera];
  const CameraData::Label& l = cam.labels[ref.label];
  const InputSpec& spec = config_.spec;
  const auto w = cam.window(l.t_us, spec.window_us);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double W = spec.width_px, H = spec.height_px;
  double cx = 0, cy = 0;  // wanted crop centre
  if (!negative) {
    const double mx = std::max(0.0, W / 2 - config_.border_px);
    const double my = std::max(0.0, H / 2 - config_.border_px);
    cx = l.ball.x_px + (2 * u01(rng) - 1) * mx;
    cy = l.ball.y_px + (2 * u01(rng) - 1) * my;
  } else {
    bool found = false;
    for (int attempt = 0; attempt < 20 && !w.empty(); ++attempt) {
      const Event& e = w[std::uniform_int_distribution<std::size_t>(0, w.size() - 1)(rng)];
      if (!l.visible || std::abs(e.x - l.ball.x_px) > 0.75 * W ||
          std::abs(e.y - l.ball.y_px) > 0.75 * H) {
        cx = e.x;
        cy = e.y;
        found = true;
        break;
      }
    }
    if (!found) {
      cx = u01(rng) * cam.width_px;
      cy = u01(rng) * cam.height_px;
    }
  }
  const int x0 = cropOrigin(cx, spec.width_px, cam.width_px);
  const int y0 = cropOrigin(cy, spec.height_px, cam.height_px);
  const Augmentation& a = config_.augmentation;
  CropTransform tr;
  if (u01(rng) < a.p_zoom) tr.zoom = a.zoom_min * std::pow(a.zoom_max / a.zoom_min, u01(rng));
  tr.flip_x = u01(rng) < a.p_flip_x;
  tr.flip_y = u01(rng) < a.p_flip_y;
  TrainingSample s;
  s.input.resize(spec.size());
  if (!negative && a.p_drop_half > 0.0 && u01(rng) < a.p_drop_half) {
    const double angle = 2.0 * std::numbers::pi * u01(rng);
    const double offset = a.drop_half_offset * (2.0 * u01(rng) - 1.0);
    const double keep = a.drop_half_keep_max * u01(rng);
    renderCrop(dropBallHalf(w, l.t_us, l.ball, angle, offset, keep, rng), l.t_us, spec, x0, y0, tr,
               s.input);
  } else {
    renderCrop(w, l.t_us, spec, x0, y0, tr, s.input);
  }
  if (spec.channels == 2 && a.p_swap_polarity > 0.0 && u01(rng) < a.p_swap_polarity) {
    const auto plane = std::ptrdiff_t(spec.width_px) * spec.height_px;
    std::swap_ranges(s.input.begin(), s.input.begin() + plane, s.input.begin() + plane);
  }
  if (l.visible) {
    const BallTarget b = transformTarget(l.ball, spec, x0, y0, tr, config_.label_pixels);
    const bool inside = b.x_px >= 0 && b.y_px >= 0 && b.x_px < W && b.y_px < H;
    if (inside && (!negative || eventsNear(w, l.ball.x_px, l.ball.y_px, 1.5 * l.ball.r_px + 1.0) >=
                                    config_.min_support_events))
      s.balls.push_back(b);
  }
  return s;
}

ImageSamples::ImageSamples(InputSpec spec, std::vector<Item> items, int max_shift_px,
                           Augmentation augmentation, double p_empty)
    : spec_(spec),
      items_(std::move(items)),
      max_shift_px_(max_shift_px),
      aug_(augmentation),
      p_empty_(p_empty) {
  if (items_.empty()) throw Error("training samples: no input");
  for (const Item& it : items_)
    if (it.input.size() != spec_.size())
      throw Error("training samples: an input holds " + std::to_string(it.input.size()) +
                  " floats, expected " + std::to_string(spec_.size()));
}

TrainingSample ImageSamples::draw(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  TrainingSample s;
  s.input.assign(spec_.size(), 0.0F);
  if (u01(rng) < p_empty_) return s;
  const Item& it = items_[std::uniform_int_distribution<std::size_t>(0, items_.size() - 1)(rng)];
  std::uniform_int_distribution<int> shift(-max_shift_px_, max_shift_px_);
  const int dx = shift(rng), dy = shift(rng);
  const bool fx = u01(rng) < aug_.p_flip_x, fy = u01(rng) < aug_.p_flip_y;
  const int W = spec_.width_px, H = spec_.height_px;
  for (int c = 0; c < spec_.channels; ++c)
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        int sx = x - dx, sy = y - dy;  // source pixel before the shift
        if (sx < 0 || sy < 0 || sx >= W || sy >= H) continue;
        const int tx = fx ? W - 1 - x : x, ty = fy ? H - 1 - y : y;
        s.input[std::size_t((c * H + ty) * W + tx)] = it.input[std::size_t((c * H + sy) * W + sx)];
      }
  BallTarget b = it.ball;
  b.x_px += dx;
  b.y_px += dy;
  if (fx) {
    b.x_px = W - 1 - b.x_px;
    b.vx_px_per_ms = -b.vx_px_per_ms;
  }
  if (fy) {
    b.y_px = H - 1 - b.y_px;
    b.vy_px_per_ms = -b.vy_px_per_ms;
  }
  if (b.x_px >= 0 && b.y_px >= 0 && b.x_px < W && b.y_px < H) s.balls.push_back(b);
  return s;
}

}  // namespace rallies::detect
