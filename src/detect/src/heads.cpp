#include "rallies/detect/heads.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "rallies/core/error.hpp"

namespace rallies::detect {
namespace {

float sigmoid(float t) {
  return 1.0F / (1.0F + std::exp(-t));
}
float logit(float p) {
  return std::log(p / (1.0F - p));
}

void checkSize(int width, int height, const HeadLayout& layout) {
  const int m = layout.multiple();
  if (width <= 0 || height <= 0 || width % m != 0 || height % m != 0)
    throw Error("detector input " + std::to_string(width) + " x " + std::to_string(height) +
                " px: width and height must be positive multiples of " + std::to_string(m));
}

}  // namespace

std::array<HeadTargets, kHeads> encodeTargets(std::span<const BallTarget> balls, int width,
                                              int height, const HeadLayout& layout) {
  checkSize(width, height, layout);
  std::array<HeadTargets, kHeads> out;
  for (int h = 0; h < kHeads; ++h) {
    HeadTargets& t = out[h];
    t.rows = height / layout.strides[h];
    t.cols = width / layout.strides[h];
    const std::size_t n = std::size_t(kAnchorsPerHead) * t.rows * t.cols;
    for (auto* v : {&t.objectness, &t.positive, &t.velocity_mask, &t.offset_x, &t.offset_y,
                    &t.log_radius, &t.velocity_x, &t.velocity_y})
      v->assign(n, 0.0F);
  }
  for (const BallTarget& b : balls) {
    if (!(b.r_px > 0) || b.x_px < -0.5 || b.y_px < -0.5 || b.x_px >= width - 0.5 ||
        b.y_px >= height - 0.5)
      continue;
    // Anchors within the ratio, or the best one.
    std::vector<std::pair<int, int>> chosen;
    double best_ratio = 1e300;
    std::pair<int, int> best{0, 0};
    for (int h = 0; h < kHeads; ++h)
      for (int a = 0; a < kAnchorsPerHead; ++a) {
        const double ra = layout.radii_px[h][a];
        const double ratio = std::max(b.r_px / ra, ra / b.r_px);
        if (ratio < layout.anchor_ratio_max) chosen.emplace_back(h, a);
        if (ratio < best_ratio) {
          best_ratio = ratio;
          best = {h, a};
        }
      }
    if (chosen.empty()) chosen.push_back(best);
    for (const auto& [h, a] : chosen) {
      HeadTargets& t = out[h];
      const double s = layout.strides[h];
      // Pixel centres are at integer coordinates: pixel i covers [i - 0.5, i + 0.5).
      const double gx = (b.x_px + 0.5) / s, gy = (b.y_px + 0.5) / s;
      const int cx = std::clamp(int(std::floor(gx)), 0, t.cols - 1);
      const int cy = std::clamp(int(std::floor(gy)), 0, t.rows - 1);
      const double fx = gx - cx, fy = gy - cy;
      const int nx = fx < 0.5 ? cx - 1 : cx + 1;
      const int ny = fy < 0.5 ? cy - 1 : cy + 1;
      const std::array<std::pair<int, int>, 3> cells{{{cx, cy}, {nx, cy}, {cx, ny}}};
      for (const auto& [x, y] : cells) {
        if (x < 0 || y < 0 || x >= t.cols || y >= t.rows) continue;
        const double ox = gx - x, oy = gy - y;
        if (ox <= -0.5 || ox >= 1.5 || oy <= -0.5 || oy >= 1.5) continue;
        const std::size_t i = (std::size_t(a) * t.rows + y) * t.cols + x;
        t.objectness[i] = 1.0F;
        t.positive[i] = 1.0F;
        t.offset_x[i] = float(ox);
        t.offset_y[i] = float(oy);
        t.log_radius[i] = float(std::log(b.r_px / layout.radii_px[h][a]));
        if (b.has_velocity) {
          t.velocity_mask[i] = 1.0F;
          t.velocity_x[i] = float(b.vx_px_per_ms / layout.velocity_scale_px_per_ms);
          t.velocity_y[i] = float(b.vy_px_per_ms / layout.velocity_scale_px_per_ms);
        }
      }
    }
  }
  return out;
}

std::vector<Detection> decodeHeads(const std::array<std::span<const float>, kHeads>& heads,
                                   int width, int height, const HeadLayout& layout,
                                   double threshold, double x0_px, double y0_px, TimeUs t_us) {
  checkSize(width, height, layout);
  std::vector<Detection> out;
  const float t_obj = logit(float(std::clamp(threshold, 1e-6, 1.0 - 1e-6)));
  for (int h = 0; h < kHeads; ++h) {
    const int s = layout.strides[h];
    const int rows = height / s, cols = width / s;
    const std::size_t plane = std::size_t(rows) * cols;
    if (heads[h].size() != plane * kAnchorsPerHead * kOutputsPerAnchor)
      throw Error("detector head " + std::to_string(h) + ": " + std::to_string(heads[h].size()) +
                  " values, expected " +
                  std::to_string(plane * kAnchorsPerHead * kOutputsPerAnchor));
    for (int a = 0; a < kAnchorsPerHead; ++a) {
      const float* base = heads[h].data() + std::size_t(a) * kOutputsPerAnchor * plane;
      for (std::size_t i = 0; i < plane; ++i) {
        if (base[5 * plane + i] < t_obj) continue;
        const int y = int(i / cols), x = int(i % cols);
        Detection d;
        d.t_us = t_us;
        d.x_px = (x + 2.0 * sigmoid(base[i]) - 0.5) * s - 0.5 + x0_px;
        d.y_px = (y + 2.0 * sigmoid(base[plane + i]) - 0.5) * s - 0.5 + y0_px;
        d.r_px =
            layout.radii_px[h][a] * std::exp(std::clamp(double(base[2 * plane + i]), -3.0, 3.0));
        d.vx_px_per_ms = base[3 * plane + i] * layout.velocity_scale_px_per_ms;
        d.vy_px_per_ms = base[4 * plane + i] * layout.velocity_scale_px_per_ms;
        d.confidence = sigmoid(base[5 * plane + i]);
        out.push_back(d);
      }
    }
  }
  return out;
}

std::array<std::vector<float>, kHeads> rawFromTargets(const std::array<HeadTargets, kHeads>& t,
                                                      float logit_value) {
  std::array<std::vector<float>, kHeads> out;
  for (int h = 0; h < kHeads; ++h) {
    const std::size_t plane = std::size_t(t[h].rows) * t[h].cols;
    out[h].assign(plane * kAnchorsPerHead * kOutputsPerAnchor, 0.0F);
    for (int a = 0; a < kAnchorsPerHead; ++a) {
      float* base = out[h].data() + std::size_t(a) * kOutputsPerAnchor * plane;
      for (std::size_t i = 0; i < plane; ++i) {
        const std::size_t k = std::size_t(a) * plane + i;
        const bool pos = t[h].positive[k] > 0;
        base[5 * plane + i] = pos ? logit_value : -logit_value;
        if (!pos) continue;
        base[i] = logit((t[h].offset_x[k] + 0.5F) / 2.0F);
        base[plane + i] = logit((t[h].offset_y[k] + 0.5F) / 2.0F);
        base[2 * plane + i] = t[h].log_radius[k];
        base[3 * plane + i] = t[h].velocity_x[k];
        base[4 * plane + i] = t[h].velocity_y[k];
      }
    }
  }
  return out;
}

std::vector<Detection> averageFlipVariants(std::vector<Detection> plain,
                                           std::span<const std::vector<Detection>> variants,
                                           double nms_iou) {
  for (auto& d : plain) {
    Detection sum = d;
    int k = 1;
    for (const auto& variant : variants) {
      const Detection* best = nullptr;
      double bd = std::max(2.0, d.r_px);
      for (const auto& e : variant) {
        const double dd = std::hypot(e.x_px - d.x_px, e.y_px - d.y_px);
        if (dd < bd) {
          bd = dd;
          best = &e;
        }
      }
      if (!best) continue;
      sum.x_px += best->x_px;
      sum.y_px += best->y_px;
      sum.r_px += best->r_px;
      sum.vx_px_per_ms += best->vx_px_per_ms;
      sum.vy_px_per_ms += best->vy_px_per_ms;
      sum.confidence += best->confidence;
      ++k;
    }
    d.x_px = sum.x_px / k;
    d.y_px = sum.y_px / k;
    d.r_px = sum.r_px / k;
    d.vx_px_per_ms = sum.vx_px_per_ms / k;
    d.vy_px_per_ms = sum.vy_px_per_ms / k;
    d.confidence = sum.confidence / k;
  }
  // The averages change the confidences' order and may bring two answers together.
  return suppressCircles(std::move(plain), nms_iou);
}

}  // namespace rallies::detect
