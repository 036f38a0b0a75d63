#pragma once
// EVT 2.0: 32-bit little-endian words, type in bits 31..28 (layouts in docs/formats.md).
//   CD_OFF 0x0 / CD_ON 0x1: y = bits 10..0, x = 21..11, ts = 27..22 (low 6 bits of the time)
//   TIME_HIGH 0x8: bits 27..0 = time bits 33..6
//   EXT_TRIGGER 0xA: value = bit 0, id = 12..8, ts = 27..22
//   IMU 0xD, OTHERS 0xE, CONTINUED 0xF: skipped
// Time = (TIME_HIGH << 6) | ts, unwrapped over the 34-bit range into a monotonic 64-bit time.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rallies/io/event_decoding.hpp"

namespace rallies::io {

namespace evt2 {
inline constexpr std::uint32_t kCdOff = 0x0;
inline constexpr std::uint32_t kCdOn = 0x1;
inline constexpr std::uint32_t kTimeHigh = 0x8;
inline constexpr std::uint32_t kExtTrigger = 0xA;
inline constexpr std::uint32_t kImu = 0xD;
inline constexpr std::uint32_t kOthers = 0xE;
inline constexpr std::uint32_t kContinued = 0xF;

constexpr std::uint32_t cdWord(unsigned p, unsigned x, unsigned y, unsigned ts6) {
  return ((p & 1u) << 28) | ((ts6 & 0x3Fu) << 22) | ((x & 0x7FFu) << 11) | (y & 0x7FFu);
}
/// `time_high` = time >> 6 (28 bits kept).
constexpr std::uint32_t timeHighWord(std::uint64_t time_high) {
  return (kTimeHigh << 28) | static_cast<std::uint32_t>(time_high & 0x0FFFFFFFu);
}
constexpr std::uint32_t triggerWord(unsigned value, unsigned id, unsigned ts6) {
  return (kExtTrigger << 28) | ((ts6 & 0x3Fu) << 22) | ((id & 0x1Fu) << 8) | (value & 1u);
}
}  // namespace evt2

/// Streaming EVT 2.0 decoder. Feed it whole words in file order; it keeps the time state between
/// calls. See event_decoding.hpp for the policies and the handling of bad input.
template <class Policy = Validated>
class Evt2Decoder : public DecoderBase {
 public:
  static constexpr std::size_t kWordBytes = 4;

  /// `time_base_us` is added to every time (the `time_base_us` header key).
  Evt2Decoder(SensorGeometry geometry, const DecodeOptions& options, std::string source,
              TimeUs time_base_us = 0)
      : DecoderBase(geometry, options, std::move(source)), base_(time_base_us) {}

  /// Decodes `n_words` words at `data`, the first at byte `offset` of the file, appending events
  /// and triggers to `out`.
  void decode(const std::byte* data, std::size_t n_words, std::uint64_t offset, EventChunk& out);

 private:
  CounterUnwrapper<28> th_;
  StepUndo<28> undo_;
  bool time_valid_ = false;
  TimeUs base_ = 0;
  TimeUs last_t_ = INT64_MIN;
};

extern template class Evt2Decoder<Validated>;
extern template class Evt2Decoder<Trusted>;

}  // namespace rallies::io
