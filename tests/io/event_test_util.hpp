#pragma once
// Helpers of the event-file tests: a temporary folder, files built from hand-made words,
// random event streams and error capture.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/core/event.hpp"
#include "rallies/io/event_decoding.hpp"
#include "rallies/test_support/error_of.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::io::test {

namespace fs = std::filesystem;

inline const SensorGeometry kEvk4{1280, 720};
inline const std::string kEvt3Header = "% evt 3.0\n% format EVT3;height=720;width=1280\n% end\n";

/// A fresh folder per test, removed afterwards.
class EventFiles : public ::testing::Test {
 protected:
  fs::path path(const std::string& name) const { return dir_ / name; }

  fs::path writeFile(const std::string& name, const std::string& bytes) const {
    const fs::path p = path(name);
    std::ofstream(p, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    return p;
  }

  test_support::TempDir tmp_{"io"};
  fs::path dir_ = tmp_.path();
};

/// Little-endian bytes of words.
template <class Word>
std::string bytesOf(const std::vector<Word>& words) {
  std::string out(words.size() * sizeof(Word), '\0');
  if (!words.empty()) std::memcpy(out.data(), words.data(), out.size());
  return out;
}

/// Runs a decoder over `bytes` (whole words), `step` words per call, then finishes it.
template <class Decoder>
EventChunk decodeAll(Decoder& d, const std::string& bytes, std::size_t step = 0) {
  EventChunk out;
  const std::size_t w = Decoder::kWordBytes;
  const std::size_t n = bytes.size() / w;
  if (step == 0) step = std::max<std::size_t>(1, n);
  const auto* data = reinterpret_cast<const std::byte*>(bytes.data());
  for (std::size_t i = 0; i < n; i += step) {
    d.decode(data + i * w, std::min(step, n - i), i * w, out);
  }
  d.finish(bytes.size() - n * w, n * w, w);
  return out;
}

using test_support::errorOf;

/// A time-sorted random stream on `g`: isolated events, and dense runs (one row, one time, one
/// polarity, increasing x) that an EVT 3.0 writer turns into vectors. Starts at `t0`, spans
/// about `duration_us`.
inline std::vector<Event> randomEvents(std::size_t n, TimeUs t0, TimeUs duration_us,
                                       SensorGeometry g, std::uint32_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Event> ev;
  ev.reserve(n + 64);
  TimeUs t = t0;
  const double mean_step = double(duration_us) / double(std::max<std::size_t>(1, n));
  std::exponential_distribution<double> step(1.0 / std::max(1e-3, mean_step * 8));
  while (ev.size() < n) {
    t += TimeUs(step(rng));
    const int kind = int(rng() % 4);
    const auto y = std::uint16_t(rng() % std::uint64_t(g.height_px));
    const auto p = std::int16_t(rng() % 2);
    if (kind == 0) {
      // A dense run: up to 40 pixels, some missing.
      const int x0 = int(rng() % std::uint64_t(g.width_px));
      const int len = 1 + int(rng() % 40);
      for (int i = 0; i < len && x0 + i < g.width_px; ++i) {
        if (rng() % 5 != 0) ev.push_back({t, std::uint16_t(x0 + i), y, p});
      }
    } else {
      const int k = 1 + int(rng() % 6);
      for (int i = 0; i < k; ++i) {
        ev.push_back({t, std::uint16_t(rng() % std::uint64_t(g.width_px)),
                      std::uint16_t(rng() % std::uint64_t(g.height_px)), std::int16_t(rng() % 2)});
      }
    }
  }
  return ev;
}

/// Rising and falling trigger edges every `period_us` over [t0, t1).
inline std::vector<TriggerEvent> triggerEdges(TimeUs t0, TimeUs t1, TimeUs period_us,
                                              std::int16_t id) {
  std::vector<TriggerEvent> out;
  for (TimeUs t = t0; t < t1; t += period_us) {
    out.push_back({t, 1, id});
    out.push_back({t + period_us / 2, 0, id});
  }
  return out;
}

}  // namespace rallies::io::test
