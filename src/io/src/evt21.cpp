#include "rallies/io/evt21.hpp"

#include <array>
#include <bit>
#include <cstring>

#include <fmt/format.h>

namespace rallies::io {

template <class Policy>
void Evt21Decoder<Policy>::decode(const std::byte* data, std::size_t n_words, std::uint64_t offset,
                                  EventChunk& out) {
  using namespace evt21;
  const std::size_t events_before = out.events.size();
  // A CD word carries up to 32 events; ball and edge data give a few (about 2.6 in bench_io).
  out.reserveEvents(4 * n_words);
  const std::size_t triggers_before = out.triggers.size();
  stats_.words += n_words;
  undo_.forget();
  for (std::size_t i = 0; i < n_words; ++i) {
    std::uint32_t first, second;
    std::memcpy(&first, data + i * kWordBytes, 4);
    std::memcpy(&second, data + i * kWordBytes + 4, 4);
    const std::uint64_t w =
        legacy_ ? (std::uint64_t{first} << 32) | second : (std::uint64_t{second} << 32) | first;
    const std::uint64_t type = w >> 60;
    const std::uint64_t at = offset + i * kWordBytes;
    switch (type) {
      case kCdOff:
      case kCdOn:
      case kExtTrigger: {
        auto mask = static_cast<std::uint32_t>(w & 0xFFFFFFFFu);
        const std::uint64_t n = type == kExtTrigger ? 1 : std::uint64_t(std::popcount(mask));
        if (!time_valid_) {
          (th_.started() ? stats_.invalid_events : stats_.before_first_time) += n;
          break;
        }
        const TimeUs t = base_ + ((th_.value() << 6) | TimeUs((w >> 54) & 0x3Fu));
        if constexpr (Policy::kValidate) {
          if (t < last_t_) {
            report(at, stats_.invalid_events, n, [&] {
              return backwards(type == kExtTrigger ? "trigger" : "event", t, last_t_);
            });
            break;
          }
          last_t_ = t;
        }
        if (type == kExtTrigger) {
          out.triggers.push_back({t, static_cast<std::int16_t>((w >> 32) & 1u),
                                  static_cast<std::int16_t>((w >> 40) & 0x1Fu)});
          break;
        }
        const int x = int((w >> 43) & 0x7FFu);
        const int y = int((w >> 32) & 0x7FFu);
        const auto p = static_cast<std::int16_t>(type);
        while (mask != 0) {
          const int xi = x + std::countr_zero(mask);
          mask &= mask - 1;
          if constexpr (Policy::kValidate) {
            if (!geometry_.contains(xi, y)) {
              report(at, stats_.invalid_events, 1, [&] { return offSensor(xi, y); });
              continue;
            }
          }
          out.events.push_back(
              {t, static_cast<std::uint16_t>(xi), static_cast<std::uint16_t>(y), p});
        }
        break;
      }
      case kTimeHigh:
        time_valid_ = stepTimeHigh28<Policy>(th_, undo_, (w >> 32) & 0x0FFFFFFFu, at, last_t_, out);
        break;
      case kOthers:
      case kContinued:
        ++stats_.ignored_words;
        break;
      default:
        if constexpr (Policy::kValidate) {
          report(at, stats_.invalid_words, 1, [&] {
            return fmt::format(
                "EVT 2.1: unknown word type 0x{:x} (word {}, read in the {} byte order; "
                "`rallies convert`, `detect`, `import` and `render` take --evt21-byte-order {} for "
                "the "
                "other)",
                type, hex(w, 16), legacy_ ? "legacy" : "normal", legacy_ ? "normal" : "legacy");
          });
        } else {
          ++stats_.ignored_words;
        }
    }
  }
  stats_.events += out.events.size() - events_before;
  stats_.triggers += out.triggers.size() - triggers_before;
}

namespace evt21 {

std::optional<bool> guessLegacyByteOrder(std::span<const std::byte> data) {
  const std::size_t n = data.size() / 8;
  std::array<std::size_t, 2> chained{0, 0};  // [normal, legacy]
  for (int legacy = 0; legacy < 2; ++legacy) {
    bool have = false;
    std::uint64_t prev = 0;
    for (std::size_t i = 0; i < n; ++i) {
      std::uint32_t first, second;
      std::memcpy(&first, data.data() + i * 8, 4);
      std::memcpy(&second, data.data() + i * 8 + 4, 4);
      const std::uint64_t w =
          legacy ? (std::uint64_t{first} << 32) | second : (std::uint64_t{second} << 32) | first;
      if ((w >> 60) != kTimeHigh) continue;
      const std::uint64_t th = (w >> 32) & 0x0FFFFFFFu;
      // Only steps forward count: a word misread from the other order may look like a
      // TIME_HIGH of a constant value (a pixel address), a real chain moves on.
      if (have && th > prev && th - prev <= 64) ++chained[std::size_t(legacy)];
      prev = th;
      have = true;
    }
  }
  // A clear majority of at least 8 links (half a millisecond of recording).
  if (chained[1] >= 2 * chained[0] + 8) return true;
  if (chained[0] >= 2 * chained[1] + 8) return false;
  return std::nullopt;
}

}  // namespace evt21

template class Evt21Decoder<Validated>;
template class Evt21Decoder<Trusted>;

}  // namespace rallies::io
