#include "rallies/sim/event_camera_sim.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "rallies/core/error.hpp"

namespace rallies::sim {

namespace {

double toSeconds(TimeUs t) {
  return double(t) * 1e-6;
}

/// Union of the screen rectangles of the primitives of `objects` (empty = all) at several times.
PixelRect regionOf(const CameraRenderer& r, const std::vector<Primitive>& prims) {
  PixelRect u;
  for (const auto& p : prims) u = u.unite(r.rectOf(p));
  return u;
}

/// Coarse mask of 16 x 16 pixel tiles that moving things touch, turned into row runs to render.
/// Each marked tile keeps the shortest render period of the things touching it, so that tiles
/// that only slow things touch can be rendered less often than every step (runs()).
class TileMask {
 public:
  static constexpr int kTile = 16;
  TileMask(int w, int h)
      : tw_((w + kTile - 1) / kTile), th_((h + kTile - 1) / kTile), w_(w), h_(h) {
    period_us_.assign(std::size_t(tw_) * th_, 0);
    last_us_.assign(period_us_.size(), std::numeric_limits<TimeUs>::min() / 4);
  }
  void clear() { std::fill(period_us_.begin(), period_us_.end(), 0); }
  void markDisc(const Vec2& c, double r, TimeUs period_us) {
    const int x0 = std::max(0, int(std::floor((c.x() - r) / kTile)));
    const int x1 = std::min(tw_ - 1, int(std::floor((c.x() + r) / kTile)));
    const int y0 = std::max(0, int(std::floor((c.y() - r) / kTile)));
    const int y1 = std::min(th_ - 1, int(std::floor((c.y() + r) / kTile)));
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) mark(std::size_t(y) * tw_ + x, period_us);
    }
  }
  void markRect(const PixelRect& r, TimeUs period_us) {
    if (r.empty()) return;
    for (int y = r.y0 / kTile; y <= (r.y1 - 1) / kTile && y < th_; ++y) {
      for (int x = r.x0 / kTile; x <= (r.x1 - 1) / kTile && x < tw_; ++x) {
        mark(std::size_t(y) * tw_ + x, period_us);
      }
    }
  }
  /// Row runs, as pixel rectangles, of the marked tiles to render at t_us when the next render
  /// can come next_us later: those that would otherwise go unrendered for longer than their
  /// period (with every period at least the step: every marked tile). Their render time becomes
  /// t_us.
  void runs(std::vector<PixelRect>& out, TimeUs t_us, TimeUs next_us) {
    out.clear();
    for (int y = 0; y < th_; ++y) {
      const std::size_t row = std::size_t(y) * tw_;
      const auto render = [&](int x) {
        const TimeUs p = period_us_[row + x];
        return p > 0 && t_us + next_us - last_us_[row + x] > p;
      };
      int x = 0;
      while (x < tw_) {
        if (!render(x)) {
          ++x;
          continue;
        }
        int x_end = x;
        while (x_end < tw_ && render(x_end)) last_us_[row + x_end++] = t_us;
        out.push_back(PixelRect{x * kTile, y * kTile, std::min(w_, x_end * kTile),
                                std::min(h_, (y + 1) * kTile)});
        x = x_end;
      }
    }
  }

 private:
  void mark(std::size_t i, TimeUs period_us) {
    TimeUs& p = period_us_[i];
    p = p == 0 ? period_us : std::min(p, period_us);
  }
  int tw_, th_, w_, h_;
  std::vector<TimeUs> period_us_;  ///< 0: not marked
  std::vector<TimeUs> last_us_;    ///< when each tile was last rendered
};

/// Clips the segment a + s (b - a), s in [s0, s1] = [0, 1], to the rectangle [x0, x1] x [y0, y1]
/// (Liang-Barsky); false if no part of it lies inside.
bool clipSegment(const Vec2& a, const Vec2& b, double x0, double y0, double x1, double y1,
                 double& s0, double& s1) {
  const Vec2 d = b - a;
  const double p[4] = {-d.x(), d.x(), -d.y(), d.y()};
  const double q[4] = {a.x() - x0, x1 - a.x(), a.y() - y0, y1 - a.y()};
  s0 = 0.0;
  s1 = 1.0;
  for (int k = 0; k < 4; ++k) {
    if (p[k] == 0.0) {
      if (q[k] < 0.0) return false;  // parallel to this edge and outside it
      continue;
    }
    const double t = q[k] / p[k];
    if (p[k] < 0.0) {
      s0 = std::max(s0, t);
    } else {
      s1 = std::min(s1, t);
    }
  }
  return s0 <= s1;
}

/// Marks the tiles a primitive covers: capsules along their projected axis, others by their
/// bounding sphere's image.
void markPrimitive(const CameraRenderer& r, const Primitive& p, TileMask& mask, TimeUs period_us) {
  const CameraModel& cam = r.camera();
  if (p.kind == Primitive::Kind::Capsule) {
    const auto ua = projectWithJacobian(cam, p.a);
    const auto ub = projectWithJacobian(cam, p.b);
    if (ua && ub && ua->depth_m > p.radius_m + 0.05 && ub->depth_m > p.radius_m + 0.05) {
      const double z = std::min(ua->depth_m, ub->depth_m) - p.radius_m;
      const double rad = 1.15 * std::max(cam.fx_px, cam.fy_px) * p.radius_m / z + 2.0 + 4.0;
      // Discs along the part of the projected axis whose discs can reach the image (an end near
      // the camera's plane projects far outside it); a disc wider than the image marks the
      // rectangle of the whole capsule instead.
      if (rad < double(std::max(cam.width_px, cam.height_px))) {
        double s0 = 0.0, s1 = 1.0;
        if (!clipSegment(ua->uv_px, ub->uv_px, -rad, -rad, cam.width_px + rad, cam.height_px + rad,
                         s0, s1))
          return;  // no disc reaches the image
        const Vec2 a = ua->uv_px + (ub->uv_px - ua->uv_px) * s0;
        const Vec2 b = ua->uv_px + (ub->uv_px - ua->uv_px) * s1;
        const int n = std::max(1, int(std::ceil((b - a).norm() / 8.0)));
        for (int i = 0; i <= n; ++i) mask.markDisc(a + (b - a) * (double(i) / n), rad, period_us);
        return;
      }
    }
  }
  mask.markRect(r.rectOf(p), period_us);
}

}  // namespace

struct EventCameraSimulation::Impl {
  Impl(const CameraRenderer& r, const DynamicScene& sc, const EventSensorConfig& sensor_config,
       std::uint64_t seed, TimeUs t0, TimeUs t1, const EventCameraSimOptions& o)
      : renderer(r),
        scene(sc),
        opt(o),
        cam(r.camera()),
        sensor(cam.width_px, cam.height_px, sensor_config, seed),
        t0_us(t0),
        t1_us(t1),
        now_us(t0),
        mask(cam.width_px, cam.height_px) {
    // Initial image: background with everything at t0.
    std::vector<float> image = renderer.background();
    scene.primitives(toSeconds(t0_us), prims);
    {
      const PixelRect all{0, 0, cam.width_px, cam.height_px};
      const PixelRect reg = regionOf(renderer, prims).intersect(all);
      if (!reg.empty()) {
        std::vector<float> b(std::size_t(reg.area()));
        renderer.renderLuma(reg, prims, b.data());
        for (int y = reg.y0; y < reg.y1; ++y) {
          std::copy_n(&b[std::size_t(y - reg.y0) * reg.width()], reg.width(),
                      &image[std::size_t(y) * cam.width_px + reg.x0]);
        }
      }
    }
    sensor.reset(image.data(), t0_us);
    step = std::max<TimeUs>(1, opt.player_step_us);
    // The slow period is a whole number of steps.
    slow_step = std::max<TimeUs>(1, opt.player_slow_step_us / step) * step;
    // Pixels keep being rendered after a moving thing has left them until their photoreceptor
    // low-pass has settled (8 time constants), so that no late crossing can fall behind the
    // drain watermark.
    trailing = opt.trailing_us;
    if (sensor_config.cutoff_hz > 0) {
      trailing = std::max<TimeUs>(
          trailing, TimeUs(std::ceil(8.0 * 1e6 / (2.0 * kPi * sensor_config.cutoff_hz))));
    }
    trail_steps = int((trailing + step - 1) / step);
    trigger_period = opt.trigger_rate_hz > 0 ? TimeUs(std::llround(1e6 / opt.trigger_rate_hz)) : 0;
    if (trigger_period > 0)
      next_trigger = ((t0_us + trigger_period - 1) / trigger_period) * trigger_period;
  }

  void renderAndUpdate(const PixelRect& reg, TimeUs t) {
    if (reg.empty()) return;
    buf.resize(std::size_t(reg.area()));
    renderer.renderLuma(reg, prepared, buf.data());
    sensor.update(reg.x0, reg.y0, reg.width(), reg.height(), buf.data(), t);
    rec.sim.renders++;
    rec.sim.rendered_pixels += std::uint64_t(reg.area());
  }

  /// Screen region of the ball at a time.
  PixelRect ballRegion(TimeUs t) {
    tmp.clear();
    scene.ballPrimitives(toSeconds(t), tmp);
    return regionOf(renderer, tmp);
  }
  bool ballPixel(TimeUs t, Vec2& uv) {
    tmp.clear();
    scene.ballPrimitives(toSeconds(t), tmp);
    if (tmp.empty()) return false;
    const auto p = project(cam, tmp.front().a);
    if (!p) return false;
    uv = *p;
    return true;
  }

  /// Image motion of one primitive between two of its poses (the largest of its points:
  /// centre, or capsule ends); infinite when it leaves the front of the camera.
  double primitiveMotionPx(const Primitive& pa, const Primitive& pb) const {
    double worst = 0;
    const bool cap = pa.kind == Primitive::Kind::Capsule;
    for (int e = 0; e < (cap ? 2 : 1); ++e) {
      const auto ua = project(cam, e ? pa.b : pa.a);
      const auto ub = project(cam, e ? pb.b : pb.a);
      if (!ua || !ub) {
        if (ua.has_value() != ub.has_value()) return std::numeric_limits<double>::infinity();
        continue;  // behind the camera at both times
      }
      worst = std::max(worst, (*ub - *ua).norm());
    }
    return worst;
  }

  /// Largest image motion of the moving things other than the ball between two times;
  /// infinite when one leaves the front of the camera.
  double motionPx(TimeUs ta, TimeUs tb) {
    at_a.clear();
    at_b.clear();
    scene.playerPrimitives(toSeconds(ta), at_a);
    scene.playerPrimitives(toSeconds(tb), at_b);
    if (at_a.size() != at_b.size()) return std::numeric_limits<double>::infinity();
    double worst = 0;
    for (std::size_t i = 0; i < at_a.size(); ++i) {
      worst = std::max(worst, primitiveMotionPx(at_a[i], at_b[i]));
    }
    return worst;
  }

  /// Whether the step from t_us is a slow one.
  bool slowStepFrom(TimeUs t_us) {
    return slow_step > step && motionPx(t_us, t_us + slow_step) <= opt.player_slow_px_per_step;
  }
  /// The same from the player primitives at t_us and one slow period later.
  bool slowStepFrom(const std::vector<Primitive>& now, const std::vector<Primitive>& later) const {
    if (slow_step <= step) return false;
    if (now.size() != later.size()) return false;  // motionPx: infinite
    for (std::size_t i = 0; i < now.size(); ++i) {
      if (!(primitiveMotionPx(now[i], later[i]) <= opt.player_slow_px_per_step)) return false;
    }
    return true;
  }

  /// Marks the tiles of everything that moves over the mask's window around tk: from one slow
  /// period ahead (so that a pixel is updated just before it changes) back over the trailing
  /// window (so that it settles), each with its render period. Without slow tiles that is the
  /// step for everything. With them, a player's primitive that moves at most
  /// player_slow_px_per_step in the image over the slow period before and after tk gets the slow
  /// period, and twice it when it moves at most still_px over twice that period (the motion over
  /// one period doubled); the ball, discs (rackets: their centre does not show them turning) and
  /// boxes always get the step. Leaves the player primitives at tk in samples[ahead] and those
  /// one slow period later in samples[0].
  void markMovingThings(TimeUs tk) {
    mask.clear();
    const int ahead = int(slow_step / step);
    const std::size_t n_samples = std::size_t(ahead + trail_steps + 1);
    if (samples.size() < n_samples) samples.resize(n_samples);
    for (int s = -ahead; s <= trail_steps; ++s) {
      const TimeUs t = tk - s * step;
      tmp.clear();
      scene.ballPrimitives(toSeconds(t), tmp);
      for (const auto& p : tmp) markPrimitive(renderer, p, mask, step);
      auto& players = samples[std::size_t(s + ahead)];
      players.clear();
      scene.playerPrimitives(toSeconds(t), players);
    }
    const auto& now = samples[std::size_t(ahead)];
    const auto& later = samples[0];
    const auto& before = samples[std::size_t(std::min(2 * ahead, ahead + trail_steps))];
    period.assign(now.size(), step);
    if (opt.slow_tiles && slow_step > step && later.size() == now.size() &&
        before.size() == now.size()) {
      // A tile unrendered for a period must not miss events that are due: its events are made
      // at its next render, which the drain watermark (trailing + slow_step behind) must not
      // have passed.
      const TimeUs longest = 2 * slow_step <= trailing + slow_step ? 2 * slow_step : slow_step;
      const double limit = opt.player_slow_px_per_step;
      for (std::size_t i = 0; i < now.size(); ++i) {
        const auto kind = now[i].kind;
        if (kind != Primitive::Kind::Capsule && kind != Primitive::Kind::Sphere) continue;
        const double moved =
            std::max(primitiveMotionPx(now[i], later[i]), primitiveMotionPx(before[i], now[i]));
        if (moved <= limit) period[i] = 2 * moved <= opt.still_px ? longest : slow_step;
      }
    }
    for (std::size_t k = 0; k < n_samples; ++k) {
      const auto& players = samples[k];
      for (std::size_t i = 0; i < players.size(); ++i) {
        markPrimitive(renderer, players[i], mask, i < period.size() ? period[i] : step);
      }
    }
  }

  /// Events wait in `window` (time-ordered) until they are older than the reorder window; a
  /// drained batch normally starts after the window's end and is appended, a late one is merged
  /// in.
  void accept(TimeUs emit_before) {
    const auto byTime = [](const Event& a, const Event& b) {
      return a.t_us != b.t_us ? a.t_us < b.t_us : (a.y != b.y ? a.y < b.y : a.x < b.x);
    };
    if (!drained.empty()) {
      TimeUs floor =
          rec.events.empty() ? std::numeric_limits<TimeUs>::min() : rec.events.back().t_us;
      std::size_t keep = 0;
      for (const auto& e : drained) {
        if (e.t_us < floor) {
          ++rec.sim.late_dropped;
        } else {
          drained[keep++] = e;
        }
      }
      drained.resize(keep);
      const std::size_t mid = window.size();
      window.insert(window.end(), drained.begin(), drained.end());
      if (mid > head && mid < window.size() && byTime(window[mid], window[mid - 1])) {
        std::inplace_merge(window.begin() + long(head), window.begin() + long(mid), window.end(),
                           byTime);
      }
    }
    std::size_t n = head;
    while (n < window.size() && window[n].t_us < emit_before) ++n;
    if (n > head) {
      rec.events.insert(rec.events.end(), window.begin() + long(head), window.begin() + long(n));
      head = n;
    }
    // Erasing the output front every step would move the whole reorder window each time.
    if (head > 0 && head * 2 >= window.size()) {
      window.erase(window.begin(), window.begin() + long(head));
      head = 0;
    }
  }

  /// One step from now_us: the ball's sub-steps, then the players' full step.
  void stepOnce() {
    const TimeUs tk_prev = now_us;
    TimeUs this_step = step;
    const bool slow = next_slow_from == tk_prev ? next_slow : slowStepFrom(tk_prev);
    if (slow) {
      this_step = slow_step;
      rec.sim.slow_steps++;
    }
    rec.sim.steps++;
    const TimeUs tk = std::min(t1_us, tk_prev + this_step);
    // Ball sub-steps in (tk_prev, tk).
    Vec2 uv0, uv1;
    int m = 1;
    if (ballPixel(tk_prev, uv0) && ballPixel(tk, uv1)) {
      const double px = (uv1 - uv0).norm();
      m = std::max(1, int(std::ceil(px / opt.ball_max_px_per_step)));
      m = std::min<int>(m, int(std::max<TimeUs>(1, (tk - tk_prev) / opt.ball_min_step_us)));
    }
    for (int j = 1; j < m; ++j) {
      const TimeUs tj = tk_prev + (tk - tk_prev) * j / m;
      const TimeUs dj = (tk - tk_prev) / m;
      PixelRect reg = ballRegion(tj).unite(ballRegion(tj - dj)).unite(ballRegion(tj + dj));
      reg = reg.unite(ballRegion(tj - trailing / 2)).unite(ballRegion(tj - trailing));
      prims.clear();
      scene.primitives(toSeconds(tj), prims);
      renderer.prepare(prims, prepared, &reg);
      renderAndUpdate(reg, tj);
      rec.sim.ball_substeps++;
    }
    // Full step: the tiles that moving things touch (markMovingThings), those of slow things
    // only when the next step would leave them unrendered for longer than their period; the next
    // step's length is decided here for that, and used by that step.
    markMovingThings(tk);
    const auto& players_now = samples[std::size_t(slow_step / step)];
    next_slow = slowStepFrom(players_now, samples[0]);
    next_slow_from = tk;
    mask.runs(runs, tk, next_slow ? slow_step : step);
    prims.clear();
    scene.ballPrimitives(toSeconds(tk), prims);  // as scene.primitives(): the ball first
    prims.insert(prims.end(), players_now.begin(), players_now.end());
    renderer.prepare(prims, prepared);
    for (const auto& reg : runs) renderAndUpdate(reg, tk);
    sensor.addNoise(tk_prev, tk);
    // Triggers in [tk_prev, tk).
    while (trigger_period > 0 && next_trigger < tk) {
      if (next_trigger >= tk_prev) {
        rec.triggers.push_back(TriggerEvent{next_trigger, 1, 0});
        rec.triggers.push_back(TriggerEvent{next_trigger + opt.trigger_pulse_us, 0, 0});
      }
      next_trigger += trigger_period;
    }
    // Events older than the trailing window cannot be produced any more.
    drained.clear();
    sensor.drain(tk - trailing - slow_step, drained);
    accept(tk - trailing - slow_step - opt.reorder_window_us);
    now_us = tk;
  }

  const CameraRenderer& renderer;
  const DynamicScene& scene;
  EventCameraSimOptions opt;
  const CameraModel& cam;
  EventCameraRecording rec;
  EventSensor sensor;
  TimeUs t0_us, t1_us;
  TimeUs now_us;  ///< the start of the next step
  bool finished = false;
  std::vector<float> buf;
  PreparedScene prepared;  // the moving primitives of the current instant, for this camera
  std::vector<Primitive> prims, tmp, at_a, at_b;
  std::vector<std::vector<Primitive>> samples;  ///< player primitives over the mask's window
  std::vector<TimeUs> period;                   ///< render period per player primitive, this step
  bool next_slow = false;
  TimeUs next_slow_from = std::numeric_limits<TimeUs>::min();  ///< next_slow is for this step
  TimeUs step = 1, slow_step = 1, trailing = 0;
  int trail_steps = 0;
  TileMask mask;
  std::vector<PixelRect> runs;
  std::vector<Event> drained;
  std::vector<Event> window;
  std::size_t head = 0;  // window[0, head) has been output; compacted now and then
  TimeUs next_trigger = 0, trigger_period = 0;
};

EventCameraSimulation::EventCameraSimulation(const CameraRenderer& renderer,
                                             const DynamicScene& scene,
                                             const EventSensorConfig& sensor_config,
                                             std::uint64_t seed, TimeUs t0_us, TimeUs t1_us,
                                             const EventCameraSimOptions& options)
    : impl_(std::make_unique<Impl>(renderer, scene, sensor_config, seed, t0_us, t1_us, options)) {}

EventCameraSimulation::~EventCameraSimulation() = default;
EventCameraSimulation::EventCameraSimulation(EventCameraSimulation&&) noexcept = default;
EventCameraSimulation& EventCameraSimulation::operator=(EventCameraSimulation&&) noexcept = default;

TimeUs EventCameraSimulation::time() const {
  return std::min(impl_->now_us, impl_->t1_us);
}

bool EventCameraSimulation::done() const {
  return impl_->now_us >= impl_->t1_us;
}

double EventCameraSimulation::doneFraction() const {
  const TimeUs span = impl_->t1_us - impl_->t0_us;
  return span > 0 ? std::clamp(double(time() - impl_->t0_us) / double(span), 0.0, 1.0) : 1.0;
}

void EventCameraSimulation::advanceTo(TimeUs t_us) {
  if (impl_->finished) throw Error("EventCameraSimulation::advanceTo after finish");
  while (impl_->now_us < impl_->t1_us && impl_->now_us < t_us) impl_->stepOnce();
}

EventCameraRecording EventCameraSimulation::finish() {
  Impl& s = *impl_;
  if (s.finished) throw Error("EventCameraSimulation::finish called twice");
  advanceTo(s.t1_us);
  s.finished = true;
  s.drained.clear();
  s.sensor.drain(s.t1_us + 1, s.drained);
  s.accept(std::numeric_limits<TimeUs>::max());
  auto& triggers = s.rec.triggers;
  std::sort(triggers.begin(), triggers.end(),
            [](const TriggerEvent& a, const TriggerEvent& b) { return a.t_us < b.t_us; });
  while (!triggers.empty() && triggers.back().t_us >= s.t1_us) triggers.pop_back();
  s.rec.sensor = s.sensor.eventCount();
  return std::move(s.rec);
}

EventCameraRecording simulateEventCamera(const CameraRenderer& renderer, const DynamicScene& scene,
                                         const EventSensorConfig& sensor_config, std::uint64_t seed,
                                         TimeUs t0_us, TimeUs t1_us,
                                         const EventCameraSimOptions& opt) {
  EventCameraSimulation sim(renderer, scene, sensor_config, seed, t0_us, t1_us, opt);
  return sim.finish();
}

void simulateEventCameras(std::size_t n,
                          const std::function<EventCameraSimulation(std::size_t)>& make,
                          const std::function<void(std::size_t, EventCameraRecording&&)>& finished,
                          int threads, const std::vector<std::function<void()>>& other_jobs,
                          TimeUs chunk_us, const std::function<void(double)>& progress) {
  if (chunk_us <= 0) throw Error("simulateEventCameras: chunk_us must be positive");
  struct Slot {
    std::optional<EventCameraSimulation> sim;
    bool busy = false, finished = false;
    TimeUs time_us = std::numeric_limits<TimeUs>::min();  // not made yet: first in line
    double fraction = 0;                                  // of its span, as of its last chunk
  };
  std::vector<Slot> slots(n);
  std::mutex m;
  std::condition_variable cv;
  std::size_t next_other = 0, left = n, others_done = 0;
  // The first failure, rethrown as it was (its type too: out of memory stays std::bad_alloc).
  std::exception_ptr first_error;
  bool failed = false;
  const auto fail = [&](const std::exception&) {  // with m held, inside the handler
    if (!failed) first_error = std::current_exception();
    failed = true;
  };
  const std::size_t work = n + other_jobs.size();
  // With m held: the share done, reported (unlocked) by the calling thread only.
  const auto doneShare = [&] {
    double done = double(others_done);
    for (const Slot& s : slots) done += s.finished ? 1.0 : s.fraction;
    return work ? done / double(work) : 1.0;
  };
  const auto report = [&](std::unique_lock<std::mutex>& lock, bool caller) {
    if (!caller || !progress) return;
    const double f = doneShare();
    lock.unlock();
    progress(f);
    lock.lock();
  };
  const auto worker = [&](bool caller) {
    std::unique_lock<std::mutex> lock(m);
    while (!failed) {
      if (next_other < other_jobs.size()) {
        const std::size_t j = next_other++;
        lock.unlock();
        try {
          other_jobs[j]();
          lock.lock();
          ++others_done;
        } catch (const std::exception& e) {
          lock.lock();
          fail(e);
        }
        report(lock, caller);
        continue;
      }
      std::size_t k = n;
      for (std::size_t i = 0; i < n; ++i) {
        if (!slots[i].busy && !slots[i].finished && (k == n || slots[i].time_us < slots[k].time_us))
          k = i;
      }
      if (k == n) {
        if (left == 0) break;
        cv.wait(lock);  // the cameras left are being advanced by other threads
        continue;
      }
      Slot& slot = slots[k];
      slot.busy = true;
      lock.unlock();
      bool complete = false;
      TimeUs t = 0;
      double fraction = 0;
      try {
        if (!slot.sim) slot.sim.emplace(make(k));
        slot.sim->advanceTo(slot.sim->time() + chunk_us);
        if (slot.sim->done()) {
          EventCameraRecording rec = slot.sim->finish();
          slot.sim.reset();
          finished(k, std::move(rec));
          complete = true;
        } else {
          t = slot.sim->time();
          fraction = slot.sim->doneFraction();
        }
        lock.lock();
      } catch (const std::exception& e) {
        lock.lock();
        fail(e);
        slot.sim.reset();
        complete = true;
      }
      slot.busy = false;
      slot.time_us = t;
      slot.fraction = fraction;
      if (complete) {
        slot.finished = true;
        --left;
      }
      cv.notify_all();
      report(lock, caller);
    }
    cv.notify_all();
  };
  const int n_threads =
      int(std::max<std::size_t>(1, std::min<std::size_t>(std::max(threads, 1), work)));
  std::vector<std::thread> pool;
  for (int i = 1; i < n_threads; ++i) pool.emplace_back(worker, false);
  worker(true);
  for (auto& th : pool) th.join();
  if (failed) std::rethrow_exception(first_error);
}

BallView viewBall(const CameraRenderer& renderer, const DynamicScene& scene, double t_s) {
  BallView v;
  v.t_us = TimeUs(std::llround(t_s * 1e6));
  const auto& traj = scene.rally().trajectory;
  if (traj.empty() || t_s < traj.startTime() || t_s > traj.endTime()) return v;
  const CameraModel& cam = renderer.camera();
  const auto s = traj.stateAt(t_s);
  const double r = traj.flight().radius_m;
  const auto pr = projectWithJacobian(cam, s.p_m);
  if (!pr) return v;
  v.in_front = true;
  v.centre_px = pr->uv_px;
  v.in_image = inImage(cam, v.centre_px);
  v.radius_px = apparentRadius(cam, s.p_m, r);
  v.velocity_px_per_ms = pr->J_px_per_m * s.v_mps * 1e-3;
  // Occlusion: rays from the camera to the centre and to 16 points on the rim of the silhouette.
  std::vector<Primitive> others;
  scene.playerPrimitives(t_s, others);
  const Vec3 o = cam.world_from_camera.t;
  const Vec3 to_ball = s.p_m - o;
  const double dist = to_ball.norm();
  const Vec3 axis = to_ball / dist;
  Vec3 e1 = axis.cross(Vec3::UnitZ());
  if (e1.norm() < 1e-6) e1 = axis.cross(Vec3::UnitX());
  e1.normalize();
  const Vec3 e2 = axis.cross(e1);
  int hidden = 0, total = 0;
  const std::vector<Primitive>& statics = renderer.staticPrimitives();
  for (int k = -1; k < 16; ++k) {
    Vec3 target = s.p_m;
    if (k >= 0) {
      const double a = 2 * kPi * k / 16.0;
      target += 0.9 * r * (std::cos(a) * e1 + std::sin(a) * e2);
    }
    const Vec3 d = (target - o).normalized();
    const double t_ball = (target - o).norm() - 0.9 * r;
    bool blocked = false;
    Hit h;
    for (const auto& p : others) {
      if (intersect(p, o, d, t_ball, h)) {
        blocked = true;
        break;
      }
    }
    for (std::size_t i = 0; !blocked && i < statics.size(); ++i) {
      if (intersect(statics[i], o, d, t_ball, h)) blocked = true;
    }
    hidden += blocked;
    ++total;
  }
  v.occluded = double(hidden) / double(total);
  return v;
}

}  // namespace rallies::sim
