#include "rallies/sim/event_sensor.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

#include "rallies/core/config.hpp"
#include "rallies/core/error.hpp"

namespace rallies::sim {

namespace {

/// "No event yet": far enough in the past that no refractory period reaches it, far enough from
/// the type's limit that differences do not overflow.
constexpr TimeUs kNoEvent = std::numeric_limits<TimeUs>::min() / 4;
/// A filtered level this close to its input counts as settled (far below any threshold).
constexpr double kSettledLog = 1e-6;

struct Field {
  const char* key;
  double EventSensorConfig::*member;
  double lo, hi;
};

constexpr Field kFields[] = {
    {"contrast_on", &EventSensorConfig::contrast_on, 1e-3, 5.0},
    {"contrast_off", &EventSensorConfig::contrast_off, 1e-3, 5.0},
    {"threshold_mismatch", &EventSensorConfig::threshold_mismatch, 0.0, 1.0},
    {"min_contrast", &EventSensorConfig::min_contrast, 1e-4, 1.0},
    {"cutoff_hz", &EventSensorConfig::cutoff_hz, 0.0, 1e6},
    {"cutoff_full_intensity", &EventSensorConfig::cutoff_full_intensity, 0.0, 1e9},
    {"shot_noise_rate_hz", &EventSensorConfig::shot_noise_rate_hz, 0.0, 1e4},
    {"leak_rate_hz", &EventSensorConfig::leak_rate_hz, 0.0, 1e4},
    {"hot_pixel_fraction", &EventSensorConfig::hot_pixel_fraction, 0.0, 1.0},
    {"hot_pixel_rate_hz", &EventSensorConfig::hot_pixel_rate_hz, 0.0, 1e6},
    {"log_eps", &EventSensorConfig::log_eps, 1e-12, 1e6},
};
constexpr double kRefractoryMaxUs = 1e6;

std::string outOfRange(const char* key, double value, double lo, double hi) {
  std::ostringstream os;
  os << "event sensor: " << key << ": value " << value << " out of range [" << lo << ", " << hi
     << "]";
  return os.str();
}

/// Uniform in [0, 1) from 53 random bits (the same on every standard library).
double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

std::size_t uniformIndex(std::mt19937_64& rng, std::size_t n) {
  const auto i = static_cast<std::size_t>(uniform01(rng) * static_cast<double>(n));
  return std::min(i, n - 1);
}

std::mt19937_64 streamRng(std::uint64_t seed, std::uint32_t stream) {
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    stream};
  return std::mt19937_64(seq);
}

}  // namespace

void validate(const EventSensorConfig& config) {
  for (const Field& f : kFields) {
    const double v = config.*f.member;
    if (!(v >= f.lo && v <= f.hi)) throw Error(outOfRange(f.key, v, f.lo, f.hi));
  }
  const auto r = static_cast<double>(config.refractory_us);
  if (!(r >= 0.0 && r <= kRefractoryMaxUs)) {
    throw Error(outOfRange("refractory_us", r, 0.0, kRefractoryMaxUs));
  }
}

EventSensorConfig parseEventSensorConfig(const config::Node& node) {
  node.allowKeys({"contrast_on", "contrast_off", "threshold_mismatch", "min_contrast",
                  "refractory_us", "cutoff_hz", "cutoff_full_intensity", "shot_noise_rate_hz",
                  "leak_rate_hz", "hot_pixel_fraction", "hot_pixel_rate_hz", "log_eps"});
  EventSensorConfig c;
  for (const Field& f : kFields) {
    if (const auto n = node.get(f.key))
      c.*f.member = config::inRange(*n, n->asDouble(), f.lo, f.hi);
  }
  if (const auto n = node.get("refractory_us")) {
    c.refractory_us = static_cast<TimeUs>(config::inRange(*n, n->asInt(), 0.0, kRefractoryMaxUs));
  }
  return c;
}

EventSensorConfig parseEventSensorConfig(const std::string& yaml_text, const std::string& source) {
  return parseEventSensorConfig(config::Node::parse(yaml_text, source));
}

EventSensorRanges parseEventSensorRanges(const config::Node& node, EventSensorRanges base) {
  struct RangeField {
    const char* key;
    double EventSensorRanges::*lo_member;
    double EventSensorRanges::*hi_member;
    double lo, hi;  ///< allowed values
    bool log;       ///< drawn log-uniformly: both ends must be positive
  };
  using R = EventSensorRanges;
  static constexpr RangeField kRangeFields[] = {
      {"contrast", &R::contrast_lo, &R::contrast_hi, 1e-3, 5.0, false},
      {"contrast_ratio", &R::contrast_ratio_lo, &R::contrast_ratio_hi, 1e-3, 1e3, true},
      {"mismatch", &R::mismatch_lo, &R::mismatch_hi, 0.0, 1.0, false},
      {"cutoff_hz", &R::cutoff_lo_hz, &R::cutoff_hi_hz, 0.0, 1e6, false},
      {"shot_noise_hz", &R::shot_lo_hz, &R::shot_hi_hz, 0.0, 1e4, true},
      {"leak_hz", &R::leak_lo_hz, &R::leak_hi_hz, 0.0, 1e4, true},
      {"refractory_us", &R::refractory_lo_us, &R::refractory_hi_us, 0.0, kRefractoryMaxUs, true},
      {"hot_pixel_fraction", &R::hot_fraction_lo, &R::hot_fraction_hi, 0.0, 1.0, false},
      {"hot_pixel_rate_hz", &R::hot_rate_lo_hz, &R::hot_rate_hi_hz, 0.0, 1e6, true},
  };
  node.allowKeys({"contrast", "contrast_ratio", "mismatch", "cutoff_hz", "shot_noise_hz", "leak_hz",
                  "refractory_us", "hot_pixel_fraction", "hot_pixel_rate_hz"});
  for (const RangeField& f : kRangeFields) {
    const auto n = node.get(f.key);
    if (!n) continue;
    const std::vector<double> v = n->asDoubles(2);
    for (const double x : v) config::inRange(*n, x, f.lo, f.hi);
    if (v[0] > v[1]) {
      std::ostringstream os;
      os << "low end " << v[0] << " is above the high end " << v[1];
      n->fail(os.str());
    }
    if (f.log && !(v[0] > 0.0)) n->fail("drawn log-uniformly: both ends must be positive");
    base.*f.lo_member = v[0];
    base.*f.hi_member = v[1];
  }
  // The OFF threshold is drawn as the ON one times the ratio: every pair must be a valid sensor.
  const double off_lo = base.contrast_lo * base.contrast_ratio_lo;
  const double off_hi = base.contrast_hi * base.contrast_ratio_hi;
  if (off_lo < 1e-3 || off_hi > 5.0) {
    std::ostringstream os;
    os << "contrast [" << base.contrast_lo << ", " << base.contrast_hi << "] times contrast_ratio ["
       << base.contrast_ratio_lo << ", " << base.contrast_ratio_hi << "] draws OFF thresholds from "
       << off_lo << " to " << off_hi << ", outside the pixel model's [0.001, 5]";
    (node.get("contrast_ratio") ? node["contrast_ratio"]
     : node.get("contrast")     ? node["contrast"]
                                : node)
        .fail(os.str());
  }
  return base;
}

EventSensorRanges parseEventSensorRanges(const std::string& yaml_text, const std::string& source,
                                         EventSensorRanges base) {
  return parseEventSensorRanges(config::Node::parse(yaml_text, source), base);
}

EventSensorConfig randomise(const EventSensorConfig& base, std::mt19937_64& rng,
                            const EventSensorRanges& r) {
  const auto uni = [&](double lo, double hi, const char* what) {
    if (!(lo <= hi)) throw std::invalid_argument(std::string("randomise: empty range for ") + what);
    return lo + (hi - lo) * uniform01(rng);
  };
  const auto logUni = [&](double lo, double hi, const char* what) {
    if (!(lo > 0.0)) {
      throw std::invalid_argument(std::string("randomise: log range must be positive for ") + what);
    }
    return std::exp(uni(std::log(lo), std::log(hi), what));
  };
  EventSensorConfig c = base;
  c.contrast_on = uni(r.contrast_lo, r.contrast_hi, "contrast");
  c.contrast_off = c.contrast_on * logUni(r.contrast_ratio_lo, r.contrast_ratio_hi, "ratio");
  c.threshold_mismatch = uni(r.mismatch_lo, r.mismatch_hi, "mismatch");
  c.cutoff_hz = uni(r.cutoff_lo_hz, r.cutoff_hi_hz, "cutoff");
  c.shot_noise_rate_hz = logUni(r.shot_lo_hz, r.shot_hi_hz, "shot noise");
  c.leak_rate_hz = logUni(r.leak_lo_hz, r.leak_hi_hz, "leak");
  c.refractory_us =
      std::llround(logUni(r.refractory_lo_us, r.refractory_hi_us, "refractory period"));
  c.hot_pixel_fraction = uni(r.hot_fraction_lo, r.hot_fraction_hi, "hot-pixel fraction");
  c.hot_pixel_rate_hz = logUni(r.hot_rate_lo_hz, r.hot_rate_hi_hz, "hot-pixel rate");
  validate(c);
  return c;
}

EventSensor::EventSensor(int width_px, int height_px, const EventSensorConfig& config,
                         std::uint64_t seed)
    : width_(width_px), height_(height_px), config_(config), noise_rng_(streamRng(seed, 2)) {
  validate(config_);
  if (width_px <= 0 || height_px <= 0 || width_px > 65535 || height_px > 65535) {
    throw std::invalid_argument("EventSensor: size must be 1..65535 pixels each way");
  }
  const std::size_t n = static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
  in_lin_.assign(n, 0.0f);
  in_log_.assign(n, 0.0f);
  filt_.assign(n, 0.0);
  t_update_.assign(n, 0);
  ref_.assign(n, 0.0f);
  t_event_.assign(n, kNoEvent);
  thr_on_.assign(n, static_cast<float>(std::max(config_.min_contrast, config_.contrast_on)));
  thr_off_.assign(n, static_cast<float>(std::max(config_.min_contrast, config_.contrast_off)));
  hot_flag_.assign(n, 0);

  std::mt19937_64 setup = streamRng(seed, 1);
  if (config_.threshold_mismatch > 0.0) {
    std::normal_distribution<double> z(0.0, config_.threshold_mismatch);
    for (std::size_t i = 0; i < n; ++i) {
      thr_on_[i] =
          static_cast<float>(std::max(config_.min_contrast, config_.contrast_on + z(setup)));
      thr_off_[i] =
          static_cast<float>(std::max(config_.min_contrast, config_.contrast_off + z(setup)));
    }
  }
  const auto n_hot =
      static_cast<std::size_t>(std::llround(config_.hot_pixel_fraction * static_cast<double>(n)));
  if (n_hot * 2 > n) {
    // Many hot pixels: partial Fisher-Yates over all indices.
    std::vector<std::uint32_t> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = static_cast<std::uint32_t>(i);
    for (std::size_t k = 0; k < n_hot; ++k) {
      std::swap(all[k], all[k + uniformIndex(setup, n - k)]);
    }
    hot_pixels_.assign(all.begin(), all.begin() + static_cast<std::ptrdiff_t>(n_hot));
  } else {
    hot_pixels_.reserve(n_hot);
    while (hot_pixels_.size() < n_hot) {
      const std::size_t i = uniformIndex(setup, n);
      if (hot_flag_[i] == 0) {
        hot_flag_[i] = 1;
        hot_pixels_.push_back(static_cast<std::uint32_t>(i));
      }
    }
  }
  for (const std::uint32_t i : hot_pixels_) hot_flag_[i] = 1;

  if (config_.cutoff_hz > 0.0) tau_us_ = 1e6 / (2.0 * kPi * config_.cutoff_hz);
  pending_.reserve(1 << 16);
}

void EventSensor::reset(const float* linear_intensity, TimeUs t_us) {
  const std::size_t n = in_lin_.size();
  for (std::size_t i = 0; i < n; ++i) {
    const float v = linear_intensity[i];
    const double lin = v > 0.0f ? static_cast<double>(v) : 0.0;
    const auto l = static_cast<float>(std::log(config_.log_eps + lin));
    in_lin_[i] = v;
    in_log_[i] = l;
    filt_[i] = static_cast<double>(l);
    ref_[i] = l;
    t_update_[i] = t_us;
    t_event_[i] = kNoEvent;
  }
  initialised_ = true;
}

void EventSensor::update(int x0, int y0, int w, int h, const float* linear_intensity, TimeUs t_us,
                         int row_stride) {
  if (!initialised_) throw std::logic_error("EventSensor::update before reset");
  if (x0 < 0 || y0 < 0 || w < 0 || h < 0 || x0 + w > width_ || y0 + h > height_) {
    throw std::invalid_argument("EventSensor::update: region outside the sensor");
  }
  if (row_stride == 0) row_stride = w;
  if (row_stride < w) throw std::invalid_argument("EventSensor::update: row_stride < w");
  for (int r = 0; r < h; ++r) {
    const float* row = linear_intensity + static_cast<std::ptrdiff_t>(r) * row_stride;
    const std::size_t base = index(x0, y0 + r);
    for (int c = 0; c < w; ++c) {
      const std::size_t i = base + static_cast<std::size_t>(c);
      if (t_us < t_update_[i]) {
        throw std::invalid_argument("EventSensor::update: time before the pixel's last update");
      }
      const float v = row[c];
      // Unchanged input on a settled pixel: nothing can happen but time passing.
      if (v == in_lin_[i] && filt_[i] == static_cast<double>(in_log_[i])) {
        t_update_[i] = t_us;
        continue;
      }
      updatePixel(i, x0 + c, y0 + r, v, t_us);
    }
  }
}

void EventSensor::updatePixel(std::size_t i, int x, int y, float intensity, TimeUs t_us) {
  const TimeUs t0 = t_update_[i];
  const auto dt = static_cast<double>(t_us - t0);
  const double eps = config_.log_eps;
  const double u0 = in_log_[i];
  // The input level is kept in float precision (as stored), so that a settled pixel's filtered
  // level equals it exactly.
  const double u1 = intensity == in_lin_[i]
                        ? u0
                        : static_cast<double>(static_cast<float>(std::log(
                              eps + (intensity > 0.0f ? static_cast<double>(intensity) : 0.0))));
  const double y0 = filt_[i];
  double y1 = u1;
  if (tau_us_ > 0.0) {
    if (dt <= 0.0) {
      y1 = y0;  // an instantaneous step: the filter has had no time to move
    } else {
      double tau = tau_us_;
      if (config_.cutoff_full_intensity > 0.0) {
        const double prev = in_lin_[i] > 0.0f ? static_cast<double>(in_lin_[i]) : 0.0;
        const double now = intensity > 0.0f ? static_cast<double>(intensity) : 0.0;
        const double scale =
            std::min(1.0, (0.5 * (prev + now) + eps) / config_.cutoff_full_intensity);
        tau /= scale;
      }
      if (dt != cache_dt_us_ || tau != cache_tau_us_) {
        const double xr = dt / tau;
        cache_dt_us_ = dt;
        cache_tau_us_ = tau;
        cache_a_ = std::exp(-xr);
        cache_g_ = xr > 1e-12 ? -std::expm1(-xr) / xr : 1.0;
      }
      // Exact solution of tau y' = u - y for u linear from u0 to u1 over dt.
      y1 = u1 - (u1 - u0) * cache_g_ + (y0 - u0) * cache_a_;
      if (std::abs(y1 - u1) < kSettledLog) y1 = u1;
    }
  }
  in_lin_[i] = intensity;
  in_log_[i] = static_cast<float>(u1);
  filt_[i] = y1;
  t_update_[i] = t_us;

  double ref = ref_[i];
  const double c_on = thr_on_[i];
  const double c_off = thr_off_[i];
  const double span = y1 - y0;
  const auto emit = [&](double level, std::int16_t p) {
    double frac = span != 0.0 ? (level - y0) / span : 1.0;
    frac = std::clamp(frac, 0.0, 1.0);
    const TimeUs te = t0 + static_cast<TimeUs>(frac * dt + 0.5);  // rounded, frac * dt >= 0
    if (te - t_event_[i] >= config_.refractory_us) {
      pending_.push_back(
          Event{te, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y), p});
      t_event_[i] = te;
      ++(p != 0 ? stats_.signal_on : stats_.signal_off);
    } else {
      ++stats_.dropped_refractory;
    }
  };
  if (y1 - ref >= c_on) {
    do {
      ref += c_on;
      emit(ref, 1);
    } while (y1 - ref >= c_on);
  } else if (ref - y1 >= c_off) {
    do {
      ref -= c_off;
      emit(ref, 0);
    } while (ref - y1 >= c_off);
  }
  ref_[i] = static_cast<float>(ref);
}

void EventSensor::pushNoise(std::uint32_t pixel, TimeUs t_us, std::int16_t p) {
  const auto w = static_cast<std::uint32_t>(width_);
  pending_.push_back(
      Event{t_us, static_cast<std::uint16_t>(pixel % w), static_cast<std::uint16_t>(pixel / w), p});
}

void EventSensor::addNoise(TimeUs t0_us, TimeUs t1_us) {
  if (t1_us < t0_us) throw std::invalid_argument("EventSensor::addNoise: t1 before t0");
  if (t1_us == t0_us) return;
  const TimeUs span_us = t1_us - t0_us;
  const double dt_s = static_cast<double>(span_us) * 1e-6;
  const std::size_t n_pix = in_lin_.size();
  const auto count = [&](double mean) -> std::uint64_t {
    if (!(mean > 0.0)) return 0;
    std::poisson_distribution<std::int64_t> d(mean);
    return static_cast<std::uint64_t>(d(noise_rng_));
  };
  const auto time = [&] {
    const auto dt = static_cast<TimeUs>(uniform01(noise_rng_) * static_cast<double>(span_us));
    return t0_us + std::min(dt, span_us - 1);
  };
  const auto polarity = [&] { return static_cast<std::int16_t>(noise_rng_() >> 63); };

  const std::uint64_t n_shot =
      count(config_.shot_noise_rate_hz * static_cast<double>(n_pix) * dt_s);
  for (std::uint64_t k = 0; k < n_shot; ++k) {
    const auto px = static_cast<std::uint32_t>(uniformIndex(noise_rng_, n_pix));
    const TimeUs t = time();
    pushNoise(px, t, polarity());
  }
  const std::uint64_t n_leak = count(config_.leak_rate_hz * static_cast<double>(n_pix) * dt_s);
  for (std::uint64_t k = 0; k < n_leak; ++k) {
    const auto px = static_cast<std::uint32_t>(uniformIndex(noise_rng_, n_pix));
    pushNoise(px, time(), 1);
  }
  std::uint64_t n_hot = 0;
  if (!hot_pixels_.empty()) {
    n_hot = count(config_.hot_pixel_rate_hz * static_cast<double>(hot_pixels_.size()) * dt_s);
    for (std::uint64_t k = 0; k < n_hot; ++k) {
      const std::uint32_t px = hot_pixels_[uniformIndex(noise_rng_, hot_pixels_.size())];
      const TimeUs t = time();
      pushNoise(px, t, polarity());
    }
  }
  stats_.noise_shot += n_shot;
  stats_.noise_leak += n_leak;
  stats_.noise_hot += n_hot;
}

void EventSensor::drain(TimeUs up_to_us, std::vector<Event>& out) {
  const auto mid = std::partition(pending_.begin(), pending_.end(),
                                  [up_to_us](const Event& e) { return e.t_us < up_to_us; });
  std::sort(pending_.begin(), mid, [](const Event& a, const Event& b) {
    if (a.t_us != b.t_us) return a.t_us < b.t_us;
    if (a.y != b.y) return a.y < b.y;
    if (a.x != b.x) return a.x < b.x;
    return a.p < b.p;
  });
  out.insert(out.end(), pending_.begin(), mid);
  pending_.erase(pending_.begin(), mid);
}

}  // namespace rallies::sim
