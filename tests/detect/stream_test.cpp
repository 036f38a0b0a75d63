// The detector over a camera's event stream (`rallies detect`): the shipped model on a short
// simulated recording, in crop mode (whole sensor until found, then crops that follow the ball)
// and on the whole sensor, against the simulator's truth; and the errors for bad options.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>

#include "rallies/core/error.hpp"
#include "rallies/detect/samples.hpp"
#include "rallies/detect/stream.hpp"
#include "rallies/test_support/short_recording.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::detect {
namespace {
namespace fs = std::filesystem;

class DetectStream : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path parent = test_support::tempPath("detect_stream");
    fs::remove_all(parent);
    dir_ = test_support::writeShortRecording(parent, "elite", 5, {"ev_a1"}, 1.0);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_.parent_path()); }
  static fs::path dir_;
};
fs::path DetectStream::dir_;

/// The first time the ball is visible and moving in the camera.
TimeUs firstFlight(const CameraData& cam) {
  for (const auto& l : cam.labels)
    if (l.visible && std::hypot(l.ball.vx_px_per_ms, l.ball.vy_px_per_ms) > 1.0) return l.t_us;
  return -1;
}

/// Distance from each detection to the truth at its time (px).
std::vector<double> errors(const CameraData& cam, const std::vector<Detection>& dets) {
  std::vector<double> e;
  for (const auto& d : dets) {
    const auto it =
        std::lower_bound(cam.labels.begin(), cam.labels.end(), d.t_us,
                         [](const CameraData::Label& l, TimeUs t) { return l.t_us < t; });
    if (it == cam.labels.end() || !it->visible) continue;
    e.push_back(std::hypot(d.x_px - it->ball.x_px, d.y_px - it->ball.y_px));
  }
  return e;
}

TEST_F(DetectStream, CropsFollowTheBallAfterAWholeSensorSearch) {
  const auto cams = loadRecordingCameras(dir_, LabelSource::Truth, {"ev_a1"});
  const CameraData& cam = cams.front();
  const TimeUs t = firstFlight(cam);
  ASSERT_GT(t, 0) << "the ball never flies in view";
  Detector model(fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt");
  StreamOptions o;
  o.crop_px = 96;
  o.start_us = t + 5000;
  o.end_us = t + 155000;
  const auto r = detectStream(model, cam.events, cam.width_px, cam.height_px, o);
  EXPECT_EQ(r.windows, 61u);  // every 2.5 ms over 150 ms
  EXPECT_GE(r.full_frame_windows, 1u);
  EXPECT_LT(r.full_frame_windows, r.windows / 4);  // found, then followed in crops
  EXPECT_GT(r.detections.size(), r.windows * 7 / 10);
  auto e = errors(cam, r.detections);
  ASSERT_GT(e.size(), r.windows / 2);
  std::sort(e.begin(), e.end());
  EXPECT_LT(e[e.size() / 2], 2.0);  // median error
  for (std::size_t i = 1; i < r.detections.size(); ++i)
    EXPECT_GT(r.detections[i].t_us, r.detections[i - 1].t_us);

  // The whole sensor every window: as many windows, all of them whole.
  StreamOptions full = o;
  full.crop_px = 0;
  full.end_us = t + 5000 + 10 * 2500;
  const auto f = detectStream(model, cam.events, cam.width_px, cam.height_px, full);
  EXPECT_EQ(f.windows, 11u);
  EXPECT_EQ(f.full_frame_windows, f.windows);
  auto ef = errors(cam, f.detections);
  ASSERT_FALSE(ef.empty());
  std::sort(ef.begin(), ef.end());
  EXPECT_LT(ef[ef.size() / 2], 2.0);

  // A start off the grid of window ends (multiples of the period plus the window) is rounded up
  // to it: the same time stamps as without a start, so that cameras can be tracked together.
  StreamOptions off = full;
  off.start_us = t + 5000 + 1300;
  off.end_us = off.start_us + 5 * 2500;
  const auto g = detectStream(model, cam.events, cam.width_px, cam.height_px, off);
  ASSERT_FALSE(g.detections.empty());
  const TimeUs window = model.config().input.window_us;
  for (const Detection& d : g.detections) {
    EXPECT_EQ((d.t_us - window) % 2500, 0) << d.t_us;
    EXPECT_GE(d.t_us, off.start_us);
  }
  EXPECT_LT(g.detections.front().t_us, off.start_us + 2500);
}

/// Two runs give the same windows and the same answers.
void expectSameRun(const StreamResult& a, const StreamResult& b) {
  EXPECT_EQ(a.windows, b.windows);
  EXPECT_EQ(a.full_frame_windows, b.full_frame_windows);
  ASSERT_EQ(a.detections.size(), b.detections.size());
  for (std::size_t i = 0; i < a.detections.size(); ++i) {
    const Detection &p = a.detections[i], &q = b.detections[i];
    EXPECT_EQ(p.t_us, q.t_us);
    EXPECT_EQ(p.x_px, q.x_px);
    EXPECT_EQ(p.y_px, q.y_px);
    EXPECT_EQ(p.r_px, q.r_px);
    EXPECT_EQ(p.vx_px_per_ms, q.vx_px_per_ms);
    EXPECT_EQ(p.confidence, q.confidence);
  }
}

TEST_F(DetectStream, ChunkedEventsGiveTheSameAnswersAsTheWholeStream) {
  const auto cams = loadRecordingCameras(dir_, LabelSource::Truth, {"ev_a1"});
  const CameraData& cam = cams.front();
  const TimeUs t = firstFlight(cam);
  ASSERT_GT(t, 0);
  Detector model(fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt");
  StreamOptions o;
  o.crop_px = 96;
  o.start_us = t + 5000;
  o.duration_us = 100000;
  // The stream with, at each window's end T, twenty more events stamped T (copies of the twenty
  // before), and chunks cut after the first of them: a window must not run before every event
  // of its end's time stamp has come.
  std::vector<Event> events;
  std::vector<std::size_t> cuts;  // chunk ends
  {
    TimeUs T = o.start_us;
    for (const Event& e : cam.events) {
      if (e.t_us > T && events.size() >= 20 && T <= o.start_us + o.duration_us) {
        for (int k = 0; k < 20; ++k) {
          Event c = events[events.size() - 20];
          c.t_us = T;
          events.push_back(c);
          if (k == 0) cuts.push_back(events.size());
        }
        T += o.period_us;
      }
      events.push_back(e);
    }
  }
  ASSERT_EQ(cuts.size(), 41u);
  const StreamResult whole = detectStream(model, events, cam.width_px, cam.height_px, o);
  EXPECT_EQ(whole.windows, 41u);  // every 2.5 ms over 100 ms
  ASSERT_GT(whole.detections.size(), 30u);

  // Chunks of random sizes, from one event to a few thousand, cut there and anywhere else, as a
  // camera or a file reader delivers them.
  std::mt19937 rng(7);
  StreamDetector sd(model, cam.width_px, cam.height_px, o);
  std::size_t at = 0, chunks = 0, next_cut = 0, held = 0;
  while (at < events.size() && !sd.done()) {
    std::size_t end = std::min(events.size(), at + 1 + rng() % 3000);
    while (next_cut < cuts.size() && cuts[next_cut] <= at) ++next_cut;
    if (next_cut < cuts.size() && cuts[next_cut] < end) end = cuts[next_cut];
    sd.accept(std::span(events).subspan(at, end - at));
    held = std::max(held, sd.heldEvents());
    at = end;
    ++chunks;
  }
  // Memory: the events of a window and a period, a chunk, and passed ones until compaction, not
  // the stream up to the start (before, every event up to the first window was held).
  std::size_t most_in_window = 0;
  for (std::size_t i = 0, j = 0; j < events.size(); ++j) {
    while (events[j].t_us - events[i].t_us > 7500) ++i;
    most_in_window = std::max(most_in_window, j - i + 1);
  }
  const auto before_start = std::size_t(
      std::partition_point(events.begin(), events.end(),
                           [&](const Event& e) { return e.t_us <= o.start_us - 5000; }) -
      events.begin());
  EXPECT_LE(held, 2 * (most_in_window + 3000) + 4097);
  EXPECT_LT(held, before_start) << "the events before the start are let go";
  sd.finish();
  EXPECT_TRUE(sd.done());
  const std::span<const Event> rest = std::span(events).subspan(at);
  EXPECT_FALSE(rest.empty()) << "reading stops once the last window asked for has run";
  EXPECT_GT(chunks, 41u);
  expectSameRun(whole, sd.result());
  // More events after the last window change nothing.
  sd.accept(rest);
  expectSameRun(whole, sd.result());

  // The progress callback slices the stream by periods: the same run, the fraction rising to 1.
  std::vector<double> seen;
  expectSameRun(whole, detectStream(model, events, cam.width_px, cam.height_px, o,
                                    [&](double f) { seen.push_back(f); }));
  ASSERT_FALSE(seen.empty());
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
  EXPECT_EQ(seen.back(), 1.0);

  // Events out of time order, and a stream without events, are clear errors.
  StreamDetector late(model, cam.width_px, cam.height_px, o);
  late.accept(std::span(cam.events).subspan(100, 10));
  EXPECT_THROW(late.accept(std::span(cam.events).first(10)), Error);
  StreamDetector none(model, cam.width_px, cam.height_px, o);
  EXPECT_THROW(none.finish(), Error);
}

TEST_F(DetectStream, NoConfidentBallWhereTheBallsEventsAreRemoved) {
  // Windows without a visible ball: the crops around the ball with the ball's own events taken
  // out (within 4 radii of its true position at each event's time), and an empty crop.
  const auto cams = loadRecordingCameras(dir_, LabelSource::Truth, {"ev_a1"});
  const CameraData& cam = cams.front();
  const TimeUs t0 = firstFlight(cam);
  ASSERT_GT(t0, 0);
  Detector model(fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt");
  const InputSpec base = model.config().input;
  const auto truthAt = [&](TimeUs t) {
    return *std::lower_bound(cam.labels.begin(), cam.labels.end(), t,
                             [](const CameraData::Label& l, TimeUs u) { return l.t_us < u; });
  };
  int with_ball = 0, without_ball = 0, windows = 0;
  for (TimeUs t = t0 + 10000; t <= t0 + 100000; t += 10000) {
    const auto l = truthAt(t);
    if (!l.visible) continue;
    ++windows;
    std::vector<Event> kept;
    for (const Event& e : cam.window(t, base.window_us)) {
      const auto le = truthAt(e.t_us);
      if (std::hypot(e.x - le.ball.x_px, e.y - le.ball.y_px) > 4 * le.ball.r_px + 2)
        kept.push_back(e);
    }
    InputSpec spec = base;
    spec.width_px = spec.height_px = 96;
    const int x0 = cropOrigin(l.ball.x_px, 96, cam.width_px);
    const int y0 = cropOrigin(l.ball.y_px, 96, cam.height_px);
    for (const bool remove : {false, true}) {
      std::vector<float> input(spec.size());
      const auto ev = remove ? std::span<const Event>(kept) : cam.window(t, base.window_us);
      renderCrop(ev, t, spec, x0, y0, {}, input);
      const Detector::Input in{input, x0, y0, t};
      const auto d = model.detect(std::span(&in, 1), 96, 96, 0.5);
      (remove ? without_ball : with_ball) += !d[0].empty();
    }
  }
  ASSERT_GE(windows, 5);
  EXPECT_GE(with_ball, windows - 1);  // the same crops with the ball: found
  EXPECT_LE(without_ball, 1);
  // An empty crop.
  InputSpec spec = base;
  spec.width_px = spec.height_px = 96;
  std::vector<float> zero(spec.size(), 0.0F);
  const Detector::Input in{zero, 0, 0, 0};
  EXPECT_TRUE(model.detect(std::span(&in, 1), 96, 96, 0.5)[0].empty());
}

TEST_F(DetectStream, FlipAveragingAnswersAMirroredCropWithTheMirroredAnswer) {
  const auto cams = loadRecordingCameras(dir_, LabelSource::Truth, {"ev_a1"});
  const CameraData& cam = cams.front();
  const TimeUs t0 = firstFlight(cam);
  ASSERT_GT(t0, 0);
  Detector model(fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt");
  EXPECT_FALSE(model.flipAveraging());
  model.setFlipAveraging(true);
  InputSpec spec = model.config().input;
  spec.width_px = spec.height_px = 96;
  int compared = 0;
  for (TimeUs t = t0 + 10000; t <= t0 + 100000; t += 10000) {
    const auto l =
        *std::lower_bound(cam.labels.begin(), cam.labels.end(), t,
                          [](const CameraData::Label& lb, TimeUs u) { return lb.t_us < u; });
    if (!l.visible) continue;
    const int x0 = cropOrigin(l.ball.x_px, 96, cam.width_px);
    const int y0 = cropOrigin(l.ball.y_px, 96, cam.height_px);
    std::vector<float> plain(spec.size()), mirrored(spec.size());
    renderCrop(cam.window(t, spec.window_us), t, spec, x0, y0, {}, plain);
    renderCrop(cam.window(t, spec.window_us), t, spec, x0, y0, {1.0, true, false}, mirrored);
    const Detector::Input a{plain, x0, y0, t}, b{mirrored, x0, y0, t};
    const auto da = model.detect(std::span(&a, 1), 96, 96, 0.5);
    const auto db = model.detect(std::span(&b, 1), 96, 96, 0.5);
    if (da[0].size() != 1 || db[0].size() != 1) continue;
    ++compared;
    const Detection &p = da[0][0], &m = db[0][0];
    // Mirrored about the crop's middle in the labels' convention (pixel c spans [c, c + 1)).
    EXPECT_NEAR(m.x_px, 2.0 * x0 + 96 - p.x_px, 1e-3);
    EXPECT_NEAR(m.y_px, p.y_px, 1e-3);
    EXPECT_NEAR(m.r_px, p.r_px, 1e-3);
    EXPECT_NEAR(m.vx_px_per_ms, -p.vx_px_per_ms, 1e-3);
    EXPECT_NEAR(m.vy_px_per_ms, p.vy_px_per_ms, 1e-3);
    EXPECT_NEAR(m.confidence, p.confidence, 1e-4);
    EXPECT_LT(std::hypot(p.x_px - l.ball.x_px, p.y_px - l.ball.y_px), 3.0);
  }
  EXPECT_GE(compared, 5);
}

TEST_F(DetectStream, WindowsWithoutEventsGetNoInference) {
  const auto cams = loadRecordingCameras(dir_, LabelSource::Truth, {"ev_a1"});
  const CameraData& cam = cams.front();
  const TimeUs t = firstFlight(cam);
  ASSERT_GT(t, 0) << "the ball never flies in view";
  Detector model(fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt");
  // 50 ms of flight, then the same again a second later: about 0.95 s without any event.
  std::vector<Event> part;
  for (const Event& e : cam.events)
    if (e.t_us >= t && e.t_us < t + 50000) part.push_back(e);
  ASSERT_GT(part.size(), 1000U);
  constexpr TimeUs kShift = 1'000'000;
  std::vector<Event> gapped = part;
  for (const Event& e : part) gapped.push_back({e.t_us + kShift, e.x, e.y, e.p});
  StreamOptions o;
  o.crop_px = 96;
  const auto alone = detectStream(model, part, cam.width_px, cam.height_px, o);
  const auto both = detectStream(model, gapped, cam.width_px, cam.height_px, o);
  EXPECT_EQ(alone.empty_windows, 0U);
  const TimeUs window = model.config().input.window_us;
  const TimeUs last = part.back().t_us, next = part.front().t_us + kShift;
  // The empty windows, counted over the stream's grid of window ends ([end - window, end]).
  const TimeUs first_end = (gapped.front().t_us / o.period_us + 1) * o.period_us + window;
  std::size_t ends = 0, empty = 0;
  for (TimeUs end = first_end; end <= gapped.back().t_us; end += o.period_us) {
    ++ends;
    const auto it = std::lower_bound(gapped.begin(), gapped.end(), end - window,
                                     [](const Event& e, TimeUs v) { return e.t_us < v; });
    empty += it == gapped.end() || it->t_us > end;
  }
  EXPECT_EQ(both.windows, ends);
  EXPECT_EQ(both.empty_windows, empty);
  EXPECT_GT(double(empty), 0.9 * double(next - last) / double(o.period_us));  // the gap's
  // None in the gap answers.
  for (const Detection& d : both.detections)
    EXPECT_FALSE(d.t_us > last + window && d.t_us < next) << d.t_us;
  // Before the gap, the same answers as the first part alone.
  ASSERT_GE(both.detections.size(), alone.detections.size());
  ASSERT_FALSE(alone.detections.empty());
  for (std::size_t i = 0; i < alone.detections.size(); ++i) {
    EXPECT_EQ(both.detections[i].t_us, alone.detections[i].t_us) << i;
    EXPECT_EQ(both.detections[i].x_px, alone.detections[i].x_px) << i;
  }
}

TEST_F(DetectStream, BadOptionsAreClearErrors) {
  const auto cams = loadRecordingCameras(dir_, LabelSource::Truth, {"ev_a1"});
  const CameraData& cam = cams.front();
  Detector model(fs::path(RALLIES_SOURCE_DIR) / "models/ball_w025.pt");
  const auto error = [&](const StreamOptions& o, std::span<const Event> ev) {
    try {
      (void)detectStream(model, ev, cam.width_px, cam.height_px, o);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  StreamOptions o;
  o.crop_px = 50;
  EXPECT_NE(error(o, cam.events).find("multiple of 16"), std::string::npos);
  o = StreamOptions{};
  o.start_us = 900000;
  o.end_us = 800000;
  EXPECT_NE(error(o, cam.events).find("time range"), std::string::npos);
  EXPECT_NE(error(StreamOptions{}, {}).find("no events"), std::string::npos);
  o = StreamOptions{};
  o.period_us = 0;
  EXPECT_NE(error(o, cam.events).find("period"), std::string::npos);
}

}  // namespace
}  // namespace rallies::detect
