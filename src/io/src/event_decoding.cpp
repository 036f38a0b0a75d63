#include "rallies/io/event_decoding.hpp"

#include <fmt/format.h>

namespace rallies::io {

std::string DecoderBase::where(std::uint64_t offset) const {
  return fmt::format("{}: byte {}", source_, offset);
}

void DecoderBase::fail(std::uint64_t offset, const std::string& what) const {
  throw Error(where(offset) + ": " + what);
}

void DecoderBase::finish(std::size_t trailing_bytes, std::uint64_t offset, std::size_t word_bytes) {
  if (trailing_bytes == 0) return;
  report(offset, stats_.truncated_bytes, trailing_bytes, [&] {
    return fmt::format("file truncated: {} byte(s) of a partial {}-byte word at the end",
                       trailing_bytes, word_bytes);
  });
}

std::string DecoderBase::offSensor(int x, int y) const {
  return fmt::format("event at (x {}, y {}) outside the {}x{} sensor", x, y, geometry_.width_px,
                     geometry_.height_px);
}

std::string DecoderBase::timeHighBackwards(std::uint64_t raw, std::uint64_t prev) {
  return fmt::format(
      "time goes backwards: TIME_HIGH {} after {} (behind it by less than half the 34-bit range: "
      "a step back, not a wrap)",
      hex(raw & 0x0FFFFFFFu, 7), hex(prev & 0x0FFFFFFFu, 7));
}

std::string DecoderBase::damagedJump(const char* word, TimeUs jump_us, std::uint64_t first,
                                     std::uint64_t second, std::size_t dropped) const {
  std::string msg = fmt::format(
      "{} jumps the time {} us ahead, and the {}s at bytes {} and {} go on from before it: a "
      "damaged {}",
      word, jump_us, word, first, second, word);
  if (skip_) {
    msg += fmt::format(
        " (undone: the {} event(s) and trigger(s) from it to the first of them "
        "dropped)",
        dropped);
  }
  return msg;
}

std::string DecoderBase::jumpHint(const char* word, std::uint64_t jump_offset, TimeUs jump_us) {
  return fmt::format(
      " (or the {} at byte {} before it, which jumped the time {} us ahead, was "
      "damaged)",
      word, jump_offset, jump_us);
}

std::string DecoderBase::backwards(const char* what, TimeUs t, TimeUs last) {
  return fmt::format("time goes backwards: {} at t = {} us after t = {} us", what, t, last);
}

std::string hex(std::uint64_t value, int digits) {
  return fmt::format("0x{:0{}x}", value, digits);
}

}  // namespace rallies::io
