#include "rallies/repr/event_window.hpp"

#include <limits>
#include <string>

#include "rallies/core/error.hpp"

namespace rallies::repr {

EventWindow::EventWindow(TimeUs length_us)
    : length_us_(length_us), end_us_(std::numeric_limits<TimeUs>::min()) {
  if (length_us <= 0) throw Error("event window: the length must be positive");
}

void EventWindow::accept(std::span<const Event> events) {
  TimeUs last = last_us_;
  for (const Event& e : events) {
    if (e.t_us < last)
      throw Error("event window: events must come in time order (" + std::to_string(e.t_us) +
                  " us after " + std::to_string(last) + " us)");
    last = e.t_us;
  }
  last_us_ = last;
  // Compact when the passed events dominate the buffer.
  if (lo_ > 4096 && lo_ > buf_.size() / 2) {
    buf_.erase(buf_.begin(), buf_.begin() + std::ptrdiff_t(lo_));
    hi_ -= lo_;
    lo_ = 0;
  }
  buf_.insert(buf_.end(), events.begin(), events.end());
}

std::span<const Event> EventWindow::advanceTo(TimeUs t_us) {
  if (started_ && t_us < end_us_)
    throw Error("event window: cannot move back from " + std::to_string(end_us_) + " to " +
                std::to_string(t_us) + " us");
  started_ = true;
  end_us_ = t_us;
  while (hi_ < buf_.size() && buf_[hi_].t_us <= t_us) ++hi_;
  const TimeUs start = t_us - length_us_;
  while (lo_ < hi_ && buf_[lo_].t_us <= start) ++lo_;
  return events();
}

std::span<const Event> EventWindow::events() const {
  return std::span<const Event>(buf_.data() + lo_, hi_ - lo_);
}

}  // namespace rallies::repr
