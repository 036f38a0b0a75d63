// ZIP archive check: the central directory (with its ZIP64 forms) is read from the end of the
// file, and each entry's data, found through its local header, is checked against the stored
// CRC-32 and sizes. Offsets and sizes are bounds-checked before any use.
#include "rallies/io/zip_check.hpp"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "rallies/core/error.hpp"

namespace rallies::io {

namespace {

constexpr std::uint32_t kLocalSig = 0x04034b50;
constexpr std::uint32_t kCentralSig = 0x02014b50;
constexpr std::uint32_t kEndSig = 0x06054b50;
constexpr std::uint32_t kEnd64Sig = 0x06064b50;
constexpr std::uint32_t kLocator64Sig = 0x07064b50;
constexpr std::size_t kEndBytes = 22;
constexpr std::size_t kCentralBytes = 46;
constexpr std::size_t kLocalBytes = 30;

class Bytes {
 public:
  Bytes(const std::filesystem::path& file, std::vector<unsigned char> data)
      : file_(file), data_(std::move(data)) {}
  std::size_t size() const { return data_.size(); }
  const unsigned char* at(std::uint64_t offset, std::uint64_t n, const char* what) const {
    if (offset > data_.size() || n > data_.size() - offset)
      fail(fmt::format("{} at byte {} runs past the end of the file ({} bytes)", what, offset,
                       data_.size()));
    return data_.data() + offset;
  }
  std::uint16_t u16(std::uint64_t offset, const char* what) const {
    const unsigned char* p = at(offset, 2, what);
    return std::uint16_t(p[0] | (p[1] << 8));
  }
  std::uint32_t u32(std::uint64_t offset, const char* what) const {
    const unsigned char* p = at(offset, 4, what);
    return std::uint32_t(p[0]) | (std::uint32_t(p[1]) << 8) | (std::uint32_t(p[2]) << 16) |
           (std::uint32_t(p[3]) << 24);
  }
  std::uint64_t u64(std::uint64_t offset, const char* what) const {
    return std::uint64_t(u32(offset, what)) | (std::uint64_t(u32(offset + 4, what)) << 32);
  }
  [[noreturn]] void fail(const std::string& why) const {
    throw Error(file_.string() + ": damaged archive: " + why);
  }

 private:
  std::filesystem::path file_;
  std::vector<unsigned char> data_;
};

struct Entry {
  std::string name;
  std::uint16_t method = 0;
  std::uint32_t crc = 0;
  std::uint64_t compressed = 0, size = 0, local_offset = 0;
};

// The ZIP64 extended-information field replaces, in this order, each of the 32-bit fields that
// hold 0xFFFFFFFF.
void readZip64Extra(const Bytes& b, std::uint64_t extra, std::uint16_t extra_len, Entry& e,
                    bool size64, bool compressed64, bool offset64) {
  std::uint64_t p = extra;
  const std::uint64_t end = extra + extra_len;
  while (p + 4 <= end) {
    const std::uint16_t id = b.u16(p, "an extra field");
    const std::uint16_t len = b.u16(p + 2, "an extra field");
    if (p + 4 + len > end) b.fail("entry '" + e.name + "': an extra field overruns its record");
    if (id == 0x0001) {
      std::uint64_t q = p + 4;
      const auto take = [&](std::uint64_t& v) {
        if (q + 8 > p + 4 + len) b.fail("entry '" + e.name + "': a short ZIP64 field");
        v = b.u64(q, "a ZIP64 field");
        q += 8;
      };
      if (size64) take(e.size);
      if (compressed64) take(e.compressed);
      if (offset64) take(e.local_offset);
      return;
    }
    p += 4 + len;
  }
  if (size64 || compressed64 || offset64)
    b.fail("entry '" + e.name + "' needs a ZIP64 field it does not have");
}

std::vector<Entry> centralDirectory(const Bytes& b) {
  if (b.size() < kEndBytes) throw Error("not a ZIP archive (shorter than its end record)");
  // The end record is the last one; a comment of up to 64 KiB may follow it.
  std::uint64_t end = std::numeric_limits<std::uint64_t>::max();
  const std::uint64_t lowest = b.size() > kEndBytes + 0xFFFF ? b.size() - kEndBytes - 0xFFFF : 0;
  for (std::uint64_t p = b.size() - kEndBytes + 1; p-- > lowest;) {
    if (b.u32(p, "the end record") == kEndSig &&
        p + kEndBytes + b.u16(p + 20, "the end record") == b.size()) {
      end = p;
      break;
    }
  }
  if (end == std::numeric_limits<std::uint64_t>::max())
    throw Error("not a ZIP archive (no end-of-central-directory record)");
  std::uint64_t count = b.u16(end + 10, "the end record");
  std::uint64_t dir_size = b.u32(end + 12, "the end record");
  std::uint64_t dir_offset = b.u32(end + 16, "the end record");
  if (end >= 20 && b.u32(end - 20, "the ZIP64 locator") == kLocator64Sig) {
    const std::uint64_t end64 = b.u64(end - 20 + 8, "the ZIP64 locator");
    if (b.u32(end64, "the ZIP64 end record") != kEnd64Sig)
      b.fail(fmt::format("no ZIP64 end record at byte {}", end64));
    count = b.u64(end64 + 32, "the ZIP64 end record");
    dir_size = b.u64(end64 + 40, "the ZIP64 end record");
    dir_offset = b.u64(end64 + 48, "the ZIP64 end record");
  }
  (void)b.at(dir_offset, dir_size, "the central directory");
  if (count > dir_size / kCentralBytes)
    b.fail(fmt::format("{} entries cannot fit a central directory of {} bytes", count, dir_size));
  std::vector<Entry> out;
  out.reserve(std::size_t(count));
  std::uint64_t p = dir_offset;
  for (std::uint64_t i = 0; i < count; ++i) {
    if (b.u32(p, "a central directory record") != kCentralSig)
      b.fail(fmt::format("central directory record {} at byte {} has a wrong signature", i, p));
    Entry e;
    e.method = b.u16(p + 10, "a central directory record");
    e.crc = b.u32(p + 16, "a central directory record");
    const std::uint32_t compressed = b.u32(p + 20, "a central directory record");
    const std::uint32_t size = b.u32(p + 24, "a central directory record");
    const std::uint16_t name_len = b.u16(p + 28, "a central directory record");
    const std::uint16_t extra_len = b.u16(p + 30, "a central directory record");
    const std::uint16_t comment_len = b.u16(p + 32, "a central directory record");
    const std::uint32_t local = b.u32(p + 42, "a central directory record");
    const auto* name = b.at(p + kCentralBytes, name_len, "an entry name");
    e.name.assign(reinterpret_cast<const char*>(name), name_len);
    e.compressed = compressed;
    e.size = size;
    e.local_offset = local;
    readZip64Extra(b, p + kCentralBytes + name_len, extra_len, e, size == 0xFFFFFFFFu,
                   compressed == 0xFFFFFFFFu, local == 0xFFFFFFFFu);
    p += kCentralBytes + name_len + extra_len + comment_len;
    out.push_back(std::move(e));
  }
  if (p > dir_offset + dir_size) b.fail("the central directory overruns its stated size");
  return out;
}

std::uint32_t crcOf(const unsigned char* data, std::uint64_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (n > 0) {
    const auto piece = uInt(std::min<std::uint64_t>(n, 1u << 30));
    crc = crc32(crc, data, piece);
    data += piece;
    n -= piece;
  }
  return std::uint32_t(crc);
}

// Inflates a raw deflate stream, checking its length and CRC-32 as it goes.
void checkDeflated(const Bytes& b, const Entry& e, const unsigned char* data) {
  z_stream z{};
  if (inflateInit2(&z, -MAX_WBITS) != Z_OK) b.fail("cannot start zlib");
  std::vector<unsigned char> out(64 * 1024);
  uLong crc = crc32(0L, Z_NULL, 0);
  std::uint64_t total = 0, left = e.compressed;
  int rc = Z_OK;
  z.next_in = const_cast<unsigned char*>(data);
  while (rc != Z_STREAM_END) {
    if (z.avail_in == 0 && left > 0) {
      z.avail_in = uInt(std::min<std::uint64_t>(left, 1u << 30));
      left -= z.avail_in;
    }
    z.next_out = out.data();
    z.avail_out = uInt(out.size());
    rc = inflate(&z, Z_NO_FLUSH);
    const std::size_t got = out.size() - z.avail_out;
    crc = crc32(crc, out.data(), uInt(got));
    total += got;
    if (rc == Z_BUF_ERROR && z.avail_in == 0 && left == 0) break;  // input ran out
    if (rc != Z_OK && rc != Z_STREAM_END) break;
    if (total > e.size) break;
  }
  inflateEnd(&z);
  if (rc != Z_STREAM_END || total != e.size)
    b.fail(fmt::format("entry '{}' does not inflate to its {} bytes", e.name, e.size));
  if (std::uint32_t(crc) != e.crc)
    b.fail(fmt::format("entry '{}' fails its CRC-32 check (stored {:08x}, computed {:08x})", e.name,
                       e.crc, std::uint32_t(crc)));
}

}  // namespace

ZipCheck checkZipArchive(const std::filesystem::path& file) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) throw Error(file.string() + ": not a file");
  std::ifstream in(file, std::ios::binary);
  std::vector<unsigned char> data((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (in.bad()) throw Error(file.string() + ": cannot read");
  const Bytes b(file, std::move(data));
  std::vector<Entry> entries;
  try {
    entries = centralDirectory(b);
  } catch (const Error& e) {
    const std::string what = e.what();
    if (what.rfind(file.string(), 0) == 0) throw;
    throw Error(file.string() + ": " + what);
  }
  ZipCheck out;
  for (const Entry& e : entries) {
    if (b.u32(e.local_offset, "a local header") != kLocalSig)
      b.fail(fmt::format("entry '{}': no local header at byte {}", e.name, e.local_offset));
    const std::uint64_t data_at = e.local_offset + kLocalBytes +
                                  b.u16(e.local_offset + 26, "a local header") +
                                  b.u16(e.local_offset + 28, "a local header");
    const unsigned char* d = b.at(data_at, e.compressed, "an entry's data");
    if (e.method == 0) {
      if (e.compressed != e.size)
        b.fail(fmt::format("stored entry '{}' has {} bytes in the archive and {} stated", e.name,
                           e.compressed, e.size));
      const std::uint32_t crc = crcOf(d, e.size);
      if (crc != e.crc)
        b.fail(fmt::format("entry '{}' fails its CRC-32 check (stored {:08x}, computed {:08x})",
                           e.name, e.crc, crc));
    } else if (e.method == 8) {
      checkDeflated(b, e, d);
    } else {
      b.fail(
          fmt::format("entry '{}' uses compression method {} (expected 0 or 8)", e.name, e.method));
    }
    ++out.entries;
    out.bytes += e.size;
  }
  std::vector<std::pair<std::string, std::uint32_t>> named;
  for (const Entry& e : entries) {
    const std::size_t slash = e.name.find('/');
    named.emplace_back(slash == std::string::npos ? e.name : e.name.substr(slash + 1), e.crc);
  }
  std::sort(named.begin(), named.end());
  std::uint64_t h = 0xcbf29ce484222325ULL;  // FNV-1a, 64 bit
  const auto mix = [&h](unsigned char c) {
    h ^= c;
    h *= 0x100000001b3ULL;
  };
  for (const auto& [name, crc] : named) {
    for (const char c : name) mix(static_cast<unsigned char>(c));
    mix(0);
    for (int k = 0; k < 4; ++k) mix(static_cast<unsigned char>(crc >> (8 * k)));
  }
  out.content_id = h;
  return out;
}

}  // namespace rallies::io
