#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "rallies/core/error.hpp"
#include "rallies/detect/heads.hpp"
#include "rallies/detect/samples.hpp"

namespace rallies::detect {
namespace {

TEST(RenderCrop, ValuesOfHandMadeEvents) {
  InputSpec spec;
  spec.width_px = 16;
  spec.height_px = 16;
  spec.window_us = 5000;
  const std::vector<Event> ev{{1000, 3, 4, 1}, {4000, 5, 6, 0},  {5500, 5, 6, 1},
                              {6000, 7, 7, 1}, {6000, 30, 5, 1}, {7000, 8, 8, 1}};
  std::vector<float> out(spec.size());
  renderCrop(ev, 6000, spec, 0, 0, {}, out);
  const auto at = [&](int c, int x, int y) { return out[(c * 16 + y) * 16 + x]; };
  EXPECT_EQ(at(1, 3, 4), 0.0F);  // 5 ms old: outside (t_ref - window, t_ref]
  EXPECT_NEAR(at(0, 5, 6), 1.0F - 2000.0F / 5000.0F, 1e-6);
  EXPECT_NEAR(at(1, 5, 6), 1.0F - 500.0F / 5000.0F, 1e-6);
  EXPECT_NEAR(at(1, 7, 7), 1.0F, 1e-6);
  EXPECT_EQ(at(1, 8, 8), 0.0F);  // after t_ref
  int nonzero = 0;
  for (float v : out) nonzero += v > 0 ? 1 : 0;
  EXPECT_EQ(nonzero, 3);  // the event at x = 30 is outside the crop
  // Occupancy: one channel, either polarity.
  spec.channels = 1;
  std::vector<float> occ(spec.size());
  renderCrop(ev, 6000, spec, 0, 0, {}, occ);
  EXPECT_EQ(occ[6 * 16 + 5], 1.0F);
  EXPECT_EQ(occ[7 * 16 + 7], 1.0F);
  std::vector<float> wrong(3);
  EXPECT_THROW(renderCrop(ev, 6000, spec, 0, 0, {}, wrong), Error);
}

TEST(RenderCrop, FlipTwiceIsIdentityAndTargetsFollowEvents) {
  InputSpec spec;
  spec.width_px = 32;
  spec.height_px = 32;
  std::vector<Event> ev;
  for (int i = 0; i < 200; ++i)
    ev.push_back({TimeUs(100 + i * 20), std::uint16_t(100 + (i * 7) % 32),
                  std::uint16_t(50 + (i * 11) % 32), std::int16_t(i % 2)});
  std::vector<float> a(spec.size()), b(spec.size());
  renderCrop(ev, 4200, spec, 100, 50, {}, a);
  CropTransform fx;
  fx.flip_x = true;
  std::vector<float> flipped(spec.size());
  renderCrop(ev, 4200, spec, 100, 50, fx, flipped);
  for (int c = 0; c < 2; ++c)
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x)
        EXPECT_EQ(flipped[(c * 32 + y) * 32 + x], a[(c * 32 + y) * 32 + (31 - x)]);
  // Flipping the flipped target gives the target back; velocity along x is negated once.
  const BallTarget ball{110.0, 60.0, 5.0, 1.5, -0.5, true};
  const BallTarget f = transformTarget(ball, spec, 100, 50, fx);
  // A projected label (pixel c spans [c, c + 1)) mirrors to W - x in the crop, an index-convention
  // one to W - 1 - x.
  EXPECT_DOUBLE_EQ(f.x_px, 32.0 - 10.0);
  EXPECT_DOUBLE_EQ(f.y_px, 10.0);
  EXPECT_DOUBLE_EQ(transformTarget(ball, spec, 100, 50, fx, PixelConvention::Index).x_px,
                   31.0 - 10.0);
  const BallTarget ff = transformTarget(f, spec, 0, 0, fx);
  EXPECT_DOUBLE_EQ(ff.x_px, 10.0);
  EXPECT_DOUBLE_EQ(ff.vx_px_per_ms, 1.5);
  EXPECT_DOUBLE_EQ(f.vx_px_per_ms, -1.5);
  EXPECT_DOUBLE_EQ(f.vy_px_per_ms, -0.5);
  // A zoom scales radius and velocity, and an event at the ball's centre lands on the target.
  CropTransform z;
  z.zoom = 1.25;
  z.flip_y = true;
  const BallTarget zt = transformTarget(ball, spec, 100, 50, z);
  EXPECT_DOUBLE_EQ(zt.r_px, 6.25);
  EXPECT_DOUBLE_EQ(zt.vx_px_per_ms, 1.875);
  EXPECT_DOUBLE_EQ(zt.vy_px_per_ms, 0.625);
  const std::vector<Event> centre{{1000, 110, 60, 1}};
  renderCrop(centre, 1000, spec, 100, 50, z, b);
  const BallTarget zi = transformTarget(ball, spec, 100, 50, z, PixelConvention::Index);
  const int col = int(std::lround(zi.x_px)), row = int(std::lround(zi.y_px));
  EXPECT_EQ(b[(32 + row) * 32 + col], 1.0F);
}

// The mirrors and zooms of training move a projected label (a ball's centre, pixel c spanning
// [c, c + 1)) exactly as they move the events around it: the centroid of a symmetric blob of
// events, half a pixel below its projected centre in index terms, keeps that relation in the
// transformed crop, under every mirror and at a zoom that maps pixels onto pixels.
TEST(RenderCrop, MirroredAndZoomedLabelsStayOnTheirEvents) {
  InputSpec spec;
  spec.channels = 1;
  spec.width_px = spec.height_px = 32;
  // A 4 x 4 block of pixels 111..114, 61..64: its projected centre is (113, 63).
  std::vector<Event> ev;
  for (int y = 61; y <= 64; ++y)
    for (int x = 111; x <= 114; ++x) ev.push_back({1000, std::uint16_t(x), std::uint16_t(y), 1});
  const BallTarget ball{113.0, 63.0, 2.0, 0.0, 0.0, true};
  for (int mode = 0; mode < 6; ++mode) {
    CropTransform tr;
    tr.flip_x = (mode & 1) != 0;
    tr.flip_y = (mode & 2) != 0;
    if (mode >= 4) tr.zoom = 3.0;  // about the crop centre (115.5, 65.5): onto whole pixels
    std::vector<float> out(spec.size());
    renderCrop(ev, 1000, spec, 100, 50, tr, out);
    double sx = 0, sy = 0, n = 0;
    for (int y = 0; y < 32; ++y)
      for (int x = 0; x < 32; ++x)
        if (out[std::size_t(y * 32 + x)] > 0) {
          sx += x;
          sy += y;
          n += 1;
        }
    ASSERT_GT(n, 0) << "mode " << mode;
    const BallTarget b = transformTarget(ball, spec, 100, 50, tr);
    EXPECT_NEAR(b.x_px, sx / n + 0.5, 1e-9) << "mode " << mode;
    EXPECT_NEAR(b.y_px, sy / n + 0.5, 1e-9) << "mode " << mode;
    // The former mapping is off by a pixel along a mirrored axis.
    const BallTarget legacy = transformTarget(ball, spec, 100, 50, tr, PixelConvention::Index);
    if (mode < 4) {
      EXPECT_NEAR(legacy.x_px - b.x_px, tr.flip_x ? -1.0 : 0.0, 1e-9);
    }
  }
}

// A camera whose ball is a ring of events moving right, with one stretch where the label says
// visible but no event supports it (a ball hidden by a player).
CameraData ringCamera() {
  CameraData cam;
  cam.camera = "test";
  cam.width_px = 320;
  cam.height_px = 240;
  for (TimeUs t = 0; t <= 60000; t += 50) {
    const double x = 40 + 0.004 * double(t), y = 120;  // 4 px per ms
    const bool hidden = t > 40000 && t < 50000;
    if (!hidden)
      for (int k = 0; k < 4; ++k) {
        const double a = double(t) * 0.01 + k * 1.57;
        cam.events.push_back({t, std::uint16_t(std::lround(x + 6 * std::cos(a))),
                              std::uint16_t(std::lround(y + 6 * std::sin(a))),
                              std::int16_t(k % 2)});
      }
    cam.events.push_back({t, std::uint16_t(250 + (t / 50) % 50), std::uint16_t(30 + (t / 50) % 7),
                          1});  // clutter far from the ball
  }
  for (TimeUs t = 0; t <= 60000; t += 1000) {
    CameraData::Label l;
    l.t_us = t;
    l.ball = {40 + 0.004 * double(t), 120, 6, 4.0, 0.0, true};
    l.visible = t < 55000;
    cam.labels.push_back(l);
  }
  return cam;
}

TEST(RecordingSamples, PositivesAreSupportedAndTargetsSitOnTheBall) {
  RecordingSampleConfig cfg;
  cfg.spec.width_px = 48;
  cfg.spec.height_px = 48;
  cfg.augmentation = {};
  cfg.augmentation.p_zoom = 0.3;
  cfg.augmentation.p_flip_x = 0.3;
  cfg.augmentation.p_flip_y = 0.3;
  RecordingSamples samples({ringCamera()}, cfg);
  // Labels at 5..54 ms are visible (50); those whose window holds no event near the ball
  // (about 45..49 ms) are dropped.
  EXPECT_GE(samples.positives(), 42U);
  EXPECT_LE(samples.positives(), 47U);
  EXPECT_EQ(samples.absent(), 6U);  // 55..60 ms
  std::mt19937_64 rng(5);
  int with_ball = 0, without = 0;
  for (int i = 0; i < 300; ++i) {
    const TrainingSample s = samples.draw(rng);
    ASSERT_EQ(s.input.size(), cfg.spec.size());
    if (s.balls.empty()) {
      ++without;
      continue;
    }
    ++with_ball;
    const BallTarget& b = s.balls[0];
    EXPECT_NEAR(std::abs(b.vx_px_per_ms) / b.r_px, 4.0 / 6.0, 1e-9);  // zoom scales both
    // The crop holds events on the ball's ring.
    double near = 0;
    for (int c = 0; c < 2; ++c)
      for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 48; ++x)
          if (s.input[(c * 48 + y) * 48 + x] > 0 &&
              std::hypot(x - b.x_px, y - b.y_px) < 1.5 * b.r_px + 1)
            near += 1;
    EXPECT_GT(near, 3);
  }
  EXPECT_GT(with_ball, 150);
  EXPECT_GT(without, 30);
  // Same seed, same samples.
  std::mt19937_64 r1(9), r2(9);
  EXPECT_EQ(samples.draw(r1).input, samples.draw(r2).input);
}

TEST(RecordingSamples, ThePolaritySwapExchangesTheChannelsAndKeepsTheTarget) {
  RecordingSampleConfig plain;
  plain.spec.width_px = plain.spec.height_px = 48;
  RecordingSampleConfig swapped = plain;
  swapped.augmentation.p_swap_polarity = 1.0;
  RecordingSamples a({ringCamera()}, plain);
  RecordingSamples b({ringCamera()}, swapped);
  const std::size_t plane = 48 * 48;
  int compared = 0;
  for (std::uint64_t seed = 0; seed < 40; ++seed) {
    // The swap's draw comes after everything that places the crop, so one seed gives the same
    // crop and target both ways.
    std::mt19937_64 ra(seed), rb(seed);
    const TrainingSample sa = a.draw(ra);
    const TrainingSample sb = b.draw(rb);
    ASSERT_EQ(sa.balls.size(), sb.balls.size());
    if (!sa.balls.empty()) {
      EXPECT_EQ(sa.balls[0].x_px, sb.balls[0].x_px);
      EXPECT_EQ(sa.balls[0].vx_px_per_ms, sb.balls[0].vx_px_per_ms);
    }
    const std::vector<float> off(sa.input.begin(), sa.input.begin() + plane);
    const std::vector<float> on(sa.input.begin() + plane, sa.input.end());
    EXPECT_EQ(std::vector<float>(sb.input.begin(), sb.input.begin() + plane), on);
    EXPECT_EQ(std::vector<float>(sb.input.begin() + plane, sb.input.end()), off);
    if (off != on) ++compared;
  }
  EXPECT_GT(compared, 20);  // crops whose two channels differ, so the swap is visible
}

// dropBallHalf removes the ball's events beyond a line through it, each taken at the ball's
// centre at its own time, and keeps the rest of the window.
TEST(DropBallHalf, RemovesTheBallsEventsBeyondTheLineAtEachEventsTime) {
  // A ball of radius 5 px moving right at 2 px/ms, at (50.5, 40.5) at t = 5000 us: pixel (50, 40)
  // is its centre then (pixel centres at +0.5).
  const BallTarget ball{50.5, 40.5, 5.0, 2.0, 0.0, true};
  const std::vector<Event> window{
      {5000, 53, 40, 1},  // 3 px right of the centre now: beyond a line at 0 rad through it
      {5000, 47, 40, 0},  // 3 px left: kept
      {4000, 51, 40, 1},  // 1 ms earlier the centre was 2 px further left: 3 px right of it
      {4000, 47, 40, 0},  // 1 px left of it then: kept
      {5000, 58, 40, 1},  // 7.5 px right: beyond the ball's reach (r + 1.5): kept
      {5000, 50, 44, 1},  // below the centre, on the line's own side for 0 rad: kept
  };
  std::mt19937_64 rng(1);
  auto kept = dropBallHalf(window, 5000, ball, 0.0, 0.0, 0.0, rng);
  ASSERT_EQ(kept.size(), 4U);
  EXPECT_EQ(kept[0].x, 47);
  EXPECT_EQ(kept[1].t_us, 4000);
  EXPECT_EQ(kept[1].x, 47);
  EXPECT_EQ(kept[2].x, 58);
  EXPECT_EQ(kept[3].y, 44);
  // Downwards (pi / 2, y down), the line 0.5 px below the centre: only the event below goes.
  kept = dropBallHalf(window, 5000, ball, std::numbers::pi / 2, 0.1, 0.0, rng);
  ASSERT_EQ(kept.size(), 5U);
  for (const Event& e : kept) EXPECT_NE(e.y, 44);
  // The line 0.7 r right of the centre (3.5 px) spares events 3 px right of it.
  EXPECT_EQ(dropBallHalf(window, 5000, ball, 0.0, 0.7, 0.0, rng).size(), window.size());
  // Without velocity the centre stays put: the 4000 us event at 51 is then only 1 px right,
  // inside a line 1.5 px right of the centre, while the one at 53 is beyond it.
  BallTarget still = ball;
  still.has_velocity = false;
  kept = dropBallHalf(window, 5000, still, 0.0, 0.3, 0.0, rng);
  ASSERT_EQ(kept.size(), 5U);
  for (const Event& e : kept) EXPECT_NE(e.x, 53);
  // Keeping every removed event with probability 1 keeps the window.
  EXPECT_EQ(dropBallHalf(window, 5000, ball, 0.0, 0.0, 1.0, rng).size(), window.size());
}

// The augmentation removes events from the ball's crops only, keeps their targets, and leaves
// trainings without it drawing the same samples.
TEST(RecordingSamples, TheHalfBallDropoutThinsTheBallAndKeepsTheTarget) {
  RecordingSampleConfig plain;
  plain.spec.width_px = plain.spec.height_px = 48;
  plain.augmentation = {};
  plain.augmentation.p_zoom = 0;  // every ball stays inside its crop
  RecordingSampleConfig dropped = plain;
  dropped.augmentation.p_drop_half = 1.0;
  dropped.augmentation.drop_half_keep_max = 0.0;
  RecordingSamples a({ringCamera()}, plain), b({ringCamera()}, dropped);
  RecordingSampleConfig zero = plain;
  zero.augmentation.p_drop_half = 0.0;
  RecordingSamples c({ringCamera()}, zero);
  const auto active = [](const std::vector<float>& v) {
    return std::count_if(v.begin(), v.end(), [](float x) { return x > 0; });
  };
  int thinner = 0, with_ball = 0;
  for (std::uint64_t seed = 0; seed < 60; ++seed) {
    std::mt19937_64 ra(seed), rb(seed), rc(seed);
    const TrainingSample sa = a.draw(ra), sb = b.draw(rb), sc = c.draw(rc);
    EXPECT_EQ(sa.input, sc.input);  // p = 0 draws nothing
    ASSERT_EQ(sa.balls.size(), sb.balls.size());
    EXPECT_LE(active(sb.input), active(sa.input));
    if (sa.balls.empty()) {
      EXPECT_EQ(sa.input, sb.input);  // crops without a ball are untouched
      continue;
    }
    ++with_ball;
    EXPECT_EQ(sa.balls[0].x_px, sb.balls[0].x_px);
    EXPECT_EQ(sa.balls[0].r_px, sb.balls[0].r_px);
    thinner += active(sb.input) < active(sa.input);
  }
  EXPECT_GT(with_ball, 20);
  EXPECT_GT(thinner, with_ball / 2);
}

TEST(RecordingSamples, TheLegacyLabelMirrorIsOnePixelOffOnMirroredCropsOnly) {
  RecordingSampleConfig fixed;
  fixed.spec.width_px = fixed.spec.height_px = 48;
  fixed.augmentation.p_flip_x = 0.5;
  fixed.augmentation.p_flip_y = 0.5;
  RecordingSampleConfig legacy = fixed;
  legacy.label_pixels = PixelConvention::Index;
  RecordingSamples a({ringCamera()}, fixed);
  RecordingSamples b({ringCamera()}, legacy);
  int mirrored = 0, plain = 0;
  for (std::uint64_t seed = 0; seed < 60; ++seed) {
    std::mt19937_64 ra(seed), rb(seed);
    const TrainingSample sa = a.draw(ra);
    const TrainingSample sb = b.draw(rb);
    ASSERT_EQ(sa.input, sb.input);  // the convention changes targets, never inputs
    ASSERT_EQ(sa.balls.size(), sb.balls.size());
    if (sa.balls.empty()) continue;
    const double dx = sa.balls[0].x_px - sb.balls[0].x_px;
    const double dy = sa.balls[0].y_px - sb.balls[0].y_px;
    // A zoom (p = 0.1) shifts by 0.5 (1 - z) px on top; a mirror by exactly 1 px.
    EXPECT_TRUE(std::abs(dx) < 0.2 || std::abs(dx - 1.0) < 0.2) << dx;
    EXPECT_TRUE(std::abs(dy) < 0.2 || std::abs(dy - 1.0) < 0.2) << dy;
    (std::abs(dx) > 0.5 || std::abs(dy) > 0.5 ? mirrored : plain) += 1;
  }
  EXPECT_GT(mirrored, 10);
  EXPECT_GT(plain, 3);
}

TEST(RecordingSamples, NoSupportedLabelIsAnError) {
  CameraData cam = ringCamera();
  for (auto& l : cam.labels) l.ball.x_px += 100;  // labels away from every ring event
  for (auto& l : cam.labels) l.ball.y_px -= 60;
  EXPECT_THROW(RecordingSamples({cam}, RecordingSampleConfig{}), Error);
}

TEST(LoadRecordingCameras, MissingRecordingIsAnError) {
  EXPECT_THROW(loadRecordingCameras("/nonexistent/rally_00000", LabelSource::Pipeline), Error);
}

}  // namespace
}  // namespace rallies::detect

namespace rallies::detect {
namespace {

TEST(CropOrigin, CentresAndStaysInsideTheSensor) {
  EXPECT_EQ(cropOrigin(100.0, 64, 1280), 68);
  EXPECT_EQ(cropOrigin(5.0, 64, 1280), 0);
  EXPECT_EQ(cropOrigin(1275.0, 64, 1280), 1216);
  EXPECT_EQ(cropOrigin(10.0, 96, 64), 0);  // crop larger than the sensor
}

TEST(ImageSamples, ShiftsAndFlipsKeepTheBallOnItsPixels) {
  InputSpec spec;
  spec.channels = 1;
  spec.width_px = spec.height_px = 32;
  ImageSamples::Item item;
  item.input.assign(spec.size(), 0.0F);
  item.input[12 * 32 + 10] = 1.0F;  // the ball's one pixel: column 10, row 12
  item.ball = {10.0, 12.0, 4.0, 1.5, -0.5, true};
  Augmentation aug;
  aug.p_flip_x = aug.p_flip_y = 0.5;
  ImageSamples samples(spec, {item}, 6, aug, 0.2);
  std::mt19937_64 rng(3);
  int empty = 0, flipped_x = 0;
  for (int i = 0; i < 200; ++i) {
    const TrainingSample s = samples.draw(rng);
    ASSERT_EQ(s.input.size(), spec.size());
    if (s.balls.empty()) {
      ++empty;
      continue;
    }
    const BallTarget& b = s.balls[0];
    // The target lies on the only lit pixel, and the velocity changed sign with each flip.
    const int col = int(std::lround(b.x_px)), row = int(std::lround(b.y_px));
    EXPECT_EQ(s.input[std::size_t(row * 32 + col)], 1.0F);
    EXPECT_DOUBLE_EQ(std::abs(b.vx_px_per_ms), 1.5);
    EXPECT_DOUBLE_EQ(std::abs(b.vy_px_per_ms), 0.5);
    EXPECT_LE(std::abs(b.x_px - (b.vx_px_per_ms > 0 ? 10.0 : 21.0)), 6.0);
    flipped_x += b.vx_px_per_ms < 0 ? 1 : 0;
  }
  EXPECT_GT(empty, 15);
  EXPECT_GT(flipped_x, 40);
  EXPECT_THROW(ImageSamples(spec, {}), Error);
  ImageSamples::Item wrong;
  wrong.input.assign(3, 0.0F);
  EXPECT_THROW(ImageSamples(spec, {wrong}), Error);
}

}  // namespace
}  // namespace rallies::detect
