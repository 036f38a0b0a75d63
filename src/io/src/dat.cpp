#include "rallies/io/dat.hpp"

#include <cstring>

#include <fmt/format.h>

#include "rallies/core/error.hpp"

namespace rallies::io {

namespace {
int headerInt(const RawHeader& h, const char* key) {
  const std::string* v = h.find(key);
  if (v == nullptr) return 0;
  try {
    std::size_t used = 0;
    const int n = std::stoi(*v, &used);
    return used == v->size() && n > 0 ? n : -1;
  } catch (const std::exception&) {
    return -1;
  }
}
}  // namespace

DatLayout datLayout(const RawHeader& header, std::string_view bytes, const std::string& source) {
  DatLayout d;
  const int w = headerInt(header, "Width");
  const int h = headerInt(header, "Height");
  if (w < 0 || h < 0) throw Error(source + ": header: bad Width or Height");
  // The record's 14-bit coordinates address at most 16384; sensors, as in RAW headers, 2048.
  if (w > 2048 || h > 2048)
    throw Error(fmt::format("{}: header: Width {} x Height {} (expected 1 to 2048 pixels each)",
                            source, w, h));
  if (w > 0 && h > 0) {
    d.geometry = {w, h};
  } else if (const std::string* g = header.find("geometry")) {
    d.geometry = parseGeometry(*g);
  }
  const std::size_t at = header.size_bytes;
  if (bytes.size() < at + 2) {
    throw Error(
        fmt::format("{}: byte {}: file ends before the DAT event type and size bytes", source, at));
  }
  const auto type = static_cast<std::uint8_t>(bytes[at]);
  const auto size = static_cast<std::uint8_t>(bytes[at + 1]);
  if (type != dat::kTypeCd || size != dat::kCdRecordBytes) {
    throw Error(
        fmt::format("{}: byte {}: unsupported DAT event type {} of size {} (rallies reads "
                    "CD events: type 12, size 8)",
                    source, at, int(type), int(size)));
  }
  d.data_offset = at + 2;
  return d;
}

template <class Policy>
void DatDecoder<Policy>::decode(const std::byte* data, std::size_t n_records, std::uint64_t offset,
                                EventChunk& out) {
  const std::size_t events_before = out.events.size();
  out.reserveEvents(n_records);  // one event per record
  stats_.words += n_records;
  undo_.forget();
  for (std::size_t i = 0; i < n_records; ++i) {
    std::uint32_t ts, w;
    std::memcpy(&ts, data + i * kWordBytes, 4);
    std::memcpy(&w, data + i * kWordBytes + 4, 4);
    const std::uint64_t at = offset + i * kWordBytes;
    const std::int64_t last = t_.value();
    if constexpr (Policy::kValidate) {
      // Each record carries its own time: one damaged record's time is undone when the next
      // goes on from before it; its event is the one dropped.
      TimeUs unused_last_t = 0;
      if (!stepChecked(t_, undo_, ts, at, unused_last_t, out, "event time", 1, true, [&] {
            // The time it would have, unwrapped: behind the last one (raw times are 32-bit), or
            // more than half the 32-bit range ahead, which the format cannot tell apart.
            const auto behind = TimeUs((std::uint64_t(last) - ts) & decltype(t_)::kMask);
            return backwards("event", last - behind, last) +
                   fmt::format(
                       " (its 32-bit time {} us could also be {:.1f} min ahead, more than "
                       "the 35.8 min a DAT file can step at once)",
                       ts, double(decltype(t_)::kMask + 1 - std::uint64_t(behind)) / 6e7);
          })) {
        continue;
      }
    } else if (!t_.step(ts)) {
      t_.force(ts);
    }
    const int x = int(w & 0x3FFFu);
    const int y = int((w >> 14) & 0x3FFFu);
    const int p = int(w >> 28);
    if constexpr (Policy::kValidate) {
      if (p > 1) {
        report(at, stats_.invalid_events, 1,
               [&] { return fmt::format("event with polarity {} (expected 0 or 1)", p); });
        continue;
      }
      if (!geometry_.contains(x, y)) {
        report(at, stats_.invalid_events, 1, [&] { return offSensor(x, y); });
        continue;
      }
    }
    out.events.push_back({t_.value(), static_cast<std::uint16_t>(x), static_cast<std::uint16_t>(y),
                          static_cast<std::int16_t>(p)});
  }
  stats_.events += out.events.size() - events_before;
}

template class DatDecoder<Validated>;
template class DatDecoder<Trusted>;

}  // namespace rallies::io
