#pragma once
// From triangulated ball positions to a continuous trajectory (the paper's section III-B):
// segmentation into free flights at contacts, per-segment per-axis polynomial fits, and
// upsampling to the label rate with velocities.
#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "rallies/core/types.hpp"

namespace rallies::label {

/// One triangulated ball position.
struct TrackPoint {
  TimeUs t_us = 0;  ///< mid-exposure time
  Vec3 p_m{0, 0, 0};
  Mat3 cov_m2 = Mat3::Zero();
  int views = 0;
  double rms_px = 0;
};

enum class ContactKind : std::uint8_t { Table, Net, Floor, Racket, Unknown };
const char* toString(ContactKind kind);

/// A contact separating two free flights.
struct ContactEstimate {
  TimeUs t_us = 0;
  ContactKind kind = ContactKind::Unknown;
  Vec3 p_m{0, 0, 0};  ///< ball centre at the contact
};

struct ContactDetectConfig {
  double break_m = 0.010;      ///< a point this far from the left fit's prediction deviates
  int window = 12;             ///< points of the left fit (quadratic per axis)
  int confirm = 2;             ///< further deviating points that confirm a contact
  TimeUs max_gap_us = 40000;   ///< a longer gap between points ends the flight (no contact)
  double table_band_m = 0.03;  ///< centre height above R counted as a table bounce
  double net_band_m = 0.05;    ///< distance from the net plane counted as a net contact
  /// A contact of the same kind as the previous one within this is dropped (its flights are
  /// merged): no ball bounces twice on the table, or is hit twice, within 30 ms; biased points
  /// just after a hit (the ball partly hidden by the racket or the player) would otherwise split
  /// the new flight again.
  TimeUs min_repeat_us = 30000;
};

/// Finds contacts in a time-ordered track automatically: a point that deviates from the
/// extrapolated left fit, confirmed by the next ones, starts a new flight; the split is refined
/// among the last points and the contact time is where the left and right fits meet. Single
/// deviating points are outliers (their indices go to `outliers` when given).
std::vector<ContactEstimate> detectContacts(const std::vector<TrackPoint>& track,
                                            const ContactDetectConfig& config = {},
                                            std::vector<std::size_t>* outliers = nullptr);

/// Classifies a contact from the ball centre there (table, net, floor; else racket).
ContactKind classifyContact(const Vec3& p_m, const ContactDetectConfig& config = {});

/// How contacts found automatically match reference contacts (within `tolerance_us`).
struct ContactMatch {
  int reference = 0;
  int found = 0;  ///< reference contacts with an estimate within the tolerance
  int estimated = 0;
  int false_found = 0;        ///< estimates with no reference within the tolerance
  double mean_abs_dt_ms = 0;  ///< over matched pairs
};
ContactMatch matchContacts(const std::vector<ContactEstimate>& reference,
                           const std::vector<ContactEstimate>& estimated, TimeUs tolerance_us);

struct FitConfig {
  int degree = 3;                  ///< per axis; lowered for short segments (n - 2 at most)
  int min_points = 4;              ///< fewer: the segment gets no fit
  TimeUs contact_guard_us = 1000;  ///< points closer than this to a contact are left out
  double outlier_m = 0.02;         ///< points further from the first fit are dropped, then refit
  TimeUs extrapolate_us = 10000;   ///< labels reach this far beyond the first and last point
  /// A gap between points longer than this splits a segment where the parts' own fits drop
  /// fewer points than one fit of both (a contact no camera saw); 0: never. The labeller sets
  /// it to the contact detection's max_gap_us when it finds the contacts itself.
  TimeUs split_gaps_over_us = 0;
};

/// A fitted free flight: position = sum_k c_k (t - t_ref)^k per axis.
struct SegmentFit {
  TimeUs start_us = 0;  ///< label range: contacts or first point minus extrapolation
  TimeUs end_us = 0;
  TimeUs first_point_us = 0;
  TimeUs last_point_us = 0;
  double t_ref_s = 0;
  int degree = 0;
  std::array<std::array<double, 4>, 3> coeffs{};  ///< [axis][power]
  int points = 0;                                 ///< used in the fit
  int dropped = 0;                                ///< outliers left out
  Vec3 rms_m{0, 0, 0};                            ///< per-axis residual RMS
  [[nodiscard]] Vec3 position(double t_s) const;
  [[nodiscard]] Vec3 velocity(double t_s) const;
  [[nodiscard]] Vec3 acceleration(double t_s) const;
};

/// Least-squares polynomial of `degree` through (t_i, y_i); coefficients in powers of t - t_ref.
std::array<double, 4> fitPolynomial(const std::vector<double>& t_s, const std::vector<double>& y,
                                    int degree, double t_ref_s);

/// Splits the track at the contacts (and at gaps, see FitConfig::split_gaps_over_us) and fits
/// every segment.
std::vector<SegmentFit> fitSegments(const std::vector<TrackPoint>& track,
                                    const std::vector<ContactEstimate>& contacts,
                                    const FitConfig& config = {});

enum class VelocityMethod : std::uint8_t {
  BackwardDifference,  ///< (p(t) - p(t - dt)) / dt on the upsampled positions, as the paper
  Analytic,            ///< derivative of the fitted polynomial
};

/// One upsampled sample.
struct TrajectorySample {
  TimeUs t_us = 0;
  Vec3 p_m{0, 0, 0};
  Vec3 v_mps{0, 0, 0};
  int segment = -1;  ///< index into the fits; -1: no fit covers this time
};

/// Samples at every multiple of `period_us` in [start_us, end_us]; times no segment covers get
/// segment -1. Backward differences take p(t - dt) from the same segment's polynomial, so the
/// first sample of a segment is treated like the others. The difference estimates the velocity
/// at t - dt / 2, so it lags by half a sample (dt / 2 times the acceleration: about 5 mm/s at
/// 1 kHz for a 10 m/s^2 deceleration).
std::vector<TrajectorySample> upsample(const std::vector<SegmentFit>& fits, TimeUs start_us,
                                       TimeUs end_us, TimeUs period_us, VelocityMethod method);

}  // namespace rallies::label
