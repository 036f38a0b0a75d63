#include "rallies/eval/crop_stats.hpp"

#include <algorithm>
#include <cmath>
#include <functional>

#include <Eigen/Eigenvalues>

#include "rallies/core/error.hpp"

namespace rallies::eval {

const char* toString(MotionSource source) {
  switch (source) {
    case MotionSource::CentreOffset:
      return "centre-offset";
    case MotionSource::PrincipalAxis:
      return "principal-axis";
    case MotionSource::Given:
      return "given";
    case MotionSource::None:
      return "none";
  }
  return "none";
}

namespace {

/// Principal axis of the active pixels within `radius` of `c`, oriented so that their centroid
/// lies behind `c`; zero with fewer than 5 such pixels.
Vec2 principalAxis(const io::EventCrop& crop, const Vec2& c, double radius) {
  Vec2 sum = Vec2::Zero();
  Mat2 sum2 = Mat2::Zero();
  int n = 0;
  for (int r = 0; r < io::kCropSizePx; ++r) {
    for (int col = 0; col < io::kCropSizePx; ++col) {
      if (!crop.at(col, r)) continue;
      const Vec2 p(col, r);
      if ((p - c).squaredNorm() > radius * radius) continue;
      sum += p;
      sum2 += p * p.transpose();
      ++n;
    }
  }
  if (n < 5) return Vec2::Zero();
  const Vec2 mean = sum / n;
  const Mat2 cov = sum2 / n - mean * mean.transpose();
  const Eigen::SelfAdjointEigenSolver<Mat2> es(cov);
  Vec2 d = es.eigenvectors().col(1);  // largest eigenvalue last
  if ((mean - c).dot(d) > 0) d = -d;
  return d;
}

/// The disc placement within the search range that holds the most active pixels (the smallest
/// shift among equals).
void bestDisc(const io::EventCrop& crop, const Vec2& c, const CropStatsOptions& opt, CropStats& s) {
  std::vector<Vec2> pixels;
  const double reach = opt.disc_radius_px + opt.best_disc_search_px * std::sqrt(2.0) + 1.0;
  for (int r = 0; r < io::kCropSizePx; ++r) {
    for (int col = 0; col < io::kCropSizePx; ++col) {
      if (crop.at(col, r) && (Vec2(col, r) - c).norm() <= reach) pixels.emplace_back(col, r);
    }
  }
  const int steps = int(std::floor(2.0 * opt.best_disc_search_px + 1e-9));
  const double r2 = opt.disc_radius_px * opt.disc_radius_px;
  int best = -1;
  double best_shift2 = 0;
  for (int iy = -steps; iy <= steps; ++iy) {
    for (int ix = -steps; ix <= steps; ++ix) {
      const Vec2 shift(0.5 * ix, 0.5 * iy);
      if (shift.norm() > opt.best_disc_search_px + 1e-9) continue;
      const Vec2 centre = c + shift;
      int n = 0;
      for (const auto& p : pixels) n += (p - centre).squaredNorm() <= r2;
      if (n > best || (n == best && shift.squaredNorm() < best_shift2)) {
        best = n;
        best_shift2 = shift.squaredNorm();
        s.best_disc_shift_px = shift;
      }
    }
  }
  s.best_disc_share = double(std::max(0, best)) / double(s.active_px);
}

CropStats statsAlong(const io::EventCrop& crop, const Vec2& d, MotionSource source,
                     const CropStatsOptions& opt) {
  CropStats s;
  const Vec2 c = crop.centre_px;
  s.offset_px = (c - opt.crop_centre_px).norm();
  s.active_px = crop.count();
  const double r2 = opt.disc_radius_px * opt.disc_radius_px;
  const double half_width = opt.disc_radius_px + opt.corridor_margin_px;
  const double near2 = half_width * half_width;
  int inside = 0, near = 0, ahead = 0;
  std::vector<double> behind;
  for (int r = 0; r < io::kCropSizePx; ++r) {
    for (int col = 0; col < io::kCropSizePx; ++col) {
      if (!crop.at(col, r)) continue;
      const Vec2 q = Vec2(col, r) - c;
      inside += q.squaredNorm() <= r2;
      if (source == MotionSource::None) continue;
      const double along = q.dot(d);
      const double across = std::abs(q.x() * d.y() - q.y() * d.x());
      if (across <= half_width) behind.push_back(-along);
      if (q.squaredNorm() <= near2) {
        ++near;
        ahead += along > 0;
      }
    }
  }
  if (s.active_px > 0) {
    s.inside_share = double(inside) / double(s.active_px);
    bestDisc(crop, c, opt, s);
  }
  s.motion = source;
  s.direction = d;
  const std::size_t k = std::size_t(std::max(1, opt.trail_rank));
  if (source != MotionSource::None && behind.size() >= k) {
    std::nth_element(behind.begin(), behind.begin() + std::ptrdiff_t(k - 1), behind.end(),
                     std::greater<>());
    s.trail_px = std::max(0.0, behind[k - 1] - opt.disc_radius_px);
    // The k-th largest distance ahead is minus the k-th smallest distance behind.
    std::nth_element(behind.begin(), behind.begin() + std::ptrdiff_t(k - 1), behind.end());
    s.lead_px = -behind[k - 1] - opt.disc_radius_px;
  }
  if (source != MotionSource::None && near > 0) s.front_share = double(ahead) / double(near);
  if (source != MotionSource::None && s.best_disc_share) {
    s.best_disc_along_px = s.best_disc_shift_px.dot(d);
  }
  return s;
}

}  // namespace

CropStats cropStats(const io::EventCrop& crop, const CropStatsOptions& opt) {
  const Vec2 offset = crop.centre_px - opt.crop_centre_px;
  if (offset.norm() >= opt.min_offset_px) {
    return statsAlong(crop, offset.normalized(), MotionSource::CentreOffset, opt);
  }
  const Vec2 d = principalAxis(crop, crop.centre_px, opt.axis_radius_px);
  return statsAlong(crop, d, d.isZero() ? MotionSource::None : MotionSource::PrincipalAxis, opt);
}

CropStats cropStats(const io::EventCrop& crop, const Vec2& direction, const CropStatsOptions& opt) {
  const double n = direction.norm();
  if (!(n > 0)) return statsAlong(crop, Vec2::Zero(), MotionSource::None, opt);
  return statsAlong(crop, direction / n, MotionSource::Given, opt);
}

Quantiles quantiles(std::vector<double> v) {
  Quantiles q;
  q.n = v.size();
  if (v.empty()) return q;
  std::sort(v.begin(), v.end());
  const auto at = [&](double p) {
    const double pos = p * double(v.size() - 1);
    const std::size_t i = std::size_t(std::floor(pos));
    const std::size_t j = std::min(v.size() - 1, i + 1);
    return v[i] + (pos - double(i)) * (v[j] - v[i]);
  };
  q.q25 = at(0.25);
  q.median = at(0.5);
  q.q75 = at(0.75);
  double sum = 0;
  for (double x : v) sum += x;
  q.mean = sum / double(v.size());
  return q;
}

SetSummary summarise(const std::vector<CropStats>& stats) {
  SetSummary s;
  s.crops = stats.size();
  std::vector<double> active, inside, best, trail, offset, lead, front, along;
  for (const auto& c : stats) {
    active.push_back(c.active_px);
    offset.push_back(c.offset_px);
    if (c.active_px == 0) ++s.empty_crops;
    if (c.inside_share) inside.push_back(*c.inside_share);
    if (c.best_disc_share) best.push_back(*c.best_disc_share);
    if (c.motion == MotionSource::PrincipalAxis) ++s.principal_axis;
    if (c.lead_px) lead.push_back(*c.lead_px);
    if (c.front_share) front.push_back(*c.front_share);
    if (c.best_disc_along_px) along.push_back(*c.best_disc_along_px);
    if (c.trail_px) {
      trail.push_back(*c.trail_px);
    } else {
      ++s.without_direction;
    }
  }
  s.active_px = quantiles(std::move(active));
  s.inside_share = quantiles(std::move(inside));
  s.best_disc_share = quantiles(std::move(best));
  s.trail_px = quantiles(std::move(trail));
  s.offset_px = quantiles(std::move(offset));
  s.lead_px = quantiles(std::move(lead));
  s.front_share = quantiles(std::move(front));
  s.best_disc_along_px = quantiles(std::move(along));
  return s;
}

AlignedMean alignedMean(const std::vector<io::EventCrop>& crops,
                        const std::vector<CropStats>& stats, int half_px) {
  if (crops.size() != stats.size()) throw Error("alignedMean: one statistics entry per crop");
  if (half_px < 1) throw Error("alignedMean: half_px must be at least 1");
  AlignedMean m;
  m.half_px = half_px;
  const int side = 2 * half_px + 1;
  m.share.assign(std::size_t(side * side), 0.0);
  for (std::size_t k = 0; k < crops.size(); ++k) {
    const Vec2 d = stats[k].direction;
    if (stats[k].motion == MotionSource::None || !(d.norm() > 0)) continue;
    const Vec2 n(-d.y(), d.x());
    const Vec2 c = crops[k].centre_px;
    ++m.crops;
    for (int i = 0; i < side; ++i) {
      for (int j = 0; j < side; ++j) {
        const Vec2 p = c + double(j - half_px) * d + double(i - half_px) * n;
        const int col = int(std::lround(p.x())), row = int(std::lround(p.y()));
        if (col < 0 || row < 0 || col >= io::kCropSizePx || row >= io::kCropSizePx) continue;
        if (crops[k].at(col, row)) m.share[std::size_t(i * side + j)] += 1.0;
      }
    }
  }
  if (m.crops > 0) {
    for (double& v : m.share) v /= double(m.crops);
  }
  return m;
}

double alignedDistance(const AlignedMean& a, const AlignedMean& b) {
  if (a.half_px != b.half_px || a.share.size() != b.share.size() || a.share.empty()) {
    throw Error("alignedDistance: the two means must have the same, non-zero size");
  }
  double sum = 0;
  for (std::size_t i = 0; i < a.share.size(); ++i) sum += std::abs(a.share[i] - b.share[i]);
  return sum / double(a.share.size());
}

}  // namespace rallies::eval
