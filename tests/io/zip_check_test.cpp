// ZIP archive check: archives built here byte by byte (stored and deflated entries, with and
// without ZIP64 records) pass; a flipped data byte, a truncation, or a damaged directory is an
// error naming the file and the entry, never a crash; the shipped models pass.
#include "rallies/io/zip_check.hpp"

#include <zlib.h>

#include <random>

#include "event_test_util.hpp"

namespace rallies::io::test {
namespace {

void put16(std::string& s, unsigned v) {
  s += char(v & 0xFF);
  s += char((v >> 8) & 0xFF);
}
void put32(std::string& s, std::uint32_t v) {
  put16(s, v & 0xFFFF);
  put16(s, v >> 16);
}
void put64(std::string& s, std::uint64_t v) {
  put32(s, std::uint32_t(v));
  put32(s, std::uint32_t(v >> 32));
}

std::string rawDeflate(const std::string& data) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 9, Z_DEFLATED, -MAX_WBITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&z, uLong(data.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = uInt(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = uInt(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

struct ZipEntry {
  std::string name, data;
  bool deflate = false;
};

// A ZIP archive as the format describes it; `zip64` adds the ZIP64 end record and locator and
// gives every entry its sizes and offset in a ZIP64 extra field, as large archives do.
std::string zipOf(const std::vector<ZipEntry>& entries, bool zip64) {
  std::string out, dir;
  for (const ZipEntry& e : entries) {
    const std::string body = e.deflate ? rawDeflate(e.data) : e.data;
    const auto crc =
        std::uint32_t(crc32(0, reinterpret_cast<const Bytef*>(e.data.data()), uInt(e.data.size())));
    const auto offset = std::uint32_t(out.size());
    put32(out, 0x04034b50);
    put16(out, 20);
    put16(out, 0);
    put16(out, e.deflate ? 8 : 0);
    put32(out, 0);  // time, date
    put32(out, crc);
    put32(out, std::uint32_t(body.size()));
    put32(out, std::uint32_t(e.data.size()));
    put16(out, unsigned(e.name.size()));
    put16(out, 3);  // extra: padding, as LibTorch aligns its data
    out += e.name + "\xFF\xFF\xFF" + body;

    std::string extra;
    if (zip64) {
      put16(extra, 0x0001);
      put16(extra, 24);
      put64(extra, e.data.size());
      put64(extra, body.size());
      put64(extra, offset);
    }
    put32(dir, 0x02014b50);
    put16(dir, 45);
    put16(dir, 45);
    put16(dir, 0);
    put16(dir, e.deflate ? 8 : 0);
    put32(dir, 0);
    put32(dir, crc);
    put32(dir, zip64 ? 0xFFFFFFFFu : std::uint32_t(body.size()));
    put32(dir, zip64 ? 0xFFFFFFFFu : std::uint32_t(e.data.size()));
    put16(dir, unsigned(e.name.size()));
    put16(dir, unsigned(extra.size()));
    put16(dir, 0);  // comment
    put16(dir, 0);  // disk
    put16(dir, 0);
    put32(dir, 0);
    put32(dir, zip64 ? 0xFFFFFFFFu : offset);
    dir += e.name + extra;
  }
  const std::uint64_t dir_offset = out.size();
  out += dir;
  if (zip64) {
    const std::uint64_t end64 = out.size();
    put32(out, 0x06064b50);
    put64(out, 44);
    put16(out, 45);
    put16(out, 45);
    put32(out, 0);
    put32(out, 0);
    put64(out, entries.size());
    put64(out, entries.size());
    put64(out, dir.size());
    put64(out, dir_offset);
    put32(out, 0x07064b50);
    put32(out, 0);
    put64(out, end64);
    put32(out, 1);
  }
  put32(out, 0x06054b50);
  put16(out, 0);
  put16(out, 0);
  put16(out, zip64 ? 0xFFFF : unsigned(entries.size()));
  put16(out, zip64 ? 0xFFFF : unsigned(entries.size()));
  put32(out, zip64 ? 0xFFFFFFFFu : std::uint32_t(dir.size()));
  put32(out, zip64 ? 0xFFFFFFFFu : std::uint32_t(dir_offset));
  put16(out, 0);
  return out;
}

std::vector<ZipEntry> sampleEntries() {
  std::string weights(4000, '\0');
  std::mt19937 rng(3);
  for (char& c : weights) c = char(rng() & 0xFF);
  std::string text;
  for (int i = 0; i < 200; ++i) text += "def forward(self, x):\n    return x\n";
  return {{"m/data/0", weights, false}, {"m/code/model.py", text, true}, {"m/version", "3\n"}};
}

class ZipArchives : public EventFiles {};

TEST_F(ZipArchives, WellFormedArchivesPass) {
  for (const bool zip64 : {false, true}) {
    const auto file = writeFile("ok.zip", zipOf(sampleEntries(), zip64));
    const ZipCheck c = checkZipArchive(file);
    EXPECT_EQ(c.entries, 3u) << "zip64 " << zip64;
    std::uint64_t bytes = 0;
    for (const auto& e : sampleEntries()) bytes += e.data.size();
    EXPECT_EQ(c.bytes, bytes) << "zip64 " << zip64;
  }
}

// The contents' fingerprint: the same under another top folder (a model saved under another
// name) and in another entry order; another entry's data change it.
TEST_F(ZipArchives, TheFingerprintIsOfTheContentsNotTheName) {
  const ZipCheck a = checkZipArchive(writeFile("a.zip", zipOf(sampleEntries(), false)));
  auto renamed = sampleEntries();
  for (auto& e : renamed) e.name = "other_name" + e.name.substr(1);
  std::swap(renamed[0], renamed[2]);
  const ZipCheck b = checkZipArchive(writeFile("b.zip", zipOf(renamed, true)));
  EXPECT_EQ(a.content_id, b.content_id);
  auto changed = sampleEntries();
  changed[0].data[17] = char(changed[0].data[17] ^ 1);
  const ZipCheck c = checkZipArchive(writeFile("c.zip", zipOf(changed, false)));
  EXPECT_NE(a.content_id, c.content_id);
}

TEST_F(ZipArchives, AFlippedDataByteNamesTheEntry) {
  const std::string good = zipOf(sampleEntries(), true);
  // The stored entry's data starts after its 30-byte header, 8-byte name and 3-byte extra.
  std::string bad = good;
  bad[30 + 8 + 3 + 1234] ^= 0x10;
  const auto file = writeFile("flip.zip", bad);
  const std::string msg = errorOf([&] { checkZipArchive(file); });
  EXPECT_NE(msg.find(file.string() + ": damaged archive: entry 'm/data/0' fails its CRC-32 check"),
            std::string::npos)
      << msg;
  // A flip in the deflated entry: it either fails to inflate or fails its CRC.
  std::string bad2 = good;
  const std::size_t deflated_at = 30 + 8 + 3 + 4000 + 30 + 15 + 3;
  bad2[deflated_at + 20] ^= 0x01;
  const auto file2 = writeFile("flip2.zip", bad2);
  const std::string msg2 = errorOf([&] { checkZipArchive(file2); });
  EXPECT_NE(msg2.find("damaged archive: entry 'm/code/model.py'"), std::string::npos) << msg2;
}

TEST_F(ZipArchives, NotAnArchiveOrTruncatedIsAnError) {
  const auto text = writeFile("text.pt", "not a model");
  EXPECT_NE(errorOf([&] { checkZipArchive(text); }).find("text.pt: not a ZIP archive"),
            std::string::npos);
  const std::string good = zipOf(sampleEntries(), false);
  const auto cut = writeFile("cut.zip", good.substr(0, good.size() - 5));
  EXPECT_NE(errorOf([&] { checkZipArchive(cut); }).find("cut.zip: not a ZIP archive"),
            std::string::npos);
  // Cut inside the data: the end record survives but points past the file.
  std::string head = good.substr(0, 2000) + good.substr(good.size() - 22);
  const auto cut2 = writeFile("cut2.zip", head);
  EXPECT_NE(errorOf([&] { checkZipArchive(cut2); }).find("cut2.zip: damaged archive"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { checkZipArchive(dir_); }).find("not a file"), std::string::npos);
  EXPECT_NE(errorOf([&] { checkZipArchive(path("missing.pt")); }).find("not a file"),
            std::string::npos);
}

TEST_F(ZipArchives, RandomDamageGivesAnErrorOrACleanPass) {
  // Any byte of any data entry changed is caught; a changed byte elsewhere (a name, the time, an
  // unused field) may pass; nothing crashes or reads out of bounds.
  const std::string good = zipOf(sampleEntries(), true);
  std::mt19937 rng(17);
  int caught = 0;
  for (int k = 0; k < 400; ++k) {
    std::string bad = good;
    const std::size_t at = rng() % bad.size();
    bad[at] = char(bad[at] ^ char(1 + rng() % 255));
    const auto file = writeFile("r.zip", bad);
    try {
      checkZipArchive(file);
    } catch (const Error& e) {
      ++caught;
      EXPECT_EQ(std::string(e.what()).find(file.string() + ": "), 0u) << e.what();
      continue;
    }
    const std::size_t data0 = 30 + 8 + 3;
    EXPECT_FALSE(at >= data0 && at < data0 + 4000)
        << "a flipped weight at byte " << at << " passed";
  }
  EXPECT_GT(caught, 300);
}

TEST(ShippedModels, PassTheArchiveCheck) {
  for (const char* name : {"ball_w025.pt", "real_crops_w025.pt"}) {
    const ZipCheck c = checkZipArchive(fs::path(RALLIES_SOURCE_DIR) / "models" / name);
    EXPECT_GT(c.entries, 100u) << name;
    EXPECT_GT(c.bytes, 1'000'000u) << name;
  }
}

}  // namespace
}  // namespace rallies::io::test
