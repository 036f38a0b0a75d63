// HDF5 frame files: exact round trip, reads by index and by trigger time, and bad files.
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "event_test_util.hpp"
#include "rallies/core/error.hpp"
#include "rallies/io/hdf5_events.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/io/hdf5_tables.hpp"

namespace rallies::io::test {
namespace {

FrameFileInfo smallCamera() {
  FrameFileInfo info;
  info.width_px = 160;
  info.height_px = 120;
  info.bit_depth = 12;
  info.bayer_pattern = "GBRG";
  info.camera_name = "fi_a1";
  info.exposure_us = 1000;
  return info;
}

std::vector<std::uint16_t> randomFrame(const FrameFileInfo& info, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<int> v(0, (1 << info.bit_depth) - 1);
  std::vector<std::uint16_t> f(std::size_t(info.width_px) * info.height_px);
  for (auto& x : f) x = std::uint16_t(v(rng));
  return f;
}

std::string readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class FrameFiles : public EventFiles {};

// The HDF5 writers store no modification times, so a file's bytes depend on its content only
// (HDF5 keeps object times to the second by default: the two writes are 1.1 s apart).
TEST(Hdf5Bytes, TheSameContentGivesTheSameBytes) {
  const fs::path dir = fs::path(::testing::TempDir()) / "rallies_hdf5_bytes";
  fs::remove_all(dir);
  const auto events = randomEvents(5000, 1'000'000, 20'000, kEvk4, 3);
  const FrameFileInfo info = smallCamera();
  Table table;
  table.columns = {"t_us", "x_px"};
  table.values = {1, 2, 3, 4};
  const auto writeAll = [&](const fs::path& d) {
    fs::create_directories(d);
    {
      Hdf5EventWriter w(d / "e.hdf5", kEvk4, {{"serial_number", "7"}});
      w.write(events);
      w.close();
    }
    {
      Hdf5FrameWriter w(d / "f.h5", info);
      w.write(1000, randomFrame(info, 1));
      w.close();
    }
    writeTables(d / "labels.h5", {{"cameras/ev_a1", table}});
  };
  writeAll(dir / "a");
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  writeAll(dir / "b");
  for (const char* name : {"e.hdf5", "f.h5", "labels.h5"}) {
    const std::string a = readBytes(dir / "a" / name), b = readBytes(dir / "b" / name);
    EXPECT_FALSE(a.empty()) << name;
    EXPECT_TRUE(a == b) << name << " differs between two writes of the same content";
  }
  if (!HasFailure()) fs::remove_all(dir);
}

TEST_F(FrameFiles, WriteThenReadIsExact) {
  const FrameFileInfo info = smallCamera();
  const fs::path file = path("frames.h5");
  std::vector<std::vector<std::uint16_t>> frames;
  std::vector<TimeUs> triggers;
  {
    Hdf5FrameWriter w(file, info);
    for (int k = 0; k < 6; ++k) {
      frames.push_back(randomFrame(info, std::uint64_t(k)));
      triggers.push_back(5'000'000'000 + 5000 * k);
      w.write(triggers.back(), frames.back());
    }
    EXPECT_EQ(w.framesWritten(), 6u);
    w.close();
  }
  const Hdf5FrameReader r(file);
  EXPECT_EQ(r.frameCount(), 6u);
  EXPECT_EQ(r.info().width_px, 160);
  EXPECT_EQ(r.info().height_px, 120);
  EXPECT_EQ(r.info().bit_depth, 12);
  EXPECT_EQ(r.info().bayer_pattern, "GBRG");
  EXPECT_EQ(r.info().camera_name, "fi_a1");
  EXPECT_EQ(r.info().exposure_us, 1000.0);
  EXPECT_EQ(r.triggerTimes(), triggers);
  // By index, in any order.
  for (const std::uint64_t k : {3u, 0u, 5u, 1u, 4u, 2u}) EXPECT_EQ(r.readFrame(k), frames[k]);
  // By trigger time.
  EXPECT_EQ(r.readFrameAt(5'000'015'000), frames[3]);
  EXPECT_EQ(r.findFrame(5'000'025'000), std::optional<std::uint64_t>(5));
  EXPECT_FALSE(r.findFrame(5'000'025'001));
  EXPECT_EQ(r.lowerBound(5'000'007'000), 2u);
  EXPECT_EQ(r.lowerBound(0), 0u);
  EXPECT_EQ(r.lowerBound(6'000'000'000), 6u);
  // Into a caller's buffer.
  std::vector<std::uint16_t> buf(160 * 120);
  r.readFrame(4, buf);
  EXPECT_EQ(buf, frames[4]);
  EXPECT_NE(errorOf([&] { (void)r.readFrame(6); }).find("frame 6 does not exist (6 frames)"),
            std::string::npos);
  EXPECT_NE(errorOf([&] { (void)r.readFrameAt(42); }).find("no frame triggered at 42 us"),
            std::string::npos);
  // A region of a frame, across chunk boundaries, into a buffer whose other pixels stay as they
  // were.
  std::vector<std::uint16_t> part(160 * 120, 7);
  r.readRegion(2, 13, 30, 101, 71, part);
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 160; ++x) {
      const std::size_t i = std::size_t(y) * 160 + x;
      const bool inside = y >= 30 && y < 71 && x >= 13 && x < 101;
      ASSERT_EQ(part[i], inside ? frames[2][i] : 7) << x << "," << y;
    }
  }
  EXPECT_NE(errorOf([&] {
              r.readRegion(2, 0, 100, 160, 121, part);
            }).find("region [0, 160) x [100, 121)"),
            std::string::npos);
}

TEST_F(FrameFiles, EightBitFramesAndAnEmptyFile) {
  FrameFileInfo info = smallCamera();
  info.bit_depth = 8;
  info.bayer_pattern = "RGGB";
  const fs::path file = path("frames8.h5");
  const auto f = randomFrame(info, 9);
  {
    Hdf5FrameWriter w(file, info, {.deflate_level = 0, .shuffle = false});
    w.write(-20, f);
    w.write(-10, f);
  }  // closed by the destructor
  const Hdf5FrameReader r(file);
  EXPECT_EQ(r.info().bit_depth, 8);
  EXPECT_EQ(r.readFrameAt(-10), f);

  const fs::path empty = path("empty.h5");
  Hdf5FrameWriter(empty, smallCamera()).close();
  const Hdf5FrameReader re(empty);
  EXPECT_EQ(re.frameCount(), 0u);
  EXPECT_EQ(re.lowerBound(0), 0u);
}

TEST_F(FrameFiles, TheWriterRejectsBadFrames) {
  const FrameFileInfo info = smallCamera();
  Hdf5FrameWriter w(path("w.h5"), info);
  const auto f = randomFrame(info, 1);
  w.write(100, f);
  EXPECT_NE(errorOf([&] { w.write(100, f); }).find("trigger time 100 us is not after"),
            std::string::npos);
  EXPECT_NE(errorOf([&] {
              w.write(200, std::span(f).first(100));
            }).find("has 100 values, expected 160x120 = 19200"),
            std::string::npos);
  auto hot = f;
  hot[160 * 3 + 7] = 4096;
  EXPECT_NE(
      errorOf([&] { w.write(200, hot); }).find("value 4096 at (x 7, y 3) does not fit 12 bits"),
      std::string::npos);
  w.write(200, f);  // still usable
  EXPECT_EQ(w.framesWritten(), 2u);
  w.close();
  EXPECT_NE(errorOf([&] { w.write(300, f); }).find("write after close"), std::string::npos);

  FrameFileInfo bad = info;
  bad.bayer_pattern = "RGBG";
  EXPECT_NE(errorOf([&] { Hdf5FrameWriter(path("b.h5"), bad); }).find("unknown Bayer pattern"),
            std::string::npos);
  bad = info;
  bad.width_px = 0;
  EXPECT_NE(errorOf([&] { Hdf5FrameWriter(path("b.h5"), bad); }).find("bad frame size 0x120"),
            std::string::npos);
  bad = info;
  bad.bit_depth = 17;
  EXPECT_NE(errorOf([&] { Hdf5FrameWriter(path("b.h5"), bad); }).find("bad bit depth 17"),
            std::string::npos);
}

TEST_F(FrameFiles, BadFilesGiveClearErrors) {
  // Missing, not HDF5, truncated.
  EXPECT_NE(errorOf([&] { Hdf5FrameReader r(path("none.h5")); }).find("cannot read"),
            std::string::npos);
  const fs::path text = writeFile("text.h5", "not a frame file\n");
  EXPECT_NE(errorOf([&] { Hdf5FrameReader r(text); }).find("text.h5: not an HDF5 file"),
            std::string::npos);
  const FrameFileInfo info = smallCamera();
  const fs::path good = path("good.h5");
  {
    Hdf5FrameWriter w(good, info);
    for (int k = 0; k < 3; ++k) w.write(k, randomFrame(info, std::uint64_t(k)));
  }
  const std::string bytes = readBytes(good);
  const fs::path cut = writeFile("cut.h5", bytes.substr(0, bytes.size() / 2));
  EXPECT_NE(errorOf([&] {
              Hdf5FrameReader r(cut);
              for (std::uint64_t k = 0; k < r.frameCount(); ++k) (void)r.readFrame(k);
            }).find("cut.h5: "),
            std::string::npos);

  // An HDF5 file of another kind: no /frames.
  const fs::path events = path("events.hdf5");
  Hdf5EventWriter(events, SensorGeometry{160, 120}).close();
  EXPECT_NE(errorOf([&] { Hdf5FrameReader r(events); }).find("no /frames dataset"),
            std::string::npos);

  // Attributes that disagree with the shape of /frames: the stored width 160 (int32) becomes
  // 161. The attribute's value is the first 0xA0 0x00 0x00 0x00 after its name.
  std::string patched = bytes;
  const std::size_t name = patched.find(std::string("width\0", 6));
  ASSERT_NE(name, std::string::npos);
  const std::size_t value = patched.find(std::string("\xA0\x00\x00\x00", 4), name);
  ASSERT_NE(value, std::string::npos);
  patched[value] = '\xA1';
  const fs::path shape = writeFile("shape.h5", patched);
  EXPECT_NE(errorOf([&] {
              Hdf5FrameReader r(shape);
            }).find("/frames has shape [3, 120, 160], but the attributes give 161x120"),
            std::string::npos);

  // /frames renamed: the dataset is missing.
  patched = bytes;
  const std::size_t link = patched.find(std::string("frames\0", 7));
  ASSERT_NE(link, std::string::npos);
  patched[link + 5] = 'z';
  const fs::path renamed = writeFile("renamed.h5", patched);
  EXPECT_NE(errorOf([&] { Hdf5FrameReader r(renamed); }).find("no /frames dataset"),
            std::string::npos);
  // Every error above closed what it had opened.
  EXPECT_EQ(openHdf5Objects(), 0);
}

}  // namespace
}  // namespace rallies::io::test
