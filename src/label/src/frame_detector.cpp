#include "rallies/label/frame_detector.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"

namespace rallies::label {

void validate(const FrameDetectorConfig& c) {
  const auto need = [](bool ok, const char* what) {
    if (!ok) throw Error(std::string("frame detector: ") + what);
  };
  need(c.blur_sigma_px >= 0 && c.blur_sigma_px <= 10, "blur_sigma_px must lie in [0, 10]");
  need(c.gain > 0, "gain must be positive");
  need(c.hue_min >= 0 && c.hue_max <= 180 && c.hue_min <= c.hue_max,
       "hue_min..hue_max must lie in [0, 180] and be ordered");
  need(c.saturation_min >= 0 && c.saturation_min <= 255, "saturation_min must lie in [0, 255]");
  need(c.value_min >= 0 && c.value_min <= 255, "value_min must lie in [0, 255]");
  need(c.motion_threshold >= 0, "motion_threshold must not be negative");
  need(c.min_moving_fraction >= 0 && c.min_moving_fraction <= 1,
       "min_moving_fraction must lie in [0, 1]");
  need(c.min_area_px >= 1, "min_area_px must be at least 1");
  need(c.min_circularity >= 0 && c.min_circularity <= 1, "min_circularity must lie in [0, 1]");
  need(c.min_circularity_still >= 0 && c.min_circularity_still <= 1,
       "min_circularity_still must lie in [0, 1]");
  need(c.min_distance_m > 0 && c.max_distance_m > c.min_distance_m,
       "need 0 < min_distance_m < max_distance_m");
  need(c.radius_tolerance >= 0 && c.radius_tolerance < 1, "radius_tolerance must lie in [0, 1)");
  need(c.max_blur_px >= 0, "max_blur_px must not be negative");
  need(c.close_px >= 0 && c.close_px <= 5, "close_px must lie in [0, 5]");
  need(c.open_px >= 0 && c.open_px <= 5, "open_px must lie in [0, 5]");
}

void validate(const DotDetectorConfig& c) {
  const auto need = [](bool ok, const char* what) {
    if (!ok) throw Error(std::string("dot detector: ") + what);
  };
  need(c.min_ball_radius_px >= 3, "min_ball_radius_px must be at least 3");
  need(c.dark_ratio > 0 && c.dark_ratio < 1, "dark_ratio must lie in (0, 1)");
  need(c.limb_fraction > 0 && c.limb_fraction <= 1, "limb_fraction must lie in (0, 1]");
  need(c.min_area_px >= 1, "min_area_px must be at least 1");
  need(c.max_area_fraction > 0 && c.max_area_fraction <= 1, "max_area_fraction must lie in (0, 1]");
}

namespace {

int bayerToBgrCode(const std::string& pattern) {
  // OpenCV names a pattern after the second row's second and third sites.
  if (pattern == "RGGB") return cv::COLOR_BayerBG2BGR;
  if (pattern == "BGGR") return cv::COLOR_BayerRG2BGR;
  if (pattern == "GRBG") return cv::COLOR_BayerGB2BGR;
  if (pattern == "GBRG") return cv::COLOR_BayerGR2BGR;
  throw Error("frame detector: unknown Bayer pattern '" + pattern +
              "' (expected RGGB, BGGR, GRBG or GBRG)");
}

int bayerToGrayCode(const std::string& pattern) {
  if (pattern == "RGGB") return cv::COLOR_BayerBG2GRAY;
  if (pattern == "BGGR") return cv::COLOR_BayerRG2GRAY;
  if (pattern == "GRBG") return cv::COLOR_BayerGB2GRAY;
  return cv::COLOR_BayerGR2GRAY;
}

}  // namespace

struct FrameBallDetector::Impl {
  CameraModel camera;
  BayerFormat format;
  FrameDetectorConfig config;
  int bgr_code = 0;
  int gray_code = 0;
  double scale = 1.0;
  std::vector<std::uint16_t> previous;
  bool has_previous = false;
  DetectorStats stats;
  double r_min = 0;
  double r_max = 0;

  // Keeps the frame as the previous one. Only the searched box is read back from it (the next
  // search compares its own box, which overlaps), so after the first frame only that box is
  // copied: a whole 1440 x 1080 frame per call is 3 MB on the hot path.
  void keep(std::span<const std::uint16_t> frame, const PixelBox& b) {
    const bool whole =
        !has_previous || previous.size() != frame.size() ||
        (b.x0 == 0 && b.y0 == 0 && b.x1 == format.width_px && b.y1 == format.height_px);
    if (whole) {
      previous.assign(frame.begin(), frame.end());
    } else {
      const auto W = std::size_t(format.width_px);
      for (int y = b.y0; y < b.y1; ++y) {
        const std::size_t o = std::size_t(y) * W + std::size_t(b.x0);
        std::copy_n(frame.data() + o, b.width(), previous.data() + o);
      }
    }
    has_previous = true;
  }

  cv::Mat to8(std::span<const std::uint16_t> frame, const PixelBox& b) const {
    cv::Mat out(b.height(), b.width(), CV_8UC1);
    const double black = format.black_level_dn;
    for (int y = 0; y < b.height(); ++y) {
      const std::uint16_t* src = frame.data() + std::size_t(b.y0 + y) * format.width_px + b.x0;
      auto* dst = out.ptr<std::uint8_t>(y);
      for (int x = 0; x < b.width(); ++x) {
        const double v = (double(src[x]) - black) * scale;
        dst[x] = std::uint8_t(int(std::clamp(v, 0.0, 255.0) + 0.5));
      }
    }
    return out;
  }
};

FrameBallDetector::FrameBallDetector(const CameraModel& camera, BayerFormat format,
                                     FrameDetectorConfig config)
    : impl_(std::make_unique<Impl>()) {
  validate(config);
  if (format.width_px <= 0 || format.height_px <= 0 || format.width_px % 2 || format.height_px % 2)
    throw Error("frame detector: frame size must be positive and even, got " +
                std::to_string(format.width_px) + "x" + std::to_string(format.height_px));
  if (format.bit_depth < 1 || format.bit_depth > 16)
    throw Error("frame detector: bit depth must lie in [1, 16]");
  impl_->camera = camera;
  impl_->bgr_code = bayerToBgrCode(format.pattern);
  impl_->gray_code = bayerToGrayCode(format.pattern);
  const double full = std::ldexp(1.0, format.bit_depth) - 1.0;
  if (format.black_level_dn < 0 || format.black_level_dn >= full)
    throw Error("frame detector: black level must lie in [0, full scale)");
  impl_->scale = 255.0 * config.gain / (full - format.black_level_dn);
  impl_->format = std::move(format);
  impl_->config = config;
  const double f = 0.5 * (camera.fx_px + camera.fy_px);
  impl_->r_min = (1.0 - config.radius_tolerance) * f * kBallRadiusM / config.max_distance_m;
  impl_->r_max = (1.0 + config.radius_tolerance) * f * kBallRadiusM / config.min_distance_m;
}

FrameBallDetector::~FrameBallDetector() = default;
FrameBallDetector::FrameBallDetector(FrameBallDetector&&) noexcept = default;
FrameBallDetector& FrameBallDetector::operator=(FrameBallDetector&&) noexcept = default;

void FrameBallDetector::reset() {
  impl_->has_previous = false;
}
void FrameBallDetector::remember(std::span<const std::uint16_t> frame) {
  if (frame.size() != std::size_t(impl_->format.width_px) * std::size_t(impl_->format.height_px))
    throw Error("frame detector (" + impl_->camera.name + "): wrong frame size");
  impl_->previous.assign(frame.begin(), frame.end());
  impl_->has_previous = true;
}
const DetectorStats& FrameBallDetector::stats() const {
  return impl_->stats;
}
const CameraModel& FrameBallDetector::camera() const {
  return impl_->camera;
}
std::pair<double, double> FrameBallDetector::radiusRange() const {
  return {impl_->r_min, impl_->r_max};
}

std::vector<BallCandidate> FrameBallDetector::detect(std::span<const std::uint16_t> frame,
                                                     std::optional<PixelBox> roi,
                                                     std::optional<double> expected_radius_px,
                                                     bool require_motion) {
  Impl& m = *impl_;
  const int W = m.format.width_px;
  const int H = m.format.height_px;
  if (frame.size() != std::size_t(W) * std::size_t(H))
    throw Error("frame detector (" + m.camera.name + "): frame has " +
                std::to_string(frame.size()) + " values, expected " + std::to_string(W) + "x" +
                std::to_string(H));
  PixelBox b{0, 0, W, H};
  if (roi && !roi->empty()) {
    // Even offsets keep the Bayer phase; clamp to the image.
    b.x0 = std::clamp(roi->x0 & ~1, 0, W);
    b.y0 = std::clamp(roi->y0 & ~1, 0, H);
    b.x1 = std::clamp((roi->x1 + 1) & ~1, 0, W);
    b.y1 = std::clamp((roi->y1 + 1) & ~1, 0, H);
  }
  ++m.stats.frames;
  std::vector<BallCandidate> out;
  const bool full = b.x0 == 0 && b.y0 == 0 && b.x1 == W && b.y1 == H;
  if (full) ++m.stats.full_frames;
  if (b.width() < 4 || b.height() < 4) {
    m.keep(frame, b);
    return out;
  }
  if (m.config.motion_filter && require_motion && !m.has_previous) {
    // Nothing to compare with: this frame only primes the motion filter (searching it unfiltered
    // would report every stationary orange thing).
    m.keep(frame, b);
    return out;
  }
  m.stats.pixels_processed += std::uint64_t(b.width()) * std::uint64_t(b.height());
  const FrameDetectorConfig& c = m.config;

  const cv::Mat raw = m.to8(frame, b);
  cv::Mat bgr;
  cv::cvtColor(raw, bgr, m.bgr_code);
  if (c.blur_sigma_px > 0) cv::GaussianBlur(bgr, bgr, cv::Size(0, 0), c.blur_sigma_px);
  cv::Mat hsv;
  cv::cvtColor(bgr, hsv, cv::COLOR_BGR2HSV);
  cv::Mat mask;
  cv::inRange(hsv, cv::Scalar(c.hue_min, c.saturation_min, c.value_min),
              cv::Scalar(c.hue_max, 255, 255), mask);

  cv::Mat motion;
  // Motion is computed whenever there is a previous frame; without `require_motion` a still blob
  // may pass, but only with the stricter circularity.
  const bool use_motion = c.motion_filter && m.has_previous;
  if (use_motion) {
    cv::Mat g1;
    cv::Mat g0;
    cv::cvtColor(raw, g1, m.gray_code);
    cv::cvtColor(m.to8(m.previous, b), g0, m.gray_code);
    if (c.blur_sigma_px > 0) {
      cv::GaussianBlur(g1, g1, cv::Size(0, 0), c.blur_sigma_px);
      cv::GaussianBlur(g0, g0, cv::Size(0, 0), c.blur_sigma_px);
    }
    cv::Mat diff;
    cv::absdiff(g1, g0, diff);
    cv::threshold(diff, motion, c.motion_threshold, 255, cv::THRESH_BINARY);
    cv::dilate(motion, motion, cv::Mat(), cv::Point(-1, -1), 1);
  }

  // Open first: thin structures (demosaicing colours thin white lines such as the table's centre
  // line) go, a ball of a few pixels' radius stays; then close small gaps (the ball's dark dots
  // at its silhouette).
  if (c.open_px > 0) {
    const int k = 2 * c.open_px + 1;
    cv::morphologyEx(mask, mask, cv::MORPH_OPEN,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  }
  if (c.close_px > 0) {
    const int k = 2 * c.close_px + 1;
    cv::morphologyEx(mask, mask, cv::MORPH_CLOSE,
                     cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  }

  double r_lo = m.r_min;
  double r_hi = m.r_max;
  if (expected_radius_px && *expected_radius_px > 0) {
    r_lo = (1.0 - c.radius_tolerance) * *expected_radius_px;
    r_hi = (1.0 + c.radius_tolerance) * *expected_radius_px;
  }
  cv::Mat labels;
  cv::Mat comp_stats;
  cv::Mat centroids;
  const int n = cv::connectedComponentsWithStats(mask, labels, comp_stats, centroids, 8, CV_32S);
  std::vector<std::vector<cv::Point>> contours;
  for (int k = 1; k < n; ++k) {
    if (comp_stats.at<int>(k, cv::CC_STAT_AREA) < c.min_area_px) continue;
    ++m.stats.components;
    const int bx = comp_stats.at<int>(k, cv::CC_STAT_LEFT);
    const int by = comp_stats.at<int>(k, cv::CC_STAT_TOP);
    const int bw = comp_stats.at<int>(k, cv::CC_STAT_WIDTH);
    const int bh = comp_stats.at<int>(k, cv::CC_STAT_HEIGHT);
    // The component alone, with a one-pixel border, its holes (dots inside the ball) filled.
    cv::Mat blob = cv::Mat::zeros(bh + 2, bw + 2, CV_8UC1);
    int moving = 0;
    int own = 0;
    for (int y = by; y < by + bh; ++y) {
      const int* lab = labels.ptr<int>(y);
      const std::uint8_t* mo = use_motion ? motion.ptr<std::uint8_t>(y) : nullptr;
      auto* dst = blob.ptr<std::uint8_t>(y - by + 1);
      for (int x = bx; x < bx + bw; ++x) {
        if (lab[x] != k) continue;
        dst[x - bx + 1] = 255;
        ++own;
        if (mo && mo[x]) ++moving;
      }
    }
    const double moving_fraction = use_motion ? double(moving) / double(own) : 1.0;
    const bool still = moving_fraction < c.min_moving_fraction;
    if (still && require_motion) {
      ++m.stats.rejected_motion;
      continue;
    }
    contours.clear();
    cv::findContours(blob, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    if (contours.empty()) continue;
    cv::drawContours(blob, contours, -1, cv::Scalar(255), cv::FILLED);
    const cv::Moments mo = cv::moments(blob, true);
    if (mo.m00 <= 0) continue;
    std::vector<cv::Point> all;
    for (const auto& ct : contours) all.insert(all.end(), ct.begin(), ct.end());
    cv::Point2f centre;
    float r_enc = 0;
    cv::minEnclosingCircle(all, centre, r_enc);
    const double area = mo.m00;
    const double enclosing = double(r_enc) + 0.5;  // pixel centres -> pixel extent
    const double circularity = std::min(1.0, area / (kPi * enclosing * enclosing));
    const double r_eq = std::sqrt(area / kPi);
    if (circularity < (still ? c.min_circularity_still : c.min_circularity) || r_eq < r_lo ||
        r_eq > r_hi || enclosing > r_hi + c.max_blur_px) {
      ++m.stats.rejected_shape;
      continue;
    }
    BallCandidate cand;
    // Blob coordinates are offset by the border; pixel (x, y) covers [x, x + 1) x [y, y + 1).
    cand.centre_px =
        Vec2(mo.m10 / mo.m00 - 1 + bx + b.x0 + 0.5, mo.m01 / mo.m00 - 1 + by + b.y0 + 0.5);
    cand.radius_px = r_eq;
    cand.area_px = area;
    cand.enclosing_radius_px = enclosing;
    cand.circularity = circularity;
    cand.moving_fraction = moving_fraction;
    out.push_back(cand);
  }
  m.keep(frame, b);
  return out;
}

std::vector<Vec2> FrameBallDetector::findDots(std::span<const std::uint16_t> frame,
                                              const BallCandidate& ball,
                                              const DotDetectorConfig& c) const {
  const Impl& m = *impl_;
  const int W = m.format.width_px;
  const int H = m.format.height_px;
  if (frame.size() != std::size_t(W) * std::size_t(H))
    throw Error("frame detector (" + m.camera.name + "): wrong frame size");
  std::vector<Vec2> out;
  const double r = ball.radius_px;
  if (r < c.min_ball_radius_px) return out;
  const double cx = ball.centre_px.x();
  const double cy = ball.centre_px.y();
  // A box with a border of 3 px around the disc, even offsets (the Bayer phase).
  PixelBox b{int(std::floor(cx - r - 3)) & ~1, int(std::floor(cy - r - 3)) & ~1,
             int(std::ceil(cx + r + 3)), int(std::ceil(cy + r + 3))};
  b.x1 = (b.x1 + 1) & ~1;
  b.y1 = (b.y1 + 1) & ~1;
  if (b.x0 < 0 || b.y0 < 0 || b.x1 > W || b.y1 > H) return out;
  const cv::Mat raw = m.to8(frame, b);
  cv::Mat bgr;
  cv::cvtColor(raw, bgr, m.bgr_code);
  // Red + green: the orange ball is bright in both, the dots are dark in all channels.
  cv::Mat v(bgr.rows, bgr.cols, CV_32FC1);
  for (int y = 0; y < bgr.rows; ++y) {
    const auto* p = bgr.ptr<cv::Vec3b>(y);
    auto* q = v.ptr<float>(y);
    for (int x = 0; x < bgr.cols; ++x) q[x] = float(p[x][1]) + float(p[x][2]);
  }
  // The ball without its dots: a closing wider than a dot (a dot's diameter is about 0.28 r).
  const int k = 2 * int(std::ceil(0.3 * r)) + 1;
  cv::Mat local;
  cv::morphologyEx(v, local, cv::MORPH_CLOSE,
                   cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(k, k)));
  // Dark pixels inside the disc (1.5 px inside the silhouette: its edge is blurred).
  cv::Mat dark = cv::Mat::zeros(v.size(), CV_8UC1);
  const double r_in = std::max(1.0, r - 1.5);
  for (int y = 0; y < v.rows; ++y) {
    const auto* pv = v.ptr<float>(y);
    const auto* pl = local.ptr<float>(y);
    auto* pd = dark.ptr<std::uint8_t>(y);
    const double py = b.y0 + y + 0.5 - cy;
    for (int x = 0; x < v.cols; ++x) {
      const double px = b.x0 + x + 0.5 - cx;
      if (px * px + py * py > r_in * r_in) continue;
      if (pv[x] < c.dark_ratio * pl[x]) pd[x] = 255;
    }
  }
  cv::Mat labels;
  cv::Mat st;
  cv::Mat cen;
  const int n = cv::connectedComponentsWithStats(dark, labels, st, cen, 8, CV_32S);
  const double max_area = c.max_area_fraction * kPi * r * r;
  std::vector<double> sw(std::size_t(n), 0.0);
  std::vector<double> sx(std::size_t(n), 0.0);
  std::vector<double> sy(std::size_t(n), 0.0);
  for (int y = 0; y < v.rows; ++y) {
    const int* lab = labels.ptr<int>(y);
    const auto* pv = v.ptr<float>(y);
    const auto* pl = local.ptr<float>(y);
    for (int x = 0; x < v.cols; ++x) {
      if (lab[x] <= 0) continue;
      // Weighted by the darkness: the blurred rim of a dot counts less than its core.
      const double w = std::max(0.0, double(pl[x]) - double(pv[x]));
      sw[std::size_t(lab[x])] += w;
      sx[std::size_t(lab[x])] += w * (b.x0 + x + 0.5);
      sy[std::size_t(lab[x])] += w * (b.y0 + y + 0.5);
    }
  }
  for (int i = 1; i < n; ++i) {
    const double area = st.at<int>(i, cv::CC_STAT_AREA);
    if (area < c.min_area_px || area > max_area || sw[std::size_t(i)] <= 0) continue;
    const Vec2 p(sx[std::size_t(i)] / sw[std::size_t(i)], sy[std::size_t(i)] / sw[std::size_t(i)]);
    if ((p - ball.centre_px).norm() > c.limb_fraction * r) continue;
    out.push_back(p);
  }
  return out;
}

}  // namespace rallies::label
