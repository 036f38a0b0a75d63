#pragma once
// The events of one camera in a sliding time window (t - length, t] (the detector's input: 5 ms,
// advanced at 400 Hz). Events are accepted in time order, in chunks of any size; advancing the
// window moves two indices and never rescans events it has already passed. Old events are
// compacted away from time to time, so memory stays bounded by what the window holds.
#include <cstddef>
#include <limits>
#include <span>
#include <vector>

#include "rallies/core/event.hpp"

namespace rallies::repr {

class EventWindow {
 public:
  explicit EventWindow(TimeUs length_us = 5000);

  /// Appends events (time order, not before the last one accepted; throws Error otherwise).
  void accept(std::span<const Event> events);
  /// Moves the window's end to `t_us` (not backwards: throws Error) and returns its events, those
  /// with t in (t_us - length, t_us].
  std::span<const Event> advanceTo(TimeUs t_us);
  /// The current window's events.
  [[nodiscard]] std::span<const Event> events() const;
  [[nodiscard]] TimeUs end_us() const { return end_us_; }
  [[nodiscard]] TimeUs length_us() const { return length_us_; }
  /// Events accepted and not yet passed by the window's end.
  [[nodiscard]] std::size_t pending() const { return buf_.size() - hi_; }
  /// Events held in memory: the window's, the pending ones, and passed ones not yet compacted
  /// away (compaction keeps these below the others' number plus 4097).
  [[nodiscard]] std::size_t held() const { return buf_.size(); }

 private:
  TimeUs length_us_;
  TimeUs end_us_;
  bool started_ = false;
  /// The newest event accepted (kept apart from the buffer, which compaction may empty).
  TimeUs last_us_ = std::numeric_limits<TimeUs>::min();
  std::vector<Event> buf_;
  std::size_t lo_ = 0;  ///< first event inside the window
  std::size_t hi_ = 0;  ///< one past the last event inside the window
};

}  // namespace rallies::repr
