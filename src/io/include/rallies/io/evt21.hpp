#pragma once
// EVT 2.1: 64-bit words carrying up to 32 events of one row (layouts in docs/formats.md).
// Logical 64-bit word: valid mask = bits 31..0, y = 42..32, x = 53..43, ts = 59..54,
// type = 63..60. For each set bit i of the mask, an event at (x + i, y).
//   CD negative 0x0 / positive 0x1, TIME_HIGH 0x8 (bits 59..32 = time bits 33..6),
//   EXT_TRIGGER 0xA (value = bit 32, id = 44..40, ts = 59..54), OTHERS 0xE, CONTINUED 0xF.
// Byte order: normally the word is one little-endian uint64 (the mask comes first in the file).
// The IMX636 "legacy" order swaps the two 32-bit halves: the first little-endian uint32 holds
// y, x, ts and type, the second the mask.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "rallies/io/event_decoding.hpp"

namespace rallies::io {

namespace evt21 {
inline constexpr std::uint64_t kCdOff = 0x0;
inline constexpr std::uint64_t kCdOn = 0x1;
inline constexpr std::uint64_t kTimeHigh = 0x8;
inline constexpr std::uint64_t kExtTrigger = 0xA;
inline constexpr std::uint64_t kOthers = 0xE;
inline constexpr std::uint64_t kContinued = 0xF;

/// Logical words (before byte ordering).
constexpr std::uint64_t cdWord(unsigned p, unsigned x, unsigned y, unsigned ts6,
                               std::uint32_t mask) {
  return (std::uint64_t{p & 1u} << 60) | (std::uint64_t{ts6 & 0x3Fu} << 54) |
         (std::uint64_t{x & 0x7FFu} << 43) | (std::uint64_t{y & 0x7FFu} << 32) | mask;
}
/// `time_high` = time >> 6 (28 bits kept).
constexpr std::uint64_t timeHighWord(std::uint64_t time_high) {
  return (kTimeHigh << 60) | ((time_high & 0x0FFFFFFFu) << 32);
}
constexpr std::uint64_t triggerWord(unsigned value, unsigned id, unsigned ts6) {
  return (kExtTrigger << 60) | (std::uint64_t{ts6 & 0x3Fu} << 54) |
         (std::uint64_t{id & 0x1Fu} << 40) | (std::uint64_t{value & 1u} << 32);
}
/// The two little-endian uint32 of a logical word, in file order.
struct FileWords {
  std::uint32_t first, second;
};
constexpr FileWords toFile(std::uint64_t word, bool legacy) {
  const auto lo = static_cast<std::uint32_t>(word & 0xFFFFFFFFu);
  const auto hi = static_cast<std::uint32_t>(word >> 32);
  return legacy ? FileWords{hi, lo} : FileWords{lo, hi};
}

/// The byte order of EVT 2.1 data whose header does not give it, from its TIME_HIGH words: in
/// the right order they form a chain of small steps forward (one at least every 64 us of
/// recording); in the wrong one the type is read from a mask's top bits and hardly any do.
/// true: legacy, false: normal; none when neither order has clearly more (too little data).
std::optional<bool> guessLegacyByteOrder(std::span<const std::byte> data);
}  // namespace evt21

/// Streaming EVT 2.1 decoder (normal or legacy byte order).
template <class Policy = Validated>
class Evt21Decoder : public DecoderBase {
 public:
  static constexpr std::size_t kWordBytes = 8;

  Evt21Decoder(SensorGeometry geometry, const DecodeOptions& options, std::string source,
               bool legacy_byte_order, TimeUs time_base_us = 0)
      : DecoderBase(geometry, options, std::move(source)),
        legacy_(legacy_byte_order),
        base_(time_base_us) {}

  /// Decodes `n_words` 8-byte words at `data`, the first at byte `offset` of the file.
  void decode(const std::byte* data, std::size_t n_words, std::uint64_t offset, EventChunk& out);

 private:
  bool legacy_;
  CounterUnwrapper<28> th_;
  StepUndo<28> undo_;
  bool time_valid_ = false;
  TimeUs base_ = 0;
  TimeUs last_t_ = INT64_MIN;
};

extern template class Evt21Decoder<Validated>;
extern template class Evt21Decoder<Trusted>;

}  // namespace rallies::io
