// Canvas drawing, PNG output and the plot frame's mapping.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "rallies/core/error.hpp"
#include "rallies/test_support/temp_dir.hpp"
#include "rallies/viz/canvas.hpp"

namespace rallies::viz {
namespace {

bool same(Color a, Color b) {
  return a.r == b.r && a.g == b.g && a.b == b.b;
}

TEST(Canvas, StartsWithTheBackground) {
  const Canvas c(40, 30, colors::kLightGrey);
  EXPECT_EQ(c.width(), 40);
  EXPECT_EQ(c.height(), 30);
  for (int y = 0; y < 30; y += 7) {
    for (int x = 0; x < 40; x += 7) EXPECT_TRUE(same(c.pixel(x, y), colors::kLightGrey));
  }
  EXPECT_THROW((void)c.pixel(40, 0), Error);
  EXPECT_THROW(Canvas(0, 10), Error);
}

TEST(Canvas, FilledCircleColoursItsInsideOnly) {
  Canvas c(100, 80);
  c.circle(Vec2(40, 30), 10, colors::kRed, -1);
  int inside_red = 0;
  int inside = 0;
  for (int y = 0; y < 80; ++y) {
    for (int x = 0; x < 100; ++x) {
      const double r = std::hypot(x - 40.0, y - 30.0);
      const Color p = c.pixel(x, y);
      if (r < 8.5) {
        ++inside;
        inside_red += same(p, colors::kRed);
      } else if (r > 11.5) {
        EXPECT_TRUE(same(p, colors::kWhite)) << x << "," << y;
      }
    }
  }
  EXPECT_GT(inside, 200);
  EXPECT_EQ(inside_red, inside);
}

TEST(Canvas, LinesRectanglesAndPixels) {
  Canvas c(60, 60);
  c.line(Vec2(5, 30), Vec2(55, 30), colors::kBlue, 3);
  EXPECT_TRUE(same(c.pixel(30, 30), colors::kBlue));
  EXPECT_TRUE(same(c.pixel(30, 20), colors::kWhite));
  c.rect(Vec2(10, 40), Vec2(20, 50), colors::kGreen, -1);
  EXPECT_TRUE(same(c.pixel(15, 45), colors::kGreen));
  c.setPixel(2, 3, colors::kPink);
  EXPECT_TRUE(same(c.pixel(2, 3), colors::kPink));
  c.setPixel(-1, 500, colors::kPink);  // outside: ignored
  c.fillPolygon({Vec2(40, 5), Vec2(55, 5), Vec2(55, 20)}, colors::kOrange);
  EXPECT_TRUE(same(c.pixel(52, 8), colors::kOrange));
  EXPECT_TRUE(same(c.pixel(42, 18), colors::kWhite));
}

TEST(Canvas, PasteCopiesAndClips) {
  Canvas big(50, 50);
  const Canvas small(20, 20, colors::kBlack);
  big.paste(small, 40, -5);
  EXPECT_TRUE(same(big.pixel(45, 0), colors::kBlack));
  EXPECT_TRUE(same(big.pixel(45, 14), colors::kBlack));
  EXPECT_TRUE(same(big.pixel(45, 15), colors::kWhite));
  EXPECT_TRUE(same(big.pixel(39, 5), colors::kWhite));
}

TEST(Canvas, MagnifiedRepeatsEachPixelAndFillsWhatIsOff) {
  Canvas c(100, 80, colors::kBlack);
  c.setPixel(10, 20, colors::kRed);
  const Canvas m = c.magnified(8, 18, 6, 6, 3, colors::kBlue);
  EXPECT_EQ(m.width(), 18);
  EXPECT_EQ(m.height(), 18);
  for (int y = 0; y < 18; ++y)
    for (int x = 0; x < 18; ++x) {
      const bool red = x / 3 == 2 && y / 3 == 2;  // (10, 20) is the region's (2, 2)
      EXPECT_TRUE(same(m.pixel(x, y), red ? colors::kRed : colors::kBlack)) << x << ", " << y;
    }
  // A region over the corner: off the canvas is `outside`.
  const Canvas corner = c.magnified(-2, -1, 4, 4, 2, colors::kBlue);
  EXPECT_TRUE(same(corner.pixel(0, 0), colors::kBlue));
  EXPECT_TRUE(same(corner.pixel(3, 7), colors::kBlue));   // x -1
  EXPECT_TRUE(same(corner.pixel(4, 2), colors::kBlack));  // (0, 0)
  EXPECT_THROW((void)c.magnified(0, 0, 0, 4, 2, colors::kBlue), Error);
  EXPECT_THROW((void)c.magnified(0, 0, 4, 4, 0, colors::kBlue), Error);
}

TEST(Canvas, SavePngWritesAPng) {
  Canvas c(32, 16);
  c.circle(Vec2(16, 8), 5, colors::kGreen, -1);
  const test_support::TempDir tmp("viz");
  const auto file = tmp / "sub" / "canvas.png";  // savePng makes the folder
  c.savePng(file);
  std::ifstream in(file, std::ios::binary);
  ASSERT_TRUE(in.good());
  std::vector<unsigned char> head(8);
  in.read(reinterpret_cast<char*>(head.data()), 8);
  const std::vector<unsigned char> png = {0x89, 'P', 'N', 'G', 0x0D, 0x0A, 0x1A, 0x0A};
  EXPECT_EQ(head, png);
  EXPECT_GT(std::filesystem::file_size(file), 60u);
  EXPECT_THROW(c.savePng("/proc/rallies_cannot_write_here.png"), Error);
}

TEST(Blend, Endpoints) {
  EXPECT_TRUE(same(blend(colors::kBlack, colors::kWhite, 0), colors::kBlack));
  EXPECT_TRUE(same(blend(colors::kBlack, colors::kWhite, 1), colors::kWhite));
  EXPECT_TRUE(same(blend(colors::kBlack, colors::kWhite, 7), colors::kWhite));
  const Color mid = blend(Color{0, 100, 200}, Color{100, 200, 0}, 0.5);
  EXPECT_TRUE(same(mid, Color{50, 150, 100}));
}

TEST(PlotFrame, MapsCorners) {
  const PlotFrame f(50, 20, 400, 300, -2.0, 6.0, 1.0, 4.0);
  // y grows upwards: the data minimum is at the bottom of the area.
  EXPECT_LT((f.toPx(-2.0, 1.0) - Vec2(50, 320)).norm(), 1e-12);
  EXPECT_LT((f.toPx(6.0, 4.0) - Vec2(450, 20)).norm(), 1e-12);
  EXPECT_LT((f.toPx(-2.0, 4.0) - Vec2(50, 20)).norm(), 1e-12);
  EXPECT_LT((f.toPx(6.0, 1.0) - Vec2(450, 320)).norm(), 1e-12);
  EXPECT_LT((f.toPx(2.0, 2.5) - Vec2(250, 170)).norm(), 1e-12);
  EXPECT_DOUBLE_EQ(f.scaleX(), 50.0);
  EXPECT_THROW(PlotFrame(0, 0, 10, 10, 1, 1, 0, 1), Error);
}

TEST(PlotFrame, EqualAspectKeepsUnitsSquareAndDataInside) {
  const PlotFrame f = PlotFrame::equalAspect(0, 0, 400, 200, 0.0, 1.0, 0.0, 1.0);
  const Vec2 o = f.toPx(0, 0);
  const Vec2 ex = f.toPx(1, 0) - o;
  const Vec2 ey = f.toPx(0, 1) - o;
  EXPECT_NEAR(ex.norm(), ey.norm(), 1e-9);
  EXPECT_NEAR(ex.norm(), 200.0, 1e-9);
  // The data square is centred horizontally.
  EXPECT_NEAR(f.toPx(0.5, 0.5).x(), 200.0, 1e-9);
  EXPECT_NEAR(f.toPx(0.5, 0.5).y(), 100.0, 1e-9);
}

TEST(NiceStep, OneTwoFive) {
  EXPECT_DOUBLE_EQ(niceStep(10.0, 5), 2.0);
  EXPECT_DOUBLE_EQ(niceStep(7.0, 6), 2.0);
  EXPECT_DOUBLE_EQ(niceStep(0.3, 6), 0.05);
  EXPECT_DOUBLE_EQ(niceStep(100.0, 10), 10.0);
}

}  // namespace
}  // namespace rallies::viz
