#include "rallies/io/raw_header.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <fstream>
#include <map>
#include <unordered_map>

#include <fmt/format.h>

#include "rallies/core/error.hpp"

namespace rallies::io {

namespace {

constexpr std::size_t kMaxHeaderBytes = 1 << 20;
constexpr std::size_t kMaxHeaderEntries = 4096;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

std::string upper(std::string_view s) {
  std::string out(s);
  for (auto& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

bool parseInt(std::string_view s, long long& v) {
  s = trim(s);
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && ptr == s.data() + s.size() && !s.empty();
}

int dimension(std::string_view text, const char* what, const std::string& source) {
  long long v = 0;
  if (!parseInt(text, v) || v <= 0 || v > 2048) {
    throw Error(
        fmt::format("{}: header: bad {} '{}' (expected 1 to 2048 pixels)", source, what, text));
  }
  return static_cast<int>(v);
}

EventFormat formatFromName(std::string_view name, const std::string& source) {
  const std::string n = upper(trim(name));
  if (n == "EVT2" || n == "EVT20" || n == "EVT2.0" || n == "2.0") return EventFormat::Evt2;
  if (n == "EVT21" || n == "EVT2.1" || n == "2.1") return EventFormat::Evt21;
  if (n == "EVT3" || n == "EVT30" || n == "EVT3.0" || n == "3.0") return EventFormat::Evt3;
  throw Error(
      fmt::format("{}: header: unsupported event format '{}' (rallies reads EVT 2.0, "
                  "EVT 2.1 and EVT 3.0 RAW files)",
                  source, name));
}

}  // namespace

std::string_view formatName(EventFormat format) {
  switch (format) {
    case EventFormat::Evt2:
      return "EVT 2.0";
    case EventFormat::Evt21:
      return "EVT 2.1";
    case EventFormat::Evt3:
      return "EVT 3.0";
    case EventFormat::Dat:
      return "DAT";
    case EventFormat::Hdf5:
      return "HDF5";
  }
  return "?";
}

const std::string* RawHeader::find(std::string_view key) const {
  for (const auto& [k, v] : entries) {
    if (k == key) return &v;
  }
  return nullptr;
}

RawHeader parseRawHeader(std::string_view bytes, bool at_eof, const std::string& source) {
  RawHeader h;
  std::unordered_map<std::string_view, std::string_view> seen;  // views into `bytes`
  std::size_t pos = 0;
  while (pos + 2 <= bytes.size() && bytes[pos] == '%' && bytes[pos + 1] == ' ') {
    const std::size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) {
      if (!at_eof)
        throw Error(
            fmt::format("{}: the header runs past the first {} bytes (its line at byte {} "
                        "has no end there): a damaged or foreign file?",
                        source, bytes.size(), pos));
      // Every header line ends with one: a file cut inside its header.
      throw Error(
          fmt::format("{}: the file ends inside its header (the line at byte {} has no "
                      "end of line): a truncated file?",
                      source, pos));
    }
    // A header is text: a line with other bytes is a damaged header (say, a flipped bit in the
    // newline after `% end`, which would take the first data bytes for a header line).
    for (std::size_t i = pos; i < nl; ++i) {
      const auto c = static_cast<unsigned char>(bytes[i]);
      if ((c < 0x20 && c != '\t' && c != '\r') || c == 0x7F)
        throw Error(
            fmt::format("{}: the header line at byte {} holds a non-text byte (0x{:02x} at "
                        "byte {}): a damaged header?",
                        source, pos, c, i));
    }
    const std::string_view line = trim(bytes.substr(pos + 2, nl - pos - 2));
    const std::size_t line_at = pos;
    pos = nl + 1;
    const std::size_t sp = line.find_first_of(" \t");
    const std::string_view key = line.substr(0, sp);
    const std::string_view value = sp == std::string_view::npos ? "" : trim(line.substr(sp + 1));
    if (key == "end") {
      h.has_end = true;
      break;
    }
    if (key.empty()) continue;
    // The same key twice must say the same: which one would count?
    if (const auto [it, fresh] = seen.try_emplace(key, value); !fresh && it->second != value)
      throw Error(
          fmt::format("{}: the header gives '{}' twice, as '{}' and as '{}' (line at "
                      "byte {}): a damaged header?",
                      source, key, it->second, value, line_at));
    // A camera's header has a few dozen lines; each becomes an HDF5 attribute in a conversion,
    // and libhdf5 slows down quadratically with tens of thousands of them.
    if (h.entries.size() == kMaxHeaderEntries)
      throw Error(fmt::format("{}: the header has more than {} lines: a damaged or foreign file?",
                              source, kMaxHeaderEntries));
    h.entries.emplace_back(std::string(key), std::string(value));
  }
  h.size_bytes = pos;
  return h;
}

RawHeader readRawHeader(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw Error("cannot read '" + file.string() + "'");
  std::string buf(kMaxHeaderBytes, '\0');
  in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
  buf.resize(static_cast<std::size_t>(in.gcount()));
  return parseRawHeader(buf, buf.size() < kMaxHeaderBytes, file.string());
}

SensorGeometry parseGeometry(std::string_view text) {
  text = trim(text);
  const std::size_t x = text.find('x');
  long long w = 0, h = 0;
  if (x == std::string_view::npos || !parseInt(text.substr(0, x), w) ||
      !parseInt(text.substr(x + 1), h) || w <= 0 || h <= 0 || w > 65535 || h > 65535) {
    return {};
  }
  return {static_cast<int>(w), static_cast<int>(h)};
}

RawFormat rawFormat(const RawHeader& header, const std::string& source) {
  RawFormat f;
  if (const std::string* fmt_value = header.find("format")) {
    // "EVT3;height=720;width=1280": the name, then key=value options.
    std::string_view rest = *fmt_value;
    bool first = true;
    int width = 0, height = 0;
    while (true) {
      const std::size_t semi = rest.find(';');
      const std::string_view item = trim(rest.substr(0, semi));
      if (first) {
        f.format = formatFromName(item, source);
        first = false;
      } else if (!item.empty()) {
        const std::size_t eq = item.find('=');
        const std::string_view k = trim(item.substr(0, eq));
        const std::string_view v = eq == std::string_view::npos ? "" : trim(item.substr(eq + 1));
        if (k == "width") width = dimension(v, "width", source);
        if (k == "height") height = dimension(v, "height", source);
        if (k == "endianness") {
          f.legacy_byte_order = upper(v) == "LEGACY";
          f.byte_order_given = true;
        }
      }
      if (semi == std::string_view::npos) break;
      rest.remove_prefix(semi + 1);
    }
    if (width > 0 && height > 0) f.geometry = {width, height};
  } else if (const std::string* evt = header.find("evt")) {
    f.format = formatFromName(*evt, source);
  } else {
    throw Error(fmt::format("{}: header names no event format (no 'format' or 'evt' key){}", source,
                            header.entries.empty() ? "; is this a RAW file?" : ""));
  }
  if (const std::string* g = header.find("geometry")) {
    const SensorGeometry line = parseGeometry(*g);
    if (!line.valid()) {
      throw Error(fmt::format("{}: header: bad geometry '{}' (expected WxH)", source, *g));
    }
    if (f.geometry.valid() && !(line == f.geometry)) {
      throw Error(fmt::format("{}: header: the geometry line says {}x{}, the format line {}x{}",
                              source, line.width_px, line.height_px, f.geometry.width_px,
                              f.geometry.height_px));
    }
    f.geometry = line;
  }
  if (const std::string* tb = header.find("time_base_us")) {
    long long v = 0;
    // Bounded so that base + decoded time cannot overflow (2^62 us: about 146,000 years).
    constexpr long long kMaxBase = 1LL << 62;
    if (!parseInt(*tb, v) || v < 0 || v > kMaxBase) {
      throw Error(
          fmt::format("{}: header: bad time_base_us '{}' (a whole number of us from 0 to "
                      "2^62)",
                      source, *tb));
    }
    f.time_base_us = v;
  }
  return f;
}

std::string formatRawHeader(const Metadata& entries) {
  std::string out;
  for (const auto& [k, v] : entries) {
    out += "% ";
    out += k;
    if (!v.empty()) {
      out += ' ';
      out += v;
    }
    out += '\n';
  }
  out += "% end\n";
  return out;
}

Metadata cameraMetadata(const Metadata& entries) {
  Metadata out;
  for (const auto& [k, v] : entries) {
    if (k == "format" || k == "evt" || k == "geometry" || k == "time_base_us" || k == "end") {
      continue;
    }
    out.emplace_back(k, v);
  }
  return out;
}

Metadata rawHeaderEntries(EventFormat format, SensorGeometry geometry, const Metadata& metadata,
                          TimeUs time_base_us, bool evt21_legacy) {
  std::map<std::string, std::string> sorted;
  for (const auto& [k, v] : cameraMetadata(metadata)) {
    // Keys and values must stay on their header line.
    const bool bad_key = k.empty() || k.find_first_of(" \t\r\n") != std::string::npos;
    if (bad_key || v.find_first_of("\r\n") != std::string::npos) continue;
    sorted.emplace(k, v);
  }
  const auto size = fmt::format("height={};width={}", geometry.height_px, geometry.width_px);
  switch (format) {
    case EventFormat::Evt2:
      sorted["evt"] = "2.0";
      sorted["format"] = "EVT2;" + size;
      break;
    case EventFormat::Evt21:
      sorted["evt"] = "2.1";
      sorted["format"] = "EVT21;" + size + (evt21_legacy ? ";endianness=legacy" : "");
      break;
    case EventFormat::Evt3:
      sorted["evt"] = "3.0";
      sorted["format"] = "EVT3;" + size;
      break;
    default:
      throw Error("a RAW header is for EVT 2.0, 2.1 or 3.0, not " +
                  std::string(formatName(format)));
  }
  sorted["geometry"] = fmt::format("{}x{}", geometry.width_px, geometry.height_px);
  if (time_base_us != 0) sorted["time_base_us"] = std::to_string(time_base_us);
  return {sorted.begin(), sorted.end()};
}

Metadata evt3HeaderEntries(SensorGeometry geometry, const Metadata& metadata, TimeUs time_base_us) {
  return rawHeaderEntries(EventFormat::Evt3, geometry, metadata, time_base_us);
}

}  // namespace rallies::io
