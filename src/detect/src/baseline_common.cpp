#include "rallies/detect/baseline.hpp"

#include <algorithm>

namespace rallies::detect {

void MotionHistory::push(TimeUs t_us, double x_px, double y_px) {
  if (size_ > 0) {
    Entry& newest = ring_[(head_ + kCapacity - 1) % kCapacity];
    // The newest entry is replaced when it is at the same time or, so that the ring spans
    // span_us at any update rate, when it is less than span / 8 after the one before it.
    const bool close =
        size_ >= 2 && newest.t_us - ring_[(head_ + kCapacity - 2) % kCapacity].t_us < span_us_ / 8;
    if (t_us <= newest.t_us || close) {
      newest = {std::max(t_us, newest.t_us), x_px, y_px};
      return;
    }
  }
  ring_[head_] = {t_us, x_px, y_px};
  head_ = (head_ + 1) % kCapacity;
  if (size_ < kCapacity) ++size_;
}

std::array<double, 2> MotionHistory::velocityPxPerMs() const {
  if (size_ < 2) return {0.0, 0.0};
  const TimeUs newest = ring_[(head_ + kCapacity - 1) % kCapacity].t_us;
  double st = 0, sx = 0, sy = 0;
  int n = 0;
  for (std::size_t i = 0; i < size_; ++i) {
    const Entry& e = ring_[(head_ + kCapacity - 1 - i) % kCapacity];
    if (newest - e.t_us > span_us_) break;
    st += double(e.t_us - newest);
    sx += e.x_px;
    sy += e.y_px;
    ++n;
  }
  if (n < 2) return {0.0, 0.0};
  const double mt = st / n, mx = sx / n, my = sy / n;
  double stt = 0, stx = 0, sty = 0;
  for (int i = 0; i < n; ++i) {
    const Entry& e = ring_[(head_ + kCapacity - 1 - std::size_t(i)) % kCapacity];
    const double dt = double(e.t_us - newest) - mt;
    stt += dt * dt;
    stx += dt * (e.x_px - mx);
    sty += dt * (e.y_px - my);
  }
  if (stt <= 0) return {0.0, 0.0};
  return {stx / stt * 1000.0, sty / stt * 1000.0};  // px/us -> px/ms
}

}  // namespace rallies::detect
