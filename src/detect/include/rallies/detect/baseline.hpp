#pragma once
// The shared interface of the prior event-based ball detectors ("baselines", the paper's
// Table IV), and the image-velocity estimate they share. See docs/baselines.md.
//
// A baseline is accept-then-generate: events are fed in time order (accept), and the ball is
// asked for at a time (generate). Each method starts from a region of interest (initialise),
// either a position hint from outside or the method's own detection over the full sensor.
#include <array>
#include <cstddef>
#include <optional>
#include <span>

#include "rallies/core/event.hpp"
#include "rallies/detect/detection.hpp"

namespace rallies::detect {

/// Positions in and out (hints, the RoI, the answers) are in the events' convention, pixel column
/// c at x = c (PixelConvention::Index); runTrajectory converts from and to a recording's truth.
class BaselineTracker {
 public:
  virtual ~BaselineTracker() = default;
  /// Short name ("median", "particle", "eros-hough", "alberico").
  [[nodiscard]] virtual const char* name() const = 0;
  /// Starts (or restarts) the method at time `t_us` from `events` (a window ending at t_us, time
  /// order) and, when given, a position hint (centre and radius). Returns false when the
  /// method's own initialisation fails (no circle found, too few events in the region).
  virtual bool initialise(std::span<const Event> events, TimeUs t_us, const Detection* hint) = 0;
  /// Events after the last ones accepted, in time order.
  virtual void accept(std::span<const Event> events) = 0;
  /// The ball at `t_us` (not before the last event accepted), or none when the method has lost it.
  virtual std::optional<Detection> generate(TimeUs t_us) = 0;
  /// Whether the method's region of interest is placed from outside before each generate (the
  /// paper places Alberico et al.'s gaze window at the ground truth); the others follow the ball.
  [[nodiscard]] virtual bool roiFromOutside() const { return false; }
  /// Moves the region of interest to (x, y); ignored by methods whose region follows the ball.
  virtual void placeRoi(double /*x_px*/, double /*y_px*/) {}
};

/// Image velocity from a method's recent positions, for methods that estimate none: the least
/// squares slope of x(t) and y(t) over the positions of the last `span_us` (at most 16, kept at
/// least span / 8 apart: a position closer to the one before the newest replaces the newest).
/// Fewer than two positions, or positions all at one time, give zero velocity.
class MotionHistory {
 public:
  explicit MotionHistory(TimeUs span_us = 3000) : span_us_(span_us) {}
  void clear() { size_ = 0; }
  /// A position at time t (times not decreasing).
  void push(TimeUs t_us, double x_px, double y_px);
  /// Velocity in px/ms over the positions within span_us of the newest.
  [[nodiscard]] std::array<double, 2> velocityPxPerMs() const;
  [[nodiscard]] std::size_t size() const { return size_; }

 private:
  struct Entry {
    TimeUs t_us;
    double x_px, y_px;
  };
  static constexpr std::size_t kCapacity = 16;
  TimeUs span_us_;
  std::array<Entry, kCapacity> ring_{};
  std::size_t head_ = 0;  ///< next slot to write
  std::size_t size_ = 0;
};

}  // namespace rallies::detect
