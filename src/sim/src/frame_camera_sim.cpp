#include "rallies/sim/frame_camera_sim.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include <fmt/format.h>

#include "rallies/core/error.hpp"

namespace rallies::sim {

namespace {

constexpr int kTile = 16;

/// Sub-exposure sample counts required per 16 x 16 tile (0: nothing moves there).
class TileLevels {
 public:
  TileLevels(int w, int h)
      : tw_((w + kTile - 1) / kTile), th_((h + kTile - 1) / kTile), w_(w), h_(h) {
    n_.assign(std::size_t(tw_) * th_, 0);
  }
  [[nodiscard]] int tilesX() const { return tw_; }
  [[nodiscard]] int tilesY() const { return th_; }
  [[nodiscard]] int at(int tx, int ty) const { return n_[std::size_t(ty) * tw_ + tx]; }

  void markRect(const PixelRect& r, int n) {
    if (r.empty()) return;
    mark(r.x0 / kTile, r.y0 / kTile, std::min(tw_ - 1, (r.x1 - 1) / kTile),
         std::min(th_ - 1, (r.y1 - 1) / kTile), n);
  }
  /// Row runs of tiles that need exactly `n` samples, as pixel rectangles.
  void runs(int n, std::vector<PixelRect>& out) const {
    out.clear();
    for (int ty = 0; ty < th_; ++ty) {
      int tx = 0;
      while (tx < tw_) {
        if (at(tx, ty) != n) {
          ++tx;
          continue;
        }
        int end = tx;
        while (end < tw_ && at(end, ty) == n) ++end;
        out.push_back(PixelRect{tx * kTile, ty * kTile, std::min(w_, end * kTile),
                                std::min(h_, (ty + 1) * kTile)});
        tx = end;
      }
    }
  }
  /// The distinct non-zero sample counts, ascending.
  [[nodiscard]] std::vector<int> levels() const {
    std::vector<int> l;
    for (const int n : n_) {
      if (n > 0) l.push_back(n);
    }
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
    return l;
  }

 private:
  void mark(int tx0, int ty0, int tx1, int ty1, int n) {
    for (int ty = ty0; ty <= ty1; ++ty) {
      for (int tx = tx0; tx <= tx1; ++tx) {
        int& v = n_[std::size_t(ty) * tw_ + tx];
        v = std::max(v, n);
      }
    }
  }

  int tw_, th_, w_, h_;
  std::vector<int> n_;
};

/// Marks the tiles a primitive covers: within the renderer's own bound (the image of its
/// bounding sphere, outside which the renderer never draws it), capsules only along their
/// projected axis.
void markFootprint(const CameraRenderer& r, const Primitive& p, int n, TileLevels& tiles) {
  const CameraModel& cam = r.camera();
  const PixelRect image{0, 0, cam.width_px, cam.height_px};
  PixelRect bound = r.rectOf(p);
  if (bound.empty()) return;
  bound = PixelRect{bound.x0 - 1, bound.y0 - 1, bound.x1 + 1, bound.y1 + 1}.intersect(image);
  if (p.kind == Primitive::Kind::Capsule) {
    const auto ua = projectWithJacobian(cam, p.a);
    const auto ub = projectWithJacobian(cam, p.b);
    if (ua && ub && ua->depth_m > p.radius_m + 0.05 && ub->depth_m > p.radius_m + 0.05) {
      const double z = std::min(ua->depth_m, ub->depth_m) - p.radius_m;
      const auto um = project(cam, 0.5 * (p.a + p.b));
      const double bow = um ? (*um - 0.5 * (ua->uv_px + ub->uv_px)).norm() : 1e9;
      const double rad = 1.15 * std::max(cam.fx_px, cam.fy_px) * p.radius_m / z + 3.0 + bow;
      const Vec2 ab = ub->uv_px - ua->uv_px;
      const double len = ab.norm();
      if (std::isfinite(len) && len < 4.0 * (bound.width() + bound.height()) &&
          rad < bound.width() + bound.height()) {
        const int k = std::max(1, int(std::ceil(len / 8.0)));
        for (int i = 0; i <= k; ++i) {
          const Vec2 c = ua->uv_px + ab * (double(i) / k);
          const PixelRect disc{int(std::floor(c.x() - rad)), int(std::floor(c.y() - rad)),
                               int(std::ceil(c.x() + rad)) + 1, int(std::ceil(c.y() + rad)) + 1};
          tiles.markRect(disc.intersect(bound), n);
        }
        return;
      }
    }
  }
  tiles.markRect(bound, n);
}

/// Rotation angle between two orientations.
double angleBetween(const Mat3& a, const Mat3& b) {
  const double c = std::clamp(0.5 * ((a.transpose() * b).trace() - 1.0), -1.0, 1.0);
  return std::acos(c);
}
double angleBetween(const Vec3& a, const Vec3& b) {
  const double na = a.norm(), nb = b.norm();
  if (na <= 0 || nb <= 0) return 0.0;
  return std::acos(std::clamp(a.dot(b) / (na * nb), -1.0, 1.0));
}

/// Image motion (px) of a primitive over three times: its anchor points' paths, plus the
/// surface motion of rotation (the ball's dots, a racket turning, a box). Infinite when a point
/// cannot be projected.
double imageMotionPx(const CameraModel& cam, const Primitive* p[3]) {
  const double f = std::max(cam.fx_px, cam.fy_px);
  double motion = 0.0;
  const auto path = [&](const Vec3 Primitive::*point) {
    double len = 0.0;
    std::optional<Projection> prev;
    for (int k = 0; k < 3; ++k) {
      const auto pr = projectWithJacobian(cam, p[k]->*point);
      if (!pr || pr->depth_m < 0.05) return 1e30;
      if (prev) len += (pr->uv_px - prev->uv_px).norm();
      prev = pr;
    }
    return len;
  };
  motion = path(&Primitive::a);
  if (p[0]->kind == Primitive::Kind::Capsule) motion = std::max(motion, path(&Primitive::b));
  // Rotation: the surface moves by size x angle.
  double angle = 0.0, size_m = 0.0;
  if (p[0]->kind == Primitive::Kind::Sphere && p[0]->texture == Texture::BallDots) {
    angle = angleBetween(p[0]->orientation, p[1]->orientation) +
            angleBetween(p[1]->orientation, p[2]->orientation);
    size_m = p[0]->radius_m;
  } else if (p[0]->kind == Primitive::Kind::Disc) {
    angle = angleBetween(p[0]->b, p[1]->b) + angleBetween(p[1]->b, p[2]->b);
    size_m = p[0]->radius_m;
  } else if (p[0]->kind == Primitive::Kind::Box) {
    angle = angleBetween(p[0]->R, p[1]->R) + angleBetween(p[1]->R, p[2]->R);
    size_m = p[0]->half_m.norm();
  }
  if (angle > 0 && size_m > 0) {
    const Vec3 xc = cam.world_from_camera.R.transpose() * (p[1]->a - cam.world_from_camera.t);
    const double depth = xc.z() - size_m;
    motion += depth > 0.05 ? f * size_m * std::min(angle, kPi) / depth : 1e30;
  }
  return motion;
}

int samplesFor(double motion_px, const FrameCameraSimOptions& opt) {
  const double need = motion_px / opt.max_blur_px_per_sample;
  int n = 1;
  while (n < opt.max_samples && double(n) < need) n *= 2;
  return std::clamp(n, opt.min_samples, opt.max_samples);
}

void validateOptions(const FrameCameraSimOptions& o) {
  const auto bad = [](const std::string& what) { throw Error("frame camera options: " + what); };
  if (!(o.max_blur_px_per_sample > 0)) bad("max_blur_px_per_sample must be positive");
  if (o.min_samples < 1 || o.max_samples < o.min_samples || o.max_samples > 1024) {
    bad(fmt::format("samples must satisfy 1 <= min_samples ({}) <= max_samples ({}) <= 1024",
                    o.min_samples, o.max_samples));
  }
  if (!(o.gain >= 0) || !std::isfinite(o.gain)) bad("gain must be finite and >= 0");
  if (!(o.full_well_e > 0)) bad("full_well_e must be positive");
  if (!(o.read_noise_dn >= 0) || !std::isfinite(o.read_noise_dn)) {
    bad("read_noise_dn must be finite and >= 0");
  }
  if (o.bit_depth < 8 || o.bit_depth > 16) {
    bad(fmt::format("bit_depth {} (expected 8 to 16, usually 8 or 12)", o.bit_depth));
  }
  if (!(blackLevelDn(o) < fullScaleDn(o))) {
    bad(fmt::format("black_level_dn {} is not below full scale {}", o.black_level_dn,
                    fullScaleDn(o)));
  }
  if (o.transfer == FrameTransfer::Gamma && !(o.gamma > 0)) bad("gamma must be positive");
  if (!(o.exposure_us >= 0) || !std::isfinite(o.exposure_us)) {
    bad("exposure_us must be finite and >= 0");
  }
}

/// The exposure integral: calls sink(rect, rgb) with the averaged linear RGB of every rendered
/// run (3 floats per pixel); pixels outside the runs are the static background.
template <typename Sink>
void integrateExposure(const CameraRenderer& renderer, const DynamicScene& scene, double t0_s,
                       const FrameCameraSimOptions& opt, FrameRenderStats* stats, Sink&& sink) {
  validateOptions(opt);
  const CameraModel& cam = renderer.camera();
  const double T_s = exposureUs(cam, opt) * 1e-6;
  FrameRenderStats st;

  // Samples per primitive from its motion at the start, middle and end of the exposure. The
  // player list has a fixed layout; the ball may enter or leave the rally within the exposure.
  std::array<std::vector<Primitive>, 3> ball, players;
  for (int k = 0; k < 3; ++k) {
    const double t = t0_s + 0.5 * k * T_s;
    scene.ballPrimitives(t, ball[k]);
    scene.playerPrimitives(t, players[k]);
  }
  const auto samplesOf = [&](const std::array<std::vector<Primitive>, 3>& lists) {
    std::vector<int> n;
    const std::size_t m = lists[0].size();
    const bool same = lists[1].size() == m && lists[2].size() == m;
    for (std::size_t i = 0; same && i < m; ++i) {
      const Primitive* p[3] = {&lists[0][i], &lists[1][i], &lists[2][i]};
      if (p[1]->kind != p[0]->kind || p[2]->kind != p[0]->kind) {
        n.push_back(opt.max_samples);
      } else {
        n.push_back(samplesFor(imageMotionPx(cam, p), opt));
      }
    }
    return std::pair(same, n);
  };
  const auto [ball_same, ball_n] = samplesOf(ball);
  const auto [players_same, players_n] = samplesOf(players);
  int n_max = opt.min_samples;
  for (const int n : ball_n) n_max = std::max(n_max, n);
  for (const int n : players_n) n_max = std::max(n_max, n);
  if (!ball_same || !players_same) n_max = opt.max_samples;

  // Tiles: every primitive's footprint at n_max + 1 times over the whole exposure, each with its
  // own sample count (the most any primitive there needs).
  TileLevels tiles(cam.width_px, cam.height_px);
  std::vector<Primitive> prims;
  for (int i = 0; i <= n_max; ++i) {
    const double t = t0_s + T_s * double(i) / n_max;
    prims.clear();
    scene.ballPrimitives(t, prims);
    for (std::size_t k = 0; k < prims.size(); ++k) {
      const int n = ball_same && k < ball_n.size() ? ball_n[k] : opt.max_samples;
      markFootprint(renderer, prims[k], n, tiles);
    }
    prims.clear();
    scene.playerPrimitives(t, prims);
    for (std::size_t k = 0; k < prims.size(); ++k) {
      const int n = players_same && k < players_n.size() ? players_n[k] : opt.max_samples;
      markFootprint(renderer, prims[k], n, tiles);
    }
  }

  // Each group of tiles with the same sample count: render its runs at the sample times (the
  // middles of n equal parts of the exposure) and average.
  std::vector<PixelRect> runs;
  std::vector<std::vector<float>> acc;
  std::vector<float> buf;
  PreparedScene prepared;
  for (const int n : tiles.levels()) {
    tiles.runs(n, runs);
    acc.resize(runs.size());
    for (std::size_t r = 0; r < runs.size(); ++r) {
      acc[r].assign(3 * std::size_t(runs[r].area()), 0.0f);
      st.tiles += std::uint64_t((runs[r].width() + kTile - 1) / kTile);
    }
    for (int j = 0; j < n; ++j) {
      const double t = t0_s + T_s * (j + 0.5) / n;
      prims.clear();
      scene.primitives(t, prims);
      renderer.prepare(prims, prepared);
      for (std::size_t r = 0; r < runs.size(); ++r) {
        buf.resize(acc[r].size());
        renderer.renderRgb(runs[r], prepared, buf.data());
        for (std::size_t k = 0; k < buf.size(); ++k) acc[r][k] += buf[k];
        st.rendered_pixels += std::uint64_t(runs[r].area());
      }
    }
    const float inv = 1.0f / float(n);
    for (std::size_t r = 0; r < runs.size(); ++r) {
      for (float& v : acc[r]) v *= inv;
      sink(runs[r], acc[r].data());
    }
    st.max_samples_used = std::max(st.max_samples_used, n);
  }
  if (stats) *stats = st;
}

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

/// Standard normal approximation from one hash: the sum of four 16-bit uniforms (Irwin-Hall),
/// scaled to unit variance; tails end at +-3.46 sigma.
float approxNormal(std::uint64_t h) {
  const auto u = [&](int k) { return float((h >> (16 * k)) & 0xFFFF) + 0.5f; };
  constexpr float kScale = 1.7320508f / 65536.0f;  // sqrt(12 / 4) / 2^16
  return (u(0) + u(1) + u(2) + u(3) - 2.0f * 65536.0f) * kScale;
}

}  // namespace

std::array<int, 4> bayerChannels(const std::string& pattern) {
  for (const char* p : {"RGGB", "BGGR", "GRBG", "GBRG"}) {
    if (pattern != p) continue;
    std::array<int, 4> ch{};
    for (std::size_t i = 0; i < 4; ++i) ch[i] = p[i] == 'R' ? 0 : p[i] == 'G' ? 1 : 2;
    return ch;
  }
  throw Error("unknown Bayer pattern '" + pattern + "' (expected RGGB, BGGR, GRBG or GBRG)");
}

double fullScaleDn(const FrameCameraSimOptions& o) {
  return std::ldexp(1.0, std::clamp(o.bit_depth, 1, 30)) - 1.0;
}

double blackLevelDn(const FrameCameraSimOptions& o) {
  if (o.black_level_dn >= 0) return o.black_level_dn;
  return std::ldexp(1.0, std::clamp(o.bit_depth, 1, 30) - 6);
}

double exposureUs(const CameraModel& camera, const FrameCameraSimOptions& options) {
  const double e = options.exposure_us > 0 ? options.exposure_us : camera.exposure_us;
  if (!(e > 0) || !std::isfinite(e)) {
    throw Error(
        fmt::format("camera '{}': no exposure (exposure_us is 0 in the camera and in the "
                    "frame options)",
                    camera.name));
  }
  return e;
}

std::vector<float> renderExposureRgb(const CameraRenderer& renderer, const DynamicScene& scene,
                                     double t_trigger_s, const FrameCameraSimOptions& options,
                                     FrameRenderStats* stats) {
  const int w = renderer.camera().width_px;
  std::vector<float> rgb = renderer.backgroundRgb();
  integrateExposure(renderer, scene, t_trigger_s, options, stats,
                    [&](const PixelRect& r, const float* v) {
                      for (int y = r.y0; y < r.y1; ++y) {
                        std::copy_n(v + 3 * std::size_t(y - r.y0) * r.width(), 3 * r.width(),
                                    &rgb[3 * (std::size_t(y) * w + r.x0)]);
                      }
                    });
  return rgb;
}

std::vector<std::uint16_t> renderBayerFrame(const CameraRenderer& renderer,
                                            const DynamicScene& scene, double t_trigger_s,
                                            const FrameCameraSimOptions& options,
                                            std::uint64_t seed, FrameRenderStats* stats) {
  validateOptions(options);
  const CameraModel& cam = renderer.camera();
  const std::string pattern = !options.bayer_pattern.empty() ? options.bayer_pattern
                              : !cam.bayer_pattern.empty()   ? cam.bayer_pattern
                                                             : std::string("RGGB");
  const std::array<int, 4> cfa = bayerChannels(pattern);
  const int w = cam.width_px, h = cam.height_px;

  // Linear intensity through the colour filters: the background, then the rendered runs.
  const std::vector<float>& bg = renderer.backgroundRgb();
  std::vector<float> mosaic(std::size_t(w) * h);
  for (int y = 0; y < h; ++y) {
    const int row = 2 * (y & 1);
    for (int x = 0; x < w; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      mosaic[i] = bg[3 * i + std::size_t(cfa[std::size_t(row + (x & 1))])];
    }
  }
  integrateExposure(
      renderer, scene, t_trigger_s, options, stats, [&](const PixelRect& r, const float* v) {
        for (int y = r.y0; y < r.y1; ++y) {
          const int row = 2 * (y & 1);
          const float* src = v + 3 * std::size_t(y - r.y0) * r.width();
          for (int x = r.x0; x < r.x1; ++x) {
            mosaic[std::size_t(y) * w + x] = src[3 * (x - r.x0) + cfa[std::size_t(row + (x & 1))]];
          }
        }
      });

  // Digital numbers, noise, tone curve, quantisation.
  const double full = fullScaleDn(options), black = blackLevelDn(options);
  const double range = full - black;
  const double exposure = exposureUs(cam, options);
  const double ratio = cam.exposure_us > 0 ? exposure / cam.exposure_us : 1.0;
  const auto scale = float(options.gain * ratio * range);
  const auto dn_per_e = float(options.gain * range / options.full_well_e);
  const auto read_var = float(options.read_noise_dn * options.read_noise_dn);
  const bool noisy = options.shot_noise || options.read_noise_dn > 0;
  const bool gamma = options.transfer == FrameTransfer::Gamma;
  const double inv_gamma = gamma ? 1.0 / options.gamma : 1.0;
  const auto black_f = float(black), full_f = float(full);
  const std::uint64_t key = splitmix64(seed ^ 0x6672616D65ull);
  std::vector<std::uint16_t> out(mosaic.size());
  for (std::size_t i = 0; i < mosaic.size(); ++i) {
    const float s = std::max(0.0f, mosaic[i]) * scale;  // signal above black, DN
    float v = s;
    if (noisy) {
      const float var = read_var + (options.shot_noise ? s * dn_per_e : 0.0f);
      v += std::sqrt(var) * approxNormal(splitmix64(key + i));
    }
    float dn = black_f + v;
    if (gamma) {
      dn = float(black + range * std::pow(std::clamp(double(v) / range, 0.0, 1.0), inv_gamma));
    }
    out[i] = std::uint16_t(std::clamp(dn, 0.0f, full_f) + 0.5f);  // round half up
  }
  return out;
}

std::vector<std::uint8_t> debayerBilinear(std::span<const std::uint16_t> raw, int width_px,
                                          int height_px, const std::string& bayer_pattern,
                                          int bit_depth, double black_level_dn) {
  if (width_px <= 0 || height_px <= 0 ||
      raw.size() != std::size_t(width_px) * std::size_t(height_px)) {
    throw Error(
        fmt::format("debayer: {} values for a {}x{} image", raw.size(), width_px, height_px));
  }
  if (bit_depth < 1 || bit_depth > 16) throw Error(fmt::format("debayer: bit depth {}", bit_depth));
  const std::array<int, 4> cfa = bayerChannels(bayer_pattern);
  const double full = std::ldexp(1.0, bit_depth) - 1.0;
  const double span = std::max(1.0, full - black_level_dn);
  const int w = width_px, h = height_px;
  std::vector<std::uint8_t> out(3 * raw.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      double sum[3] = {0, 0, 0};
      int count[3] = {0, 0, 0};
      const int own = cfa[std::size_t(2 * (y & 1) + (x & 1))];
      for (int dy = -1; dy <= 1; ++dy) {
        const int yy = y + dy;
        if (yy < 0 || yy >= h) continue;
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = x + dx;
          if (xx < 0 || xx >= w) continue;
          const int c = cfa[std::size_t(2 * (yy & 1) + (xx & 1))];
          if (c == own && (dx != 0 || dy != 0)) continue;  // the site's own value is exact
          sum[c] += raw[std::size_t(yy) * w + xx];
          ++count[c];
        }
      }
      for (int c = 0; c < 3; ++c) {
        const double v = count[c] > 0 ? sum[c] / count[c] : 0.0;
        const double b = std::clamp((v - black_level_dn) / span * 255.0, 0.0, 255.0);
        out[3 * (std::size_t(y) * w + x) + std::size_t(c)] = std::uint8_t(std::lround(b));
      }
    }
  }
  return out;
}

}  // namespace rallies::sim
