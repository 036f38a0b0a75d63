#include "rallies/label/trajectory_fit.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

#include "rallies/core/error.hpp"
#include "rallies/core/table.hpp"

namespace rallies::label {

const char* toString(ContactKind kind) {
  switch (kind) {
    case ContactKind::Table:
      return "table";
    case ContactKind::Net:
      return "net";
    case ContactKind::Floor:
      return "floor";
    case ContactKind::Racket:
      return "racket";
    case ContactKind::Unknown:
      return "unknown";
  }
  return "?";
}

std::array<double, 4> fitPolynomial(const std::vector<double>& t_s, const std::vector<double>& y,
                                    int degree, double t_ref_s) {
  if (degree < 0 || degree > 3) throw Error("polynomial degree must lie in [0, 3]");
  if (t_s.size() != y.size() || t_s.size() < std::size_t(degree + 1))
    throw Error("polynomial fit: need at least degree + 1 points");
  const auto n = Eigen::Index(t_s.size());
  const int cols = degree + 1;
  // Scale time so the normal equations stay well conditioned.
  double span = 1e-6;
  for (double t : t_s) span = std::max(span, std::abs(t - t_ref_s));
  Eigen::MatrixXd A(n, cols);
  Eigen::VectorXd b(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double u = (t_s[std::size_t(i)] - t_ref_s) / span;
    double p = 1;
    for (int k = 0; k < cols; ++k, p *= u) A(i, k) = p;
    b(i) = y[std::size_t(i)];
  }
  const Eigen::VectorXd c = A.colPivHouseholderQr().solve(b);
  std::array<double, 4> out{0, 0, 0, 0};
  double s = 1;
  for (int k = 0; k < cols; ++k, s *= span) out[std::size_t(k)] = c(k) / s;
  return out;
}

namespace {

double evalPoly(const std::array<double, 4>& c, double u) {
  return c[0] + u * (c[1] + u * (c[2] + u * c[3]));
}
double evalPolyD(const std::array<double, 4>& c, double u) {
  return c[1] + u * (2 * c[2] + u * 3 * c[3]);
}
double evalPolyDD(const std::array<double, 4>& c, double u) {
  return 2 * c[2] + 6 * c[3] * u;
}

struct LocalFit {
  std::array<std::array<double, 4>, 3> c{};
  double t_ref = 0;
  [[nodiscard]] Vec3 at(double t) const {
    const double u = t - t_ref;
    return {evalPoly(c[0], u), evalPoly(c[1], u), evalPoly(c[2], u)};
  }
};

// Quadratic (or lower) per-axis fit of the given points.
LocalFit fitLocal(const std::vector<TrackPoint>& track, const std::vector<std::size_t>& idx) {
  LocalFit f;
  std::vector<double> t;
  std::array<std::vector<double>, 3> y;
  for (std::size_t i : idx) {
    t.push_back(double(track[i].t_us) * 1e-6);
    for (int a = 0; a < 3; ++a) y[std::size_t(a)].push_back(track[i].p_m(a));
  }
  f.t_ref = t.back();
  // A quadratic needs enough points to extrapolate without amplifying the noise; a young
  // flight's few points get a line (gravity bends it by about a millimetre over 25 ms).
  const int degree = idx.size() >= 8 ? 2 : std::min<int>(1, int(idx.size()) - 1);
  for (int a = 0; a < 3; ++a)
    f.c[std::size_t(a)] = fitPolynomial(t, y[std::size_t(a)], std::max(degree, 0), f.t_ref);
  return f;
}

double sse(const std::vector<TrackPoint>& track, const std::vector<std::size_t>& idx,
           const LocalFit& f) {
  double s = 0;
  for (std::size_t i : idx) s += (f.at(double(track[i].t_us) * 1e-6) - track[i].p_m).squaredNorm();
  return s;
}

}  // namespace

ContactKind classifyContact(const Vec3& p, const ContactDetectConfig& cfg) {
  const TableGeometry table;
  if (table.over(p.x(), p.y()) &&
      std::abs(p.z() - (table.surface_z_m + kBallRadiusM)) < cfg.table_band_m)
    return ContactKind::Table;
  if (std::abs(p.x()) < cfg.net_band_m + kBallRadiusM && std::abs(p.y()) < table.netHalfWidth() &&
      p.z() < table.net_height_m + kBallRadiusM + cfg.net_band_m && p.z() > table.surface_z_m)
    return ContactKind::Net;
  if (p.z() < table.floor_z_m + kBallRadiusM + cfg.table_band_m) return ContactKind::Floor;
  return ContactKind::Racket;
}

std::vector<ContactEstimate> detectContacts(const std::vector<TrackPoint>& track,
                                            const ContactDetectConfig& cfg,
                                            std::vector<std::size_t>* outliers) {
  if (cfg.window < 4 || cfg.confirm < 1 || cfg.break_m <= 0)
    throw Error("contact detection: need window >= 4, confirm >= 1 and break_m > 0");
  for (std::size_t i = 1; i < track.size(); ++i)
    if (track[i].t_us <= track[i - 1].t_us)
      throw Error("contact detection: track times must increase");
  std::vector<ContactEstimate> out;
  std::vector<bool> is_outlier(track.size(), false);
  const auto tS = [&](std::size_t i) { return double(track[i].t_us) * 1e-6; };
  // The last `w` good points of the current flight before index `end`.
  const auto window = [&](std::size_t start, std::size_t end, std::size_t w) {
    std::vector<std::size_t> idx;
    for (std::size_t j = end; j-- > start && idx.size() < w;)
      if (!is_outlier[j]) idx.push_back(j);
    std::reverse(idx.begin(), idx.end());
    return idx;
  };
  std::size_t start = 0;
  std::size_t i = 1;
  while (i < track.size()) {
    if (track[i].t_us - track[i - 1].t_us > cfg.max_gap_us) {
      start = i++;
      continue;
    }
    const auto left = window(start, i, std::size_t(cfg.window));
    if (left.size() < 5) {
      ++i;
      continue;
    }
    const LocalFit lf = fitLocal(track, left);
    const auto deviates = [&](std::size_t j) {
      return (lf.at(tS(j)) - track[j].p_m).norm() > cfg.break_m;
    };
    if (!deviates(i)) {
      ++i;
      continue;
    }
    // Confirmation by the following points (without a gap).
    int confirmed = 0;
    std::size_t j = i + 1;
    for (; j < track.size() && confirmed < cfg.confirm; ++j) {
      if (track[j].t_us - track[j - 1].t_us > cfg.max_gap_us) break;
      if (!deviates(j)) break;
      ++confirmed;
    }
    if (confirmed < cfg.confirm) {
      is_outlier[i] = true;
      if (outliers) outliers->push_back(i);
      ++i;
      continue;
    }
    // Right-hand points for the refinement.
    std::vector<std::size_t> right_all;
    for (std::size_t k = i; k < track.size() && right_all.size() < 8; ++k) {
      if (k > i && track[k].t_us - track[k - 1].t_us > cfg.max_gap_us) break;
      right_all.push_back(k);
    }
    // The split may lie up to two points earlier: a contact just before a point hardly moves it.
    std::size_t best_split = i;
    double best_cost = std::numeric_limits<double>::infinity();
    LocalFit best_l = lf;
    LocalFit best_r;
    for (std::size_t back = 0; back <= 2; ++back) {
      if (i < start + back + 4) break;
      const std::size_t s = i - back;
      const auto l_idx = window(start, s, std::size_t(cfg.window));
      if (l_idx.size() < 4) break;
      std::vector<std::size_t> r_idx;
      for (std::size_t k = s; k < i; ++k)
        if (!is_outlier[k]) r_idx.push_back(k);
      for (std::size_t k : right_all)
        if (r_idx.size() < right_all.size()) r_idx.push_back(k);
      if (r_idx.size() < 3) continue;
      const LocalFit l = fitLocal(track, l_idx);
      const LocalFit r = fitLocal(track, r_idx);
      const double cost = sse(track, l_idx, l) + sse(track, r_idx, r);
      if (cost < best_cost) {
        best_cost = cost;
        best_split = s;
        best_l = l;
        best_r = r;
      }
    }
    if (!std::isfinite(best_cost)) {
      ++i;
      continue;
    }
    // The contact: where the two fits come closest around the split. A point within about a
    // millisecond of the contact lies on both flights, so the search spans the neighbouring
    // intervals too.
    const double ta = tS(best_split >= start + 2 ? best_split - 2 : best_split - 1);
    const double tb = tS(std::min(best_split + 1, track.size() - 1));
    double t_best = 0.5 * (ta + tb);
    double d_best = std::numeric_limits<double>::infinity();
    for (int k = 0; k <= 300; ++k) {
      const double t = ta + (tb - ta) * k / 300.0;
      const double d = (best_l.at(t) - best_r.at(t)).norm();
      if (d < d_best) {
        d_best = d;
        t_best = t;
      }
    }
    ContactEstimate c;
    c.t_us = TimeUs(std::llround(t_best * 1e6));
    c.p_m = 0.5 * (best_l.at(t_best) + best_r.at(t_best));
    c.kind = classifyContact(c.p_m, cfg);
    out.push_back(c);
    start = best_split;
    i = best_split + 1;
  }
  std::vector<ContactEstimate> kept;
  for (const auto& c : out)
    if (kept.empty() || c.kind != kept.back().kind ||
        c.t_us - kept.back().t_us >= cfg.min_repeat_us)
      kept.push_back(c);
  return kept;
}

ContactMatch matchContacts(const std::vector<ContactEstimate>& reference,
                           const std::vector<ContactEstimate>& estimated, TimeUs tol) {
  ContactMatch m;
  m.reference = int(reference.size());
  m.estimated = int(estimated.size());
  std::vector<bool> used(estimated.size(), false);
  double sum = 0;
  for (const auto& r : reference) {
    std::size_t best = estimated.size();
    TimeUs best_dt = tol + 1;
    for (std::size_t k = 0; k < estimated.size(); ++k) {
      const TimeUs dt = std::abs(estimated[k].t_us - r.t_us);
      if (!used[k] && dt <= tol && dt < best_dt) {
        best_dt = dt;
        best = k;
      }
    }
    if (best < estimated.size()) {
      used[best] = true;
      ++m.found;
      sum += double(best_dt) * 1e-3;
    }
  }
  m.false_found = int(std::count(used.begin(), used.end(), false));
  m.mean_abs_dt_ms = m.found ? sum / m.found : 0.0;
  return m;
}

Vec3 SegmentFit::position(double t_s) const {
  const double u = t_s - t_ref_s;
  return {evalPoly(coeffs[0], u), evalPoly(coeffs[1], u), evalPoly(coeffs[2], u)};
}
Vec3 SegmentFit::velocity(double t_s) const {
  const double u = t_s - t_ref_s;
  return {evalPolyD(coeffs[0], u), evalPolyD(coeffs[1], u), evalPolyD(coeffs[2], u)};
}
Vec3 SegmentFit::acceleration(double t_s) const {
  const double u = t_s - t_ref_s;
  return {evalPolyDD(coeffs[0], u), evalPolyDD(coeffs[1], u), evalPolyDD(coeffs[2], u)};
}

namespace {

/// The fit of the points `idx` of `track` (at least min_points of them): a first fit, the
/// points further than outlier_m from it dropped, and a second fit. Leaves the label range to
/// the caller.
SegmentFit fitPoints(const std::vector<TrackPoint>& track, const std::vector<std::size_t>& idx,
                     const FitConfig& cfg) {
  SegmentFit f;
  std::vector<std::size_t> use = idx;
  for (int round = 0; round < 2; ++round) {
    std::vector<double> t;
    std::array<std::vector<double>, 3> y;
    for (std::size_t k : use) {
      t.push_back(double(track[k].t_us) * 1e-6);
      for (int a = 0; a < 3; ++a) y[std::size_t(a)].push_back(track[k].p_m(a));
    }
    f.t_ref_s = 0.5 * (t.front() + t.back());
    f.degree = std::min<int>(cfg.degree, int(use.size()) - 2);
    for (int a = 0; a < 3; ++a)
      f.coeffs[std::size_t(a)] = fitPolynomial(t, y[std::size_t(a)], f.degree, f.t_ref_s);
    if (round == 1) break;
    std::vector<std::size_t> keep;
    for (std::size_t k : use)
      if ((f.position(double(track[k].t_us) * 1e-6) - track[k].p_m).norm() <= cfg.outlier_m)
        keep.push_back(k);
    if (keep.size() == use.size() || int(keep.size()) < cfg.min_points) break;
    use = keep;
  }
  f.points = int(use.size());
  f.dropped = int(idx.size() - use.size());
  Vec3 sum2 = Vec3::Zero();
  for (std::size_t k : use) {
    const Vec3 r = f.position(double(track[k].t_us) * 1e-6) - track[k].p_m;
    sum2 += r.cwiseProduct(r);
  }
  f.rms_m = (sum2 / double(use.size())).cwiseSqrt();
  f.first_point_us = track[use.front()].t_us;
  f.last_point_us = track[use.back()].t_us;
  return f;
}

/// Points the fit of `idx` drops (0 for fewer than min_points: nothing to judge by).
int droppedBy(const std::vector<TrackPoint>& track, const std::vector<std::size_t>& idx,
              const FitConfig& cfg) {
  return int(idx.size()) < cfg.min_points ? 0 : fitPoints(track, idx, cfg).dropped;
}

/// The velocity at `t_s` of a quadratic (fewer points: lower) through the points `idx`.
Vec3 velocityAt(const std::vector<TrackPoint>& track, const std::vector<std::size_t>& idx,
                double t_s) {
  std::vector<double> t;
  std::array<std::vector<double>, 3> y;
  for (std::size_t k : idx) {
    t.push_back(double(track[k].t_us) * 1e-6);
    for (int a = 0; a < 3; ++a) y[std::size_t(a)].push_back(track[k].p_m(a));
  }
  const double t_ref = 0.5 * (t.front() + t.back());
  const int degree = std::clamp(int(idx.size()) - 2, 1, 2);
  Vec3 v;
  for (int a = 0; a < 3; ++a)
    v(a) = evalPolyD(fitPolynomial(t, y[std::size_t(a)], degree, t_ref), t_s - t_ref);
  return v;
}

/// Two sides of a gap that are one free flight meet in the gap's middle at about the same
/// velocity: a contact changes it by metres per second (a bounce, a hit), gravity and drag over
/// a gap of 0.1 s by about one.
constexpr double kMaxGapVelocityJumpMps = 3.0;

/// Splits `idx` at the gaps longer than split_gaps_over_us, then joins neighbouring parts again
/// where one fit explains both (it drops no more points than their own fits) and, where both
/// have enough points for a fit, their velocities meet in the gap: a contact hidden in a gap
/// splits the flight, a flight merely unseen for a while stays whole.
std::vector<std::vector<std::size_t>> splitAtGaps(const std::vector<TrackPoint>& track,
                                                  const std::vector<std::size_t>& idx,
                                                  const FitConfig& cfg) {
  std::vector<std::vector<std::size_t>> parts;
  for (std::size_t n = 0; n < idx.size(); ++n) {
    if (parts.empty() || (cfg.split_gaps_over_us > 0 &&
                          track[idx[n]].t_us - track[idx[n - 1]].t_us > cfg.split_gaps_over_us))
      parts.emplace_back();
    parts.back().push_back(idx[n]);
  }
  std::vector<std::vector<std::size_t>> out;
  for (auto& part : parts) {
    if (!out.empty()) {
      std::vector<std::size_t> both = out.back();
      both.insert(both.end(), part.begin(), part.end());
      const bool fits_both = droppedBy(track, both, cfg) <=
                             droppedBy(track, out.back(), cfg) + droppedBy(track, part, cfg);
      bool velocities_meet = true;
      if (int(out.back().size()) >= cfg.min_points && int(part.size()) >= cfg.min_points) {
        const double mid_s =
            0.5e-6 * double(track[out.back().back()].t_us + track[part.front()].t_us);
        velocities_meet =
            (velocityAt(track, out.back(), mid_s) - velocityAt(track, part, mid_s)).norm() <=
            kMaxGapVelocityJumpMps;
      }
      if (fits_both && velocities_meet) {
        out.back() = std::move(both);
        continue;
      }
    }
    out.push_back(std::move(part));
  }
  return out;
}

}  // namespace

std::vector<SegmentFit> fitSegments(const std::vector<TrackPoint>& track,
                                    const std::vector<ContactEstimate>& contacts,
                                    const FitConfig& cfg) {
  if (cfg.degree < 1 || cfg.degree > 3) throw Error("fit: degree must lie in [1, 3]");
  if (cfg.min_points < 3) throw Error("fit: min_points must be at least 3");
  if (cfg.split_gaps_over_us < 0) throw Error("fit: split_gaps_over_us must not be negative");
  std::vector<TimeUs> bounds;
  for (const auto& c : contacts) bounds.push_back(c.t_us);
  std::sort(bounds.begin(), bounds.end());
  std::vector<SegmentFit> out;
  std::size_t i = 0;
  for (std::size_t s = 0; s <= bounds.size(); ++s) {
    const TimeUs lo = s == 0 ? std::numeric_limits<TimeUs>::min() : bounds[s - 1];
    const TimeUs hi = s == bounds.size() ? std::numeric_limits<TimeUs>::max() : bounds[s];
    std::vector<std::size_t> idx;
    for (; i < track.size() && track[i].t_us < hi; ++i) {
      const TimeUs t = track[i].t_us;
      if (t <= lo) continue;
      if ((s > 0 && t - lo < cfg.contact_guard_us) ||
          (s < bounds.size() && hi - t < cfg.contact_guard_us))
        continue;
      idx.push_back(i);
    }
    // A part's label range ends at its contacts, or extrapolate_us beyond its points; parts
    // split at a gap do not overlap.
    TimeUs part_lo = lo;
    for (const auto& part : splitAtGaps(track, idx, cfg)) {
      if (int(part.size()) < cfg.min_points) continue;
      SegmentFit f = fitPoints(track, part, cfg);
      f.start_us = std::max(part_lo, f.first_point_us - cfg.extrapolate_us);
      f.end_us = std::min(hi, f.last_point_us + cfg.extrapolate_us);
      part_lo = f.end_us;
      out.push_back(f);
    }
  }
  return out;
}

std::vector<TrajectorySample> upsample(const std::vector<SegmentFit>& fits, TimeUs start_us,
                                       TimeUs end_us, TimeUs period_us, VelocityMethod method) {
  if (period_us <= 0) throw Error("upsample: period must be positive");
  std::vector<TrajectorySample> out;
  const TimeUs first =
      (start_us >= 0 ? (start_us + period_us - 1) / period_us : -((-start_us) / period_us)) *
      period_us;
  std::size_t seg = 0;
  const double dt = double(period_us) * 1e-6;
  for (TimeUs t = first; t <= end_us; t += period_us) {
    TrajectorySample s;
    s.t_us = t;
    while (seg < fits.size() && fits[seg].end_us < t) ++seg;
    if (seg < fits.size() && fits[seg].start_us <= t) {
      const SegmentFit& f = fits[seg];
      const double ts = double(t) * 1e-6;
      s.segment = int(seg);
      s.p_m = f.position(ts);
      s.v_mps = method == VelocityMethod::Analytic ? f.velocity(ts)
                                                   : Vec3((s.p_m - f.position(ts - dt)) / dt);
    }
    out.push_back(s);
  }
  return out;
}

}  // namespace rallies::label
