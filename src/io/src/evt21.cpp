#include "rallies/io/evt21.hpp"

#include <bit>
#include <cstring>

#include <fmt/format.h>

namespace rallies::io {

template <class Policy>
void Evt21Decoder<Policy>::decode(const std::byte* data, std::size_t n_words, std::uint64_t offset,
                                  EventChunk& out) {
  using namespace evt21;
  const std::size_t events_before = out.events.size();
  const std::size_t triggers_before = out.triggers.size();
  stats_.words += n_words;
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
        time_valid_ = stepTimeHigh28<Policy>(th_, (w >> 32) & 0x0FFFFFFFu, at);
        break;
      case kOthers:
      case kContinued:
        ++stats_.ignored_words;
        break;
      default:
        if constexpr (Policy::kValidate) {
          report(at, stats_.invalid_words, 1, [&] {
            return fmt::format("EVT 2.1: unknown word type 0x{:x} (word {}{})", type, hex(w, 16),
                               legacy_ ? ", legacy byte order" : "");
          });
        } else {
          ++stats_.ignored_words;
        }
    }
  }
  stats_.events += out.events.size() - events_before;
  stats_.triggers += out.triggers.size() - triggers_before;
}

template class Evt21Decoder<Validated>;
template class Evt21Decoder<Trusted>;

}  // namespace rallies::io
