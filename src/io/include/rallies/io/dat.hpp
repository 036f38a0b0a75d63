#pragma once
// DAT files (older Prophesee recordings): "% key value" header lines (`% Width`, `% Height`,
// `% Version 2`, ...), then two bytes, the event type (12 = CD) and the record size (8), then
// 8-byte little-endian records: uint32 time (us), then uint32 with x = bits 13..0,
// y = bits 27..14, polarity = bits 31..28. The 32-bit time is unwrapped into a 64-bit time.
#include <cstddef>
#include <cstdint>
#include <string>

#include "rallies/io/event_decoding.hpp"
#include "rallies/io/raw_header.hpp"

namespace rallies::io {

namespace dat {
inline constexpr std::uint8_t kTypeCd = 12;
inline constexpr std::uint8_t kCdRecordBytes = 8;

constexpr std::uint32_t cdData(unsigned x, unsigned y, unsigned p) {
  return ((p & 0xFu) << 28) | ((y & 0x3FFFu) << 14) | (x & 0x3FFFu);
}
}  // namespace dat

/// What follows the DAT header.
struct DatLayout {
  SensorGeometry geometry;        ///< from `Width`/`Height` (or `geometry`); {0, 0} if absent
  std::uint64_t data_offset = 0;  ///< first record
};

/// Checks the two bytes after the header (only CD records of 8 bytes are supported) and reads
/// the geometry. `bytes` is the start of the file; throws Error naming `source`.
DatLayout datLayout(const RawHeader& header, std::string_view bytes, const std::string& source);

/// Streaming decoder of DAT CD records.
template <class Policy = Validated>
class DatDecoder : public DecoderBase {
 public:
  static constexpr std::size_t kWordBytes = dat::kCdRecordBytes;

  DatDecoder(SensorGeometry geometry, const DecodeOptions& options, std::string source)
      : DecoderBase(geometry, options, std::move(source)) {}

  /// Decodes `n_records` records at `data`, the first at byte `offset` of the file.
  void decode(const std::byte* data, std::size_t n_records, std::uint64_t offset, EventChunk& out);

 private:
  CounterUnwrapper<32> t_;
  StepUndo<32> undo_;
};

extern template class DatDecoder<Validated>;
extern template class DatDecoder<Trusted>;

}  // namespace rallies::io
