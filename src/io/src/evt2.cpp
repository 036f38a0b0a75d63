#include "rallies/io/evt2.hpp"

#include <cstring>

#include <fmt/format.h>

namespace rallies::io {

template <class Policy>
void Evt2Decoder<Policy>::decode(const std::byte* data, std::size_t n_words, std::uint64_t offset,
                                 EventChunk& out) {
  using namespace evt2;
  const std::size_t events_before = out.events.size();
  out.reserveEvents(n_words);  // at most one event per word
  const std::size_t triggers_before = out.triggers.size();
  stats_.words += n_words;
  undo_.forget();
  for (std::size_t i = 0; i < n_words; ++i) {
    std::uint32_t w;
    std::memcpy(&w, data + i * kWordBytes, sizeof w);
    const std::uint32_t type = w >> 28;
    const std::uint64_t at = offset + i * kWordBytes;
    switch (type) {
      case kCdOff:
      case kCdOn:
      case kExtTrigger: {
        if (!time_valid_) {
          // Before the first TIME_HIGH, or after one that went backwards (already reported).
          ++(th_.started() ? stats_.invalid_events : stats_.before_first_time);
          break;
        }
        const TimeUs t = base_ + ((th_.value() << 6) | TimeUs((w >> 22) & 0x3Fu));
        if (type == kExtTrigger) {
          if constexpr (Policy::kValidate) {
            if (t < last_t_) {
              report(at, stats_.invalid_events, 1,
                     [&] { return backwards("trigger", t, last_t_); });
              break;
            }
            last_t_ = t;
          }
          out.triggers.push_back(
              {t, static_cast<std::int16_t>(w & 1u), static_cast<std::int16_t>((w >> 8) & 0x1Fu)});
          break;
        }
        const int x = int((w >> 11) & 0x7FFu);
        const int y = int(w & 0x7FFu);
        if constexpr (Policy::kValidate) {
          if (t < last_t_) {
            report(at, stats_.invalid_events, 1, [&] { return backwards("event", t, last_t_); });
            break;
          }
          if (!geometry_.contains(x, y)) {
            report(at, stats_.invalid_events, 1, [&] { return offSensor(x, y); });
            break;
          }
          last_t_ = t;
        }
        out.events.push_back({t, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                              static_cast<std::int16_t>(type)});
        break;
      }
      case kTimeHigh:
        time_valid_ = stepTimeHigh28<Policy>(th_, undo_, w & 0x0FFFFFFFu, at, last_t_, out);
        break;
      case kImu:
      case kOthers:
      case kContinued:
        ++stats_.ignored_words;
        break;
      default:
        if constexpr (Policy::kValidate) {
          report(at, stats_.invalid_words, 1, [&] {
            return fmt::format("EVT 2.0: unknown word type 0x{:x} (word {})", type, hex(w, 8));
          });
        } else {
          ++stats_.ignored_words;
        }
    }
  }
  stats_.events += out.events.size() - events_before;
  stats_.triggers += out.triggers.size() - triggers_before;
}

template class Evt2Decoder<Validated>;
template class Evt2Decoder<Trusted>;

}  // namespace rallies::io
