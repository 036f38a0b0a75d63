// The reader of binary event crops (io): bit order, round trip, malformed files, the real set.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "rallies/eval/crop_stats.hpp"
#include "rallies/io/event_crops.hpp"
#include "rallies/test_support/error_of.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::io {
namespace {

namespace fs = std::filesystem;
using test_support::errorOf;

class CropFiles : public ::testing::Test {
 protected:
  void writeBin(const std::vector<std::uint8_t>& bytes) {
    std::ofstream(dir_ / "crops.bin", std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  }
  void writeGt(const std::string& text) { std::ofstream(dir_ / "gt.csv") << text; }
  test_support::TempDir tmp_{"crops"};
  fs::path dir_ = tmp_.path();
};

TEST_F(CropFiles, BitsArePackedMostSignificantFirst) {
  std::vector<std::uint8_t> bytes(2 * kCropBytes, 0);
  bytes[2 * 8 + 1] = 0x40;                // frame 0: row 2, column 9 (byte 1 of the row, bit 6)
  bytes[kCropBytes + 63 * 8 + 7] = 0x01;  // frame 1: row 63, column 63
  bytes[kCropBytes] = 0x80;               // frame 1: row 0, column 0
  writeBin(bytes);
  writeGt("index,x,y\n0,31.0000,31.0000\n1,35.5,28.25\r\n");
  const auto crops = readEventCrops(dir_);
  ASSERT_EQ(crops.size(), 2u);
  EXPECT_EQ(crops[0].count(), 1);
  EXPECT_TRUE(crops[0].at(9, 2));
  EXPECT_EQ(crops[1].count(), 2);
  EXPECT_TRUE(crops[1].at(63, 63));
  EXPECT_TRUE(crops[1].at(0, 0));
  EXPECT_EQ(crops[1].centre_px, Vec2(35.5, 28.25));
}

TEST(EventCrop, TheCentroidIsTheMeanActivePixel) {
  EventCrop c;
  EXPECT_FALSE(c.centroid().has_value());
  c.set(1, 2);
  c.set(3, 4);
  c.set(5, 9);
  const auto m = c.centroid();
  ASSERT_TRUE(m.has_value());
  EXPECT_DOUBLE_EQ(m->x(), 3.0);  // columns
  EXPECT_DOUBLE_EQ(m->y(), 5.0);  // rows
}

TEST_F(CropFiles, WriteThenReadIsExact) {
  std::vector<EventCrop> crops(3);
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < 50 * (i + 1); ++k) crops[i].set((k * 7 + i) % 64, (k * 13) % 64);
    crops[i].centre_px = Vec2(30.25 + i, 32.5 - i);
  }
  writeEventCrops(dir_ / "out", crops);
  EXPECT_EQ(fs::file_size(dir_ / "out" / "crops.bin"), 3 * kCropBytes);
  const auto back = readEventCrops(dir_ / "out");
  ASSERT_EQ(back.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_EQ(back[i].active, crops[i].active);
    EXPECT_EQ(back[i].centre_px, crops[i].centre_px);
  }
}

TEST_F(CropFiles, ErrorsNameTheProblem) {
  // Truncated: not a whole number of frames.
  writeBin(std::vector<std::uint8_t>(kCropBytes + 100, 0));
  writeGt("index,x,y\n0,1,2\n1,3,4\n");
  std::string e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("crops.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("612 bytes"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;

  writeBin(std::vector<std::uint8_t>(2 * kCropBytes, 0));
  writeGt("index,x,y\n0,1,2\n1,3\n");
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("gt.csv:3"), std::string::npos) << e;
  EXPECT_NE(e.find("2 fields"), std::string::npos) << e;

  writeGt("index,x,y\n0,1,2\n1,3,nope\n");
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("gt.csv:3: y"), std::string::npos) << e;
  EXPECT_NE(e.find("nope"), std::string::npos) << e;

  writeGt("index,x,y\n0,1,2\n2,3,4\n");
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("out of order"), std::string::npos) << e;

  writeGt("index,x,y\n0,1,2\n");
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("1 labels for 2 frames"), std::string::npos) << e;

  writeGt("index,x,y\n0,1,2\n1,3,4\n2,5,6\n");
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("more labels than"), std::string::npos) << e;

  for (const char* bad : {"1e300", "-500", "80"}) {
    writeGt(std::string("index,x,y\n0,1,2\n1,") + bad + ",4\n");
    e = errorOf([&] { (void)readEventCrops(dir_); });
    EXPECT_NE(e.find("gt.csv:3: label (" + std::string(bad) + ", 4) lies outside the 64 x 64 crop"),
              std::string::npos)
        << e;
  }

  writeGt("i,x,y\n0,1,2\n1,3,4\n");
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("gt.csv:1: expected the header"), std::string::npos) << e;

  fs::remove(dir_ / "crops.bin");
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("cannot read"), std::string::npos) << e;
  fs::create_directory(dir_ / "crops.bin");  // a folder in its place
  e = errorOf([&] { (void)readEventCrops(dir_); });
  EXPECT_NE(e.find("cannot read '" + (dir_ / "crops.bin").string()), std::string::npos) << e;
  fs::remove(dir_ / "crops.bin");
}

TEST(RealCrops, TheSharedSetReads) {
  const fs::path dir = fs::path(RALLIES_SHARED_DIR) / "data" / "real" / "tuebingen-event-crops";
  if (!fs::exists(dir / "crops.bin")) {
    GTEST_SKIP() << "real event crops not found at " << dir.string()
                 << " (shared data missing); skipping";
  }
  const auto crops = readEventCrops(dir);
  EXPECT_EQ(crops.size(), 3785u);
  EXPECT_EQ(crops.front().centre_px, Vec2(31, 31));  // the first label of a recording
  std::vector<eval::CropStats> stats;
  for (const auto& c : crops) stats.push_back(eval::cropStats(c));
  const auto s = eval::summarise(stats);
  EXPECT_NEAR(s.active_px.median, 112, 5);  // the set's documented median
}

}  // namespace
}  // namespace rallies::io
