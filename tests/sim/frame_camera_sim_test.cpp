// Frame (APS) cameras: Bayer mosaic, noise, quantisation and motion blur.
#include <algorithm>
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "rallies/core/error.hpp"
#include "rallies/sim/frame_camera_sim.hpp"

namespace rallies::sim {
namespace {

/// A small frame camera 1.5 m above the table, looking straight down.
CameraModel frameCamera(const std::string& pattern = "RGGB") {
  CameraModel c;
  c.name = "frame_test";
  c.kind = CameraKind::Frame;
  c.width_px = 160;
  c.height_px = 120;
  c.fx_px = c.fy_px = 200;
  c.cx_px = 80;
  c.cy_px = 60;
  c.world_from_camera = lookAt(Vec3(0, 0, 1.5), Vec3(0, 0, 0), Vec3::UnitX());
  c.frame_rate_hz = 200;
  c.exposure_us = 1000;
  c.bayer_pattern = pattern;
  return c;
}

/// A flat, untextured floor of one colour that fills the image.
std::vector<Primitive> uniformFloor(const Vec3& rgb) {
  return {disc(Vec3::Zero(), Vec3::UnitZ(), 20.0, rgb)};
}

FrameCameraSimOptions noiseless() {
  FrameCameraSimOptions o;
  o.shot_noise = false;
  o.read_noise_dn = 0;
  return o;
}

/// Shaded colour of the uniform floor.
Vec3 floorColour(const Vec3& rgb, const LabLook& look) {
  Hit h;
  h.n = Vec3::UnitZ();
  h.rgb = rgb;
  return shade(h, look);
}

TEST(FrameCamera, UniformColourGivesTheRightValueAtEachSite) {
  const LabLook look = labLook('A');
  const Vec3 albedo(0.6, 0.3, 0.1);
  const Vec3 lin = floorColour(albedo, look);
  const Rally empty;
  const DynamicScene scene(empty, {}, look);
  for (const std::string pattern : {"RGGB", "GBRG", "BGGR", "GRBG"}) {
    const CameraRenderer r(frameCamera(pattern), uniformFloor(albedo), look);
    for (const int bits : {12, 8}) {
      FrameCameraSimOptions o = noiseless();
      o.bit_depth = bits;
      const auto raw = renderBayerFrame(r, scene, 0.0, o, 1);
      ASSERT_EQ(raw.size(), 160u * 120u);
      const double black = bits == 12 ? 64.0 : 4.0;
      const double range = (bits == 12 ? 4095.0 : 255.0) - black;
      EXPECT_EQ(blackLevelDn(o), black);
      const auto ch = bayerChannels(pattern);
      for (int y = 0; y < 120; ++y) {
        for (int x = 0; x < 160; ++x) {
          const int c = ch[std::size_t(2 * (y & 1) + (x & 1))];
          const auto expected = std::uint16_t(std::lround(black + lin[c] * range));
          ASSERT_EQ(raw[std::size_t(y) * 160 + x], expected)
              << pattern << " " << bits << " bits at (" << x << ", " << y << ")";
        }
      }
      // Top-left cell: the pattern's letters in reading order.
      const auto letter = [&](int x, int y) {
        const std::uint16_t v = raw[std::size_t(y) * 160 + x];
        for (int c = 0; c < 3; ++c) {
          if (v == std::uint16_t(std::lround(black + lin[c] * range))) return "RGB"[c];
        }
        return '?';
      };
      EXPECT_EQ(std::string({letter(0, 0), letter(1, 0), letter(0, 1), letter(1, 1)}), pattern);
      // Bilinear demosaicing of a uniform mosaic is uniform.
      const auto rgb8 = debayerBilinear(raw, 160, 120, pattern, bits, black);
      for (const std::size_t i : {std::size_t(0), std::size_t(160 * 60 + 80), raw.size() - 1}) {
        for (int c = 0; c < 3; ++c) {
          EXPECT_NEAR(rgb8[3 * i + std::size_t(c)], lin[c] * 255.0, 1.0) << pattern << " " << c;
        }
      }
    }
  }
  // The options' pattern overrides the camera's.
  const CameraRenderer r(frameCamera("RGGB"), uniformFloor(albedo), look);
  FrameCameraSimOptions o = noiseless();
  o.bayer_pattern = "BGGR";
  const auto raw = renderBayerFrame(r, scene, 0.0, o, 1);
  EXPECT_EQ(raw[0], std::uint16_t(std::lround(64 + lin[2] * 4031)));
}

TEST(FrameCamera, GammaEncodesTheSignalAboveBlack) {
  const LabLook look = labLook('A');
  const Vec3 albedo(0.6, 0.3, 0.1);
  const Vec3 lin = floorColour(albedo, look);
  const Rally empty;
  const DynamicScene scene(empty, {}, look);
  const CameraRenderer r(frameCamera(), uniformFloor(albedo), look);
  FrameCameraSimOptions o = noiseless();
  o.transfer = FrameTransfer::Gamma;
  const auto raw = renderBayerFrame(r, scene, 0.0, o, 1);
  EXPECT_EQ(raw[0], std::uint16_t(std::lround(64 + 4031 * std::pow(lin[0], 1 / 2.2))));
  EXPECT_EQ(raw[161], std::uint16_t(std::lround(64 + 4031 * std::pow(lin[2], 1 / 2.2))));
}

TEST(FrameCamera, StaticSceneIsTheMosaickedBackgroundPlusNoise) {
  const LabLook look = labLook('A');
  const CameraModel cam = frameCamera();
  const CameraRenderer r(cam, staticScene(look), look);
  const Rally empty;
  const DynamicScene scene(empty, {}, look);
  const FrameCameraSimOptions o;  // defaults: shot and read noise, 12 bits
  FrameRenderStats stats;
  const auto raw = renderBayerFrame(r, scene, 0.0, o, 42, &stats);
  EXPECT_EQ(stats.rendered_pixels, 0u);  // nothing moves: the background alone
  const auto ch = bayerChannels("RGGB");
  const double black = 64, range = 4031, dn_per_e = range / o.full_well_e;
  double sum = 0, sum2 = 0, worst = 0;
  for (int y = 0; y < cam.height_px; ++y) {
    for (int x = 0; x < cam.width_px; ++x) {
      const std::size_t i = std::size_t(y) * cam.width_px + x;
      const double s =
          r.backgroundRgb()[3 * i + std::size_t(ch[std::size_t(2 * (y & 1) + (x & 1))])] * range;
      const double sigma = std::sqrt(o.read_noise_dn * o.read_noise_dn + s * dn_per_e);
      const double z = (double(raw[i]) - black - s) / sigma;
      sum += z;
      sum2 += z * z;
      worst = std::max(worst, std::abs(z));
    }
  }
  const double n = double(raw.size());
  EXPECT_NEAR(sum / n, 0.0, 0.03);
  EXPECT_NEAR(std::sqrt(sum2 / n), 1.0, 0.05);  // quantisation adds 1/12 DN^2
  EXPECT_LT(worst, 4.5);
}

TEST(FrameCamera, DeterministicBySeed) {
  const LabLook look = labLook('A');
  const CameraRenderer r(frameCamera(), staticScene(look), look);
  const Rally rally = ballFlight({Vec3(-0.1, 0.0, 0.4), Vec3(6, 1, 0), Vec3(0, 150, 0)}, 0.05);
  const DynamicScene scene(rally, {}, look);
  const FrameCameraSimOptions o;
  const auto a = renderBayerFrame(r, scene, 0.01, o, 7);
  EXPECT_EQ(a, renderBayerFrame(r, scene, 0.01, o, 7));
  EXPECT_NE(a, renderBayerFrame(r, scene, 0.01, o, 8));
}

/// Extent (px) of the contrast above half its maximum along a line through `centre`.
double halfMaxExtent(const std::vector<double>& contrast, int w, int h, const Vec2& centre,
                     const Vec2& dir) {
  const auto at = [&](const Vec2& p) {
    // Bilinear in pixel centres.
    const double fx = p.x() - 0.5, fy = p.y() - 0.5;
    const int x0 = int(std::floor(fx)), y0 = int(std::floor(fy));
    const double ax = fx - x0, ay = fy - y0;
    const auto v = [&](int x, int y) {
      x = std::clamp(x, 0, w - 1);
      y = std::clamp(y, 0, h - 1);
      return contrast[std::size_t(y) * w + x];
    };
    return (1 - ay) * ((1 - ax) * v(x0, y0) + ax * v(x0 + 1, y0)) +
           ay * ((1 - ax) * v(x0, y0 + 1) + ax * v(x0 + 1, y0 + 1));
  };
  std::vector<double> prof;
  constexpr double kStep = 0.1, kHalfLen = 40.0;
  for (double s = -kHalfLen; s <= kHalfLen; s += kStep) prof.push_back(at(centre + s * dir));
  const double peak = *std::max_element(prof.begin(), prof.end());
  std::size_t first = prof.size(), last = 0;
  for (std::size_t k = 0; k < prof.size(); ++k) {
    if (prof[k] >= 0.5 * peak) {
      first = std::min(first, k);
      last = k;
    }
  }
  return first < prof.size() ? double(last - first) * kStep : 0.0;
}

struct BlurResult {
  double along_px = 0, across_px = 0, path_px = 0, radius_px = 0;
  FrameRenderStats stats;
};

/// A white ball 1 m in front of the camera over a dark floor, exposed 10 ms.
BlurResult blurOf(const Vec3& velocity_mps) {
  LabLook look = labLook('A');
  look.ball_rgb = Vec3(1, 1, 1);
  CameraModel cam = frameCamera();
  cam.exposure_us = 10000;
  const CameraRenderer r(cam, uniformFloor(Vec3(0.1, 0.1, 0.1)), look);
  const Vec3 start = Vec3(0, 0, 0.5) - 0.005 * velocity_mps;
  const Rally rally = ballFlight({start, velocity_mps, Vec3::Zero()}, 0.05);
  const DynamicScene scene(rally, {}, look);
  const FrameCameraSimOptions o = noiseless();
  BlurResult res;
  const auto raw = renderBayerFrame(r, scene, 0.0, o, 1, &res.stats);
  const auto bg = renderBayerFrame(r, scene, -1.0, o, 1);  // before the rally: no ball
  std::vector<double> contrast(raw.size());
  for (std::size_t i = 0; i < raw.size(); ++i) contrast[i] = double(raw[i]) - double(bg[i]);
  const Vec2 uv0 = *project(cam, rally.trajectory.stateAt(0.0).p_m);
  const Vec2 uv1 = *project(cam, rally.trajectory.stateAt(0.01).p_m);
  res.path_px = (uv1 - uv0).norm();
  res.radius_px = apparentRadius(cam, rally.trajectory.stateAt(0.005).p_m, kBallRadiusM);
  const Vec2 dir = res.path_px > 1e-6 ? Vec2((uv1 - uv0) / res.path_px) : Vec2(1, 0);
  const Vec2 mid = 0.5 * (uv0 + uv1);
  res.along_px = halfMaxExtent(contrast, cam.width_px, cam.height_px, mid, dir);
  res.across_px =
      halfMaxExtent(contrast, cam.width_px, cam.height_px, mid, Vec2(-dir.y(), dir.x()));
  return res;
}

TEST(FrameCamera, AFastBallIsAStreakOfSpeedTimesExposure) {
  const BlurResult b = blurOf(Vec3(0, 12, 0));  // 12 m/s x 10 ms = 0.12 m = 24 px at 1 m
  EXPECT_NEAR(b.path_px, 24.0, 0.5);
  EXPECT_NEAR(b.radius_px, 4.0, 0.1);
  // Along the path the half-maximum extent is the path length (the plateau is 2r / L of full
  // contrast, half of it is reached where the ball centre starts and ends).
  EXPECT_NEAR(b.along_px, b.path_px, 2.0);
  // Across, the chord of the disc at half the plateau: sqrt(3) r.
  EXPECT_NEAR(b.across_px, std::sqrt(3.0) * b.radius_px, 1.5);
  EXPECT_EQ(b.stats.max_samples_used, 32);
  // Only the tiles around the streak are rendered.
  EXPECT_LT(b.stats.rendered_pixels, 32u * 160u * 120u / 4u);
}

TEST(FrameCamera, AStationaryBallIsADisc) {
  const BlurResult b = blurOf(Vec3::Zero());
  EXPECT_LT(b.path_px, 0.2);
  EXPECT_NEAR(b.along_px, 2 * b.radius_px, 1.5);
  EXPECT_NEAR(b.across_px, 2 * b.radius_px, 1.5);
  EXPECT_EQ(b.stats.max_samples_used, 1);
}

TEST(FrameCamera, SamplesAreCappedAndOptionsChecked) {
  const LabLook look = labLook('A');
  const CameraRenderer r(frameCamera(), staticScene(look), look);
  const Rally rally = ballFlight({Vec3(-0.1, 0.0, 0.4), Vec3(20, 0, 0), Vec3::Zero()}, 0.02);
  const DynamicScene scene(rally, {}, look);
  FrameCameraSimOptions o;
  o.max_samples = 4;
  FrameRenderStats stats;
  (void)renderBayerFrame(r, scene, 0.0, o, 1, &stats);
  EXPECT_EQ(stats.max_samples_used, 4);
  const auto message = [&](const FrameCameraSimOptions& opt, const CameraModel& cam) {
    try {
      const CameraRenderer rr(cam, uniformFloor(Vec3::Ones()), look);
      (void)renderBayerFrame(rr, scene, 0.0, opt, 1);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  FrameCameraSimOptions bad;
  bad.bit_depth = 20;
  EXPECT_NE(message(bad, frameCamera()).find("bit_depth 20"), std::string::npos);
  bad = {};
  bad.bayer_pattern = "RGBG";
  EXPECT_NE(message(bad, frameCamera()).find("unknown Bayer pattern 'RGBG'"), std::string::npos);
  CameraModel no_exposure = frameCamera();
  no_exposure.exposure_us = 0;
  EXPECT_NE(message({}, no_exposure).find("no exposure"), std::string::npos);
  bad = {};
  bad.exposure_us = 500;  // an explicit exposure is enough
  EXPECT_EQ(message(bad, no_exposure), "");
}

}  // namespace
}  // namespace rallies::sim
