// The rig top view: footprints on the table plane and a picture that shows the rig.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "rallies/core/error.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/core/table.hpp"
#include "rallies/viz/rig_view.hpp"

namespace rallies::viz {
namespace {

bool same(Color a, Color b) {
  return a.r == b.r && a.g == b.g && a.b == b.b;
}

CameraModel downCamera(const Vec3& position, const Vec3& target) {
  CameraModel c;
  c.name = "down";
  c.kind = CameraKind::Event;
  c.width_px = 1000;
  c.height_px = 500;
  c.fx_px = c.fy_px = 500;
  c.cx_px = 500;
  c.cy_px = 250;
  c.world_from_camera = lookAt(position, target, Vec3::UnitX());
  return c;
}

TEST(Footprint, StraightDownCameraSeesARectangle) {
  // 2 m above the table looking straight down: the image (2 x 1 in normalised units) covers
  // 4 m x 2 m of the plane, with the image's up along world +x.
  const CameraModel c = downCamera(Vec3(0.5, -0.2, 2.0), Vec3(0.5, -0.2, 0.0));
  const auto fp = footprintOnTable(c, 8.0, 4);
  ASSERT_EQ(fp.size(), 16u);
  double max_dx = 0;
  double max_dy = 0;
  for (const Vec2& p : fp) {
    max_dx = std::max(max_dx, std::abs(p.x() - 0.5));
    max_dy = std::max(max_dy, std::abs(p.y() + 0.2));
  }
  EXPECT_NEAR(max_dx, 1.0, 1e-9);  // image height 500 px = 1 normalised unit
  EXPECT_NEAR(max_dy, 2.0, 1e-9);
  // The corners come first on each edge, in order around the image.
  for (std::size_t i = 0; i < 16; i += 4) {
    EXPECT_NEAR(std::abs(fp[i].x() - 0.5), 1.0, 1e-9);
    EXPECT_NEAR(std::abs(fp[i].y() + 0.2), 2.0, 1e-9);
  }
}

TEST(Footprint, RaysAboveTheHorizonAreCut) {
  // Looking level: the upper half of the image never meets the plane.
  CameraModel level = downCamera(Vec3(0, 0, 1.5), Vec3(0, 0, 0));
  level.world_from_camera = lookAt(Vec3(0, 0, 1.5), Vec3(5, 0, 1.5));
  const auto fp = footprintOnTable(level, 6.0, 8);
  ASSERT_FALSE(fp.empty());
  for (const Vec2& p : fp) EXPECT_LE(p.norm(), 6.0 + 1e-9);
  int cut = 0;
  for (const Vec2& p : fp) cut += std::abs(p.norm() - 6.0) < 1e-9;
  EXPECT_GE(cut, 8);  // at least the top edge
  EXPECT_THROW(footprintOnTable(level, 0.0), Error);
}

TEST(RigView, DrawsTheShippedRig) {
  const Rig rig = loadRig(std::string(RALLIES_SOURCE_DIR) + "/configs/lab_a.yaml");
  const Coverage cov = computeCoverage(rig, 0.2, 10.0);
  const RigViewOptions opt;
  const Canvas img = drawRigTopView(rig, cov, opt);
  ASSERT_EQ(img.width(), opt.width_px);
  ASSERT_EQ(img.height(), opt.height_px);
  std::set<int> colours;
  int non_white = 0;
  for (int y = 0; y < img.height(); y += 2) {
    for (int x = 0; x < img.width(); x += 2) {
      const Color p = img.pixel(x, y);
      colours.insert(p.r << 16 | p.g << 8 | p.b);
      non_white += !same(p, colors::kWhite);
    }
  }
  EXPECT_GT(colours.size(), 20u);
  EXPECT_GT(non_white, img.width() * img.height() / 4 / 10);

  const PlotFrame frame = rigTopViewFrame(rig, opt);
  // Each camera's dot sits at its position: event green, frame pink (events are drawn on top).
  for (const auto& c : rig.cameras) {
    const Vec2 px = frame.toPx(c.world_from_camera.t.head<2>());
    const Color p = img.pixel(int(std::lround(px.x())), int(std::lround(px.y())));
    const bool shared_mount = [&] {
      for (const auto& o : rig.cameras) {
        if (&o != &c &&
            (o.world_from_camera.t.head<2>() - c.world_from_camera.t.head<2>()).norm() < 0.05) {
          return true;
        }
      }
      return false;
    }();
    if (c.kind == CameraKind::Event) {
      EXPECT_TRUE(same(p, colors::kGreen)) << c.name;
    } else if (!shared_mount) {
      EXPECT_TRUE(same(p, colors::kPink)) << c.name;
    }
  }
  // Between coverage cells the table shows its blue.
  const TableGeometry table;
  int blue = 0;
  const Vec2 a = frame.toPx(-table.halfLength(), table.halfWidth());
  const Vec2 b = frame.toPx(table.halfLength(), -table.halfWidth());
  for (int y = int(a.y()) + 3; y < int(b.y()) - 3; ++y) {
    for (int x = int(a.x()) + 3; x < int(b.x()) - 3; ++x)
      blue += same(img.pixel(x, y), colors::kTableBlue);
  }
  EXPECT_GT(blue, 1000);
  // Outside the plot area (the right margin, below the legend) stays white.
  EXPECT_TRUE(same(img.pixel(img.width() - 5, img.height() - 5), colors::kWhite));
}

TEST(RigView, CoverageColoursFollowTheCounts) {
  // One camera: every covered cell shows the colour for "1"; an empty coverage draws no cells.
  Rig rig;
  rig.name = "single";
  CameraModel c = downCamera(Vec3(0, 0, 4.0), Vec3(0, 0, 0));
  c.world_from_camera = lookAt(Vec3(0, -1, 4.0), Vec3(0, 0, 0));
  rig.cameras.push_back(c);
  const Coverage cov = computeCoverage(rig, 0.25, 0.0);
  const Canvas with = drawRigTopView(rig, cov);
  const Canvas without = drawRigTopView(rig, Coverage{});
  int differ = 0;
  for (int y = 0; y < with.height(); y += 3) {
    for (int x = 0; x < with.width(); x += 3)
      differ += !same(with.pixel(x, y), without.pixel(x, y));
  }
  EXPECT_GT(differ, 500);
}

}  // namespace
}  // namespace rallies::viz
