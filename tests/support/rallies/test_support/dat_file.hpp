#pragma once
// The bytes of a Prophesee DAT file made by hand (tests only).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "rallies/io/dat.hpp"

namespace rallies::test_support {

/// `header` ("% key value" lines, each ending in '\n'; none for a file without a header), the CD
/// event type and record size, then each (time, data) record as two little-endian 32-bit words
/// (io::dat::cdData makes the data word).
inline std::string datFile(const std::string& header,
                           const std::vector<std::pair<std::uint32_t, std::uint32_t>>& records) {
  std::string s = header;
  s += char(io::dat::kTypeCd);
  s += char(io::dat::kCdRecordBytes);
  for (const auto& [t, d] : records)
    for (const std::uint32_t w : {t, d})
      for (int k = 0; k < 4; ++k) s += char((w >> (8 * k)) & 0xFFu);
  return s;
}

}  // namespace rallies::test_support
