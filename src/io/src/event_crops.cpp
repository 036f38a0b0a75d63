#include "rallies/io/event_crops.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "rallies/core/error.hpp"

namespace rallies::io {

int EventCrop::count() const {
  int n = 0;
  for (const auto a : active) n += a != 0;
  return n;
}

std::optional<Vec2> EventCrop::centroid() const {
  double sx = 0, sy = 0;
  int n = 0;
  for (int r = 0; r < kCropSizePx; ++r)
    for (int c = 0; c < kCropSizePx; ++c)
      if (at(c, r)) {
        sx += c;
        sy += r;
        ++n;
      }
  if (n == 0) return std::nullopt;
  return Vec2(sx / n, sy / n);
}

void unpackCrop(const std::uint8_t* bytes, EventCrop& crop) {
  for (std::size_t i = 0; i < kCropPixels; ++i) {
    crop.active[i] = std::uint8_t((bytes[i / 8] >> (7 - i % 8)) & 1u);
  }
}

void packCrop(const EventCrop& crop, std::uint8_t* bytes) {
  for (std::size_t b = 0; b < kCropBytes; ++b) bytes[b] = 0;
  for (std::size_t i = 0; i < kCropPixels; ++i) {
    if (crop.active[i]) bytes[i / 8] = std::uint8_t(bytes[i / 8] | (1u << (7 - i % 8)));
  }
}

namespace {

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.pop_back();
  std::size_t start = 0;
  while (start < s.size() && (s[start] == ' ' || s[start] == '\t')) ++start;
  return s.substr(start);
}

double parseNumber(const std::string& field, const std::string& where, const char* what) {
  const std::string s = trimmed(field);
  double v = 0;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  const auto [ptr, ec] = std::from_chars(b, e, v);
  if (ec != std::errc() || ptr != e || b == e || !std::isfinite(v)) {
    throw Error(where + ": " + what + ": expected a finite number, got '" + field + "'");
  }
  return v;
}

std::vector<std::string> splitCommas(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream is(line);
  while (std::getline(is, cur, ',')) out.push_back(cur);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

}  // namespace

std::vector<EventCrop> readEventCrops(const std::filesystem::path& dir) {
  const auto bin = dir / "crops.bin";
  const auto csv = dir / "gt.csv";
  std::ifstream in(bin, std::ios::binary);
  if (!in || std::filesystem::is_directory(bin))
    throw Error("cannot read '" + bin.string() + "' (is this an event-crop folder?)");
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                  std::istreambuf_iterator<char>());
  if (bytes.empty()) throw Error(bin.string() + ": empty, expected 512-byte frames");
  if (bytes.size() % kCropBytes != 0) {
    throw Error(bin.string() + ": " + std::to_string(bytes.size()) +
                " bytes is not a whole number of 512-byte frames (" +
                std::to_string(bytes.size() / kCropBytes) + " frames and " +
                std::to_string(bytes.size() % kCropBytes) + " bytes left over: truncated?)");
  }
  const std::size_t frames = bytes.size() / kCropBytes;
  std::vector<EventCrop> crops(frames);
  for (std::size_t i = 0; i < frames; ++i) unpackCrop(&bytes[i * kCropBytes], crops[i]);

  std::ifstream gt(csv);
  if (!gt || std::filesystem::is_directory(csv)) throw Error("cannot read '" + csv.string() + "'");
  std::string line;
  int line_no = 0;
  std::size_t labels = 0;
  while (std::getline(gt, line)) {
    ++line_no;
    const std::string where = csv.string() + ":" + std::to_string(line_no);
    if (line_no == 1) {
      if (trimmed(line) != "index,x,y") {
        throw Error(where + ": expected the header 'index,x,y', got '" + trimmed(line) + "'");
      }
      continue;
    }
    if (trimmed(line).empty()) continue;
    const auto cols = splitCommas(line);
    if (cols.size() != 3) {
      throw Error(where + ": expected 'index,x,y', got " + std::to_string(cols.size()) + " fields");
    }
    const double index = parseNumber(cols[0], where, "index");
    if (index != double(labels)) {
      throw Error(where + ": index " + trimmed(cols[0]) + " out of order, expected " +
                  std::to_string(labels));
    }
    if (labels >= frames) {
      throw Error(where + ": more labels than the " + std::to_string(frames) + " frames of " +
                  bin.string());
    }
    const Vec2 c(parseNumber(cols[1], where, "x"), parseNumber(cols[2], where, "y"));
    // The ball's centre lies in its crop (pixel indices 0 to 63; a margin of one radius).
    if (c.x() < -8 || c.y() < -8 || c.x() > kCropSizePx + 8 || c.y() > kCropSizePx + 8)
      throw Error(where + ": label (" + trimmed(cols[1]) + ", " + trimmed(cols[2]) +
                  ") lies outside the 64 x 64 crop");
    crops[labels].centre_px = c;
    ++labels;
  }
  if (line_no == 0) throw Error(csv.string() + ": empty, expected the header 'index,x,y'");
  if (labels != frames) {
    throw Error(csv.string() + ": " + std::to_string(labels) + " labels for " +
                std::to_string(frames) + " frames in " + bin.string());
  }
  return crops;
}

void writeEventCrops(const std::filesystem::path& dir, const std::vector<EventCrop>& crops) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw Error("cannot create '" + dir.string() + "': " + ec.message());
  const auto bin = dir / "crops.bin";
  const auto csv = dir / "gt.csv";
  std::ofstream out(bin, std::ios::binary);
  if (!out) throw Error("cannot write '" + bin.string() + "'");
  std::array<std::uint8_t, kCropBytes> buf{};
  for (const auto& c : crops) {
    packCrop(c, buf.data());
    out.write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size()));
  }
  std::ofstream gt(csv);
  if (!gt) throw Error("cannot write '" + csv.string() + "'");
  gt << "index,x,y\n";
  char text[96];
  for (std::size_t i = 0; i < crops.size(); ++i) {
    std::snprintf(text, sizeof(text), "%zu,%.4f,%.4f\n", i, crops[i].centre_px.x(),
                  crops[i].centre_px.y());
    gt << text;
  }
  if (!out || !gt) throw Error("cannot write the crops to '" + dir.string() + "'");
}

}  // namespace rallies::io
