#include "rallies/repr/surface.hpp"

#include <bit>
#include <cmath>
#include <limits>
#include <string>

#include "rallies/core/error.hpp"

namespace rallies::repr {

float decayValue(double age_us, const SurfaceConfig& c) {
  if (age_us < 0) return 0.0f;
  if (c.decay == Decay::Linear) return float(std::max(0.0, 1.0 - age_us / c.tau_us));
  return float(std::exp(-age_us / c.tau_us));
}

std::uint16_t toHalf(float f) {
  const std::uint32_t x = std::bit_cast<std::uint32_t>(f);
  const std::uint32_t sign = (x >> 16) & 0x8000u;
  const std::uint32_t exp = (x >> 23) & 0xffu;
  std::uint32_t man = x & 0x7fffffu;
  if (exp == 0xff) return std::uint16_t(sign | 0x7c00u | (man ? 0x200u : 0));  // inf, nan
  const int e = int(exp) - 127 + 15;
  if (e >= 31) return std::uint16_t(sign | 0x7c00u);  // overflow: inf
  if (e <= 0) {
    // Subnormal half (or zero).
    if (e < -10) return std::uint16_t(sign);
    man |= 0x800000u;
    const int shift = 14 - e;
    std::uint32_t h = man >> shift;
    const std::uint32_t rest = man & ((1u << shift) - 1);
    const std::uint32_t half = 1u << (shift - 1);
    if (rest > half || (rest == half && (h & 1))) ++h;
    return std::uint16_t(sign | h);
  }
  std::uint32_t h = (std::uint32_t(e) << 10) | (man >> 13);
  const std::uint32_t rest = man & 0x1fffu;
  if (rest > 0x1000u || (rest == 0x1000u && (h & 1))) ++h;  // may carry into the exponent: fine
  return std::uint16_t(sign | h);
}

float fromHalf(std::uint16_t h) {
  const std::uint32_t sign = std::uint32_t(h & 0x8000u) << 16;
  const std::uint32_t exp = (h >> 10) & 0x1fu;
  const std::uint32_t man = h & 0x3ffu;
  if (exp == 0) {
    const float v = std::ldexp(float(man), -24);
    return sign ? -v : v;
  }
  if (exp == 31) return std::bit_cast<float>(sign | 0x7f800000u | (man << 13));
  return std::bit_cast<float>(sign | ((exp - 15 + 127) << 23) | (man << 13));
}

SurfaceBuilder::SurfaceBuilder(SurfaceConfig c, bool fp16) : config_(c), fp16_(fp16) {
  if (c.width_px <= 0 || c.height_px <= 0) throw Error("surface: the size must be positive");
  if (!(c.tau_us > 0)) throw Error("surface: tau must be positive");
  const std::size_t n = 2 * std::size_t(c.width_px) * std::size_t(c.height_px);
  if (fp16) {
    f16_.assign(n, 0);
  } else {
    f32_.assign(n, 0.0f);
  }
}

void SurfaceBuilder::build(std::span<const Event> events, TimeUs t_ref) {
  // Clear what the previous window set.
  if (fp16_) {
    for (std::uint32_t i : touched_) f16_[i] = 0;
  } else {
    for (std::uint32_t i : touched_) f32_[i] = 0.0f;
  }
  touched_.clear();
  const auto W = std::size_t(config_.width_px);
  const auto plane = W * std::size_t(config_.height_px);
  const bool linear = config_.decay == Decay::Linear;
  const double tau = config_.tau_us;
  const double inv_tau = 1.0 / tau;
  // Events come in time order, so each one's value replaces the pixel's: the last write is the
  // latest timestamp's. A pixel is new to this window when it still holds 0 (every value written
  // is positive).
  for (const Event& e : events) {
    if (e.x >= config_.width_px || e.y >= config_.height_px)
      throw Error("surface: event at (" + std::to_string(e.x) + ", " + std::to_string(e.y) +
                  ") outside the " + std::to_string(config_.width_px) + "x" +
                  std::to_string(config_.height_px) + " sensor");
    const double age = double(t_ref - e.t_us);
    if (age < 0 || (linear && age >= tau)) continue;
    const std::size_t i = (e.p > 0 ? plane : 0) + std::size_t(e.y) * W + e.x;
    const float v = linear ? float(1.0 - age * inv_tau) : float(std::exp(-age * inv_tau));
    if (fp16_) {
      if (f16_[i] == 0) touched_.push_back(std::uint32_t(i));
      f16_[i] = std::max<std::uint16_t>(toHalf(v), 1);
    } else {
      if (f32_[i] == 0.0f) touched_.push_back(std::uint32_t(i));
      f32_[i] = v;
    }
  }
}

float SurfaceBuilder::at(int channel, int x, int y) const {
  const std::size_t i =
      std::size_t(channel) * std::size_t(config_.width_px) * std::size_t(config_.height_px) +
      std::size_t(y) * std::size_t(config_.width_px) + std::size_t(x);
  return fp16_ ? fromHalf(f16_[i]) : f32_[i];
}

std::vector<float> surfaceCrop(std::span<const Event> events, TimeUs t_ref, const SurfaceConfig& c,
                               int x0, int y0, int width, int height, int factor) {
  if (width <= 0 || height <= 0 || factor < 1) throw Error("surface crop: bad size or factor");
  const std::size_t plane = std::size_t(width) * std::size_t(height);
  std::vector<TimeUs> latest(2 * plane, std::numeric_limits<TimeUs>::min());
  const bool linear = c.decay == Decay::Linear;
  for (const Event& e : events) {
    const int cx = int(e.x) - x0;
    const int cy = int(e.y) - y0;
    if (cx < 0 || cy < 0) continue;
    const int ox = cx / factor;
    const int oy = cy / factor;
    if (ox >= width || oy >= height) continue;
    const TimeUs age = t_ref - e.t_us;
    if (age < 0 || (linear && double(age) >= c.tau_us)) continue;
    const std::size_t i = (e.p > 0 ? plane : 0) + std::size_t(oy) * std::size_t(width) + ox;
    if (e.t_us > latest[i]) latest[i] = e.t_us;
  }
  std::vector<float> out(2 * plane, 0.0f);
  for (std::size_t i = 0; i < out.size(); ++i)
    if (latest[i] != std::numeric_limits<TimeUs>::min())
      out[i] = decayValue(double(t_ref - latest[i]), c);
  return out;
}

std::vector<std::uint8_t> occupancy(std::span<const Event> events, TimeUs t_ref, TimeUs tau, int x0,
                                    int y0, int width, int height) {
  if (width <= 0 || height <= 0 || tau <= 0) throw Error("occupancy: bad size or tau");
  std::vector<std::uint8_t> out(std::size_t(width) * std::size_t(height), 0);
  for (const Event& e : events) {
    if (e.t_us > t_ref || e.t_us <= t_ref - tau) continue;
    const int cx = int(e.x) - x0;
    const int cy = int(e.y) - y0;
    if (cx < 0 || cy < 0 || cx >= width || cy >= height) continue;
    out[std::size_t(cy) * std::size_t(width) + std::size_t(cx)] = 1;
  }
  return out;
}

}  // namespace rallies::repr
