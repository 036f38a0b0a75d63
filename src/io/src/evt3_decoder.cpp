#include <algorithm>
#include <bit>
#include <cstring>

#include <fmt/format.h>

#include "rallies/io/evt3.hpp"

namespace rallies::io {

namespace {
const char* vectName(int width) {
  return width == 12 ? "VECT_12" : "VECT_8";
}
}  // namespace

template <class Policy>
void Evt3Decoder<Policy>::dropNoTime(std::uint64_t n) {
  // Before the first TIME_HIGH, or after a time word that went backwards (already reported).
  (th_.started() ? stats_.invalid_events : stats_.before_first_time) += n;
}

template <class Policy>
void Evt3Decoder<Policy>::emit(int x, int p, std::uint64_t offset, EventChunk& out) {
  if constexpr (Policy::kValidate) {
    if (!geometry_.contains(x, y_)) {
      report(offset, stats_.invalid_events, 1, [&] { return offSensor(x, y_); });
      return;
    }
  }
  out.events.push_back({t_, static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y_),
                        static_cast<std::int16_t>(p)});
}

template <class Policy>
void Evt3Decoder<Policy>::vector(std::uint32_t mask, int width, std::uint64_t offset,
                                 std::uint16_t w, EventChunk& out) {
  if (base_x_ < 0 || y_ < 0) {
    if constexpr (Policy::kValidate) {
      if (!time_valid_ && !th_.started()) {
        dropNoTime(std::uint64_t(std::popcount(mask)));
        return;
      }
      report(offset, stats_.invalid_words, 1, [&] {
        return fmt::format("EVT 3.0: {} word {} without a preceding {}", vectName(width), hex(w, 4),
                           base_x_ < 0 ? "VECT_BASE_X" : "ADDR_Y");
      });
    }
    return;
  }
  if (!time_valid_) {
    dropNoTime(std::uint64_t(std::popcount(mask)));
  } else {
    while (mask != 0) {
      emit(base_x_ + std::countr_zero(mask), vect_p_, offset, out);
      mask &= mask - 1;
    }
  }
  // Held below 2^16 (beyond any sensor: later vectors are off it) so that a long run of vectors
  // without a VECT_BASE_X cannot overflow it.
  base_x_ = std::min(base_x_ + width, 1 << 16);
}

template <class Policy>
void Evt3Decoder<Policy>::decode(const std::byte* data, std::size_t n_words, std::uint64_t offset,
                                 EventChunk& out) {
  using namespace evt3;
  const std::size_t events_before = out.events.size();
  out.reserveEvents(n_words);  // one per ADDR_X word; vectors grow it
  const std::size_t triggers_before = out.triggers.size();
  stats_.words += n_words;
  undo_.forget();
  for (std::size_t i = 0; i < n_words; ++i) {
    std::uint16_t w;
    std::memcpy(&w, data + i * kWordBytes, sizeof w);
    const std::uint64_t at = offset + i * kWordBytes;
    switch (w >> 12) {
      case kAddrY:
        y_ = w & 0x7FF;
        break;
      case kAddrX:
        if (!time_valid_) {
          dropNoTime(1);
        } else if (y_ < 0) {
          if constexpr (Policy::kValidate) {
            report(at, stats_.invalid_words, 1, [&] {
              return fmt::format("EVT 3.0: ADDR_X word {} before any ADDR_Y", hex(w, 4));
            });
          }
        } else {
          emit(w & 0x7FF, (w >> 11) & 1, at, out);
        }
        break;
      case kVectBaseX:
        base_x_ = w & 0x7FF;
        vect_p_ = (w >> 11) & 1;
        break;
      case kVect12:
        vector(w & 0xFFFu, 12, at, w, out);
        break;
      case kVect8:
        vector(w & 0xFFu, 8, at, w, out);
        break;
      case kTimeLow: {
        if (!th_.started()) {
          ++stats_.ignored_words;  // no time high to complete yet
          break;
        }
        if (!th_valid_) {
          ++stats_.invalid_words;  // belongs to a TIME_HIGH that was refused (reported)
          break;
        }
        const TimeUs t = base_ + ((th_.value() << 12) | TimeUs(w & 0xFFF));
        if constexpr (Policy::kValidate) {
          if (t < t_) {
            const TimeUs last = t_;
            report(at, stats_.invalid_words, 1, [&] { return backwards("TIME_LOW", t, last); });
            time_valid_ = false;
            break;
          }
        }
        t_ = t;
        time_valid_ = true;
        break;
      }
      case kTimeHigh: {
        const unsigned raw = w & 0xFFFu;
        const bool started = th_.started();
        const std::int64_t prev = th_.value();
        if constexpr (Policy::kValidate) {
          // The time itself is the last time: an undone step restores it.
          if (!stepChecked(th_, undo_, raw, at, t_, out, "TIME_HIGH", 4096, false, [&] {
                return fmt::format(
                    "time goes backwards: TIME_HIGH {} after {} (behind it by less than half the "
                    "24-bit range: a step back, not a wrap)",
                    hex(raw, 3), hex(std::uint64_t(prev) & 0xFFFu, 3));
              })) {
            th_valid_ = false;
            time_valid_ = false;
            break;
          }
          // A repeated TIME_HIGH keeps the time low bits; a new one starts its period. After an
          // undone step t_ is the time before it, and the TIME_HIGH may repeat that one's: the
          // later of the two, so that time never goes back.
          const TimeUs start = base_ + (th_.value() << 12);
          t_ = started ? std::max(t_, start) : start;
        } else {
          if (!th_.step(raw)) th_.force(raw);
          // Unchecked, the time follows the words, also backwards.
          if (!started || th_.value() != prev) t_ = base_ + (th_.value() << 12);
        }
        th_valid_ = true;
        time_valid_ = true;
        break;
      }
      case kExtTrigger:
        if (!time_valid_) {
          dropNoTime(1);
        } else {
          out.triggers.push_back(
              {t_, static_cast<std::int16_t>(w & 1), static_cast<std::int16_t>((w >> 8) & 0xF)});
        }
        break;
      case kOthers:
      case kContinued4:
      case kContinued12:
        ++stats_.ignored_words;
        break;
      default:
        if constexpr (Policy::kValidate) {
          report(at, stats_.invalid_words, 1, [&] {
            return fmt::format("EVT 3.0: unknown word type 0x{:x} (word {})", w >> 12, hex(w, 4));
          });
        } else {
          ++stats_.ignored_words;
        }
    }
  }
  stats_.events += out.events.size() - events_before;
  stats_.triggers += out.triggers.size() - triggers_before;
}

template class Evt3Decoder<Validated>;
template class Evt3Decoder<Trusted>;

}  // namespace rallies::io
