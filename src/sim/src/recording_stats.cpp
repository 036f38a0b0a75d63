#include "rallies/sim/recording_stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>

#include "rallies/core/error.hpp"
#include "rallies/io/event_file.hpp"
#include "rallies/io/hdf5_tables.hpp"
#include "rallies/sim/recording.hpp"

namespace rallies::sim {

RecordingStats recordingStats(const std::filesystem::path& dir, double ball_margin_px,
                              const io::ReadOptions& read) {
  const RecordingInfo info = readRecordingInfo(dir, FrameFiles::Optional);
  RecordingStats rs;
  rs.dir = dir;
  rs.lab = info.lab;
  rs.preset = info.preset;
  rs.duration_s = double(info.end_us - info.start_us) * 1e-6;
  const auto truth = dir / "truth.h5";
  rs.has_truth = std::filesystem::exists(truth);
  const io::Table ball = rs.has_truth ? io::readTable(truth, "ball") : io::Table{};
  const std::size_t cvx = rs.has_truth ? ball.column("vx_mps") : 0,
                    cwx = rs.has_truth ? ball.column("wx_radps") : 0;
  for (std::size_t r = 0; r < ball.rows(); ++r) {
    rs.max_speed_mps = std::max(
        rs.max_speed_mps, Vec3(ball.at(r, cvx), ball.at(r, cvx + 1), ball.at(r, cvx + 2)).norm());
    rs.max_spin_rps = std::max(
        rs.max_spin_rps,
        Vec3(ball.at(r, cwx), ball.at(r, cwx + 1), ball.at(r, cwx + 2)).norm() / (2 * kPi));
  }
  for (std::size_t cam = 0; cam < info.event_files.size(); ++cam) {
    const auto& [name, file] = info.event_files[cam];
    const io::Table view = rs.has_truth ? io::readTable(truth, "cameras/" + name) : io::Table{};
    const std::size_t ct = rs.has_truth ? view.column("t_us") : 0,
                      cu = rs.has_truth ? view.column("u_px") : 0,
                      cr = rs.has_truth ? view.column("r_px") : 0,
                      ci = rs.has_truth ? view.column("in_image") : 0;
    const double t_first = view.rows() ? view.at(0, ct) : 0.0;
    const double dt = view.rows() > 1 ? view.at(1, ct) - view.at(0, ct) : 1000.0;
    CameraStats cs;
    cs.name = name;
    cs.duration_s = rs.duration_s;
    const TimeUs window = 100000;
    std::vector<std::uint64_t> bins(std::size_t((info.end_us - info.start_us) / window) + 1, 0);
    const TimeUs fine = 10000;
    cs.events_10ms.assign(
        std::max<std::size_t>(1, std::size_t((info.end_us - info.start_us + fine - 1) / fine)), 0);
    cs.ball_events_10ms.assign(cs.events_10ms.size(), 0);
    // The last whole window, ending at the recording's end: a recording whose length is not a
    // multiple of the window would otherwise leave its last events out of the maximum.
    const TimeUs span_us = info.end_us - info.start_us;
    std::uint64_t trailing = 0;
    cs.events_expected = cam < info.event_counts.size() ? info.event_counts[cam] : std::nullopt;
    const auto count = [&](const io::EventChunk& chunk) {
      for (const auto& e : chunk.events) {
        ++cs.events;
        const TimeUs rel = e.t_us - info.start_us;
        if (rel >= span_us - window && rel <= span_us) ++trailing;
        std::size_t fine_bin = 0;
        if (rel >= 0) {
          bins[std::min(bins.size() - 1, std::size_t(rel / window))]++;
          fine_bin = std::min(cs.events_10ms.size() - 1, std::size_t(rel / fine));
          cs.events_10ms[fine_bin]++;
        }
        if (view.rows() == 0) continue;
        const double k = std::round((double(e.t_us) - t_first) / dt);
        if (k < 0 || k >= double(view.rows())) continue;
        const std::size_t row = std::size_t(k);
        if (view.at(row, ci) < 0.5) continue;
        const double du = e.x + 0.5 - view.at(row, cu), dv = e.y + 0.5 - view.at(row, cu + 1);
        const double lim = view.at(row, cr) + ball_margin_px;
        if (du * du + dv * dv <= lim * lim) {
          ++cs.ball_events;
          if (rel >= 0) cs.ball_events_10ms[fine_bin]++;
        }
      }
    };
    try {
      cs.decode = io::forEachEventChunk(file, read, count);
    } catch (const Error& e) {
      throw EventFileError(e.what());
    }
    cs.mean_rate_mevps = rs.duration_s > 0 ? double(cs.events) / rs.duration_s * 1e-6 : 0.0;
    // Whole windows only, from the start and the one ending at the end (a partial one would
    // understate or overstate the rate).
    // A recording shorter than one window: its whole length is the only window there is.
    const std::size_t full = std::size_t((info.end_us - info.start_us) / window);
    if (full == 0) cs.max_rate_100ms_mevps = cs.mean_rate_mevps;
    for (std::size_t b = 0; b < full && b < bins.size(); ++b) {
      cs.max_rate_100ms_mevps = std::max(cs.max_rate_100ms_mevps, double(bins[b]) / 0.1 * 1e-6);
    }
    if (full > 0)
      cs.max_rate_100ms_mevps = std::max(cs.max_rate_100ms_mevps, double(trailing) / 0.1 * 1e-6);
    rs.cameras.push_back(cs);
  }
  return rs;
}

DatasetStats datasetStats(const std::vector<std::filesystem::path>& dirs, double ball_margin_px,
                          const io::ReadOptions& read) {
  std::vector<RecordingStats> recordings;
  for (const auto& d : dirs) recordings.push_back(recordingStats(d, ball_margin_px, read));
  return datasetStats(std::move(recordings));
}

DatasetStats datasetStats(std::vector<RecordingStats> recordings) {
  DatasetStats ds;
  double events = 0, camera_seconds = 0, ball = 0, events_with_truth = 0;
  std::vector<double> maxima;
  for (auto& rs : recordings) {
    ds.duration_s += rs.duration_s;
    ds.max_speed_mps = std::max(ds.max_speed_mps, rs.max_speed_mps);
    ds.max_spin_rps = std::max(ds.max_spin_rps, rs.max_spin_rps);
    double rec_events = 0, rec_camera_seconds = 0;
    for (const auto& c : rs.cameras) {
      rec_events += double(c.events);
      rec_camera_seconds += c.duration_s;
    }
    if (rec_camera_seconds > 0) {
      ds.max_recording_rate_mevps =
          std::max(ds.max_recording_rate_mevps, rec_events / rec_camera_seconds * 1e-6);
    }
    ds.has_truth = ds.has_truth || rs.has_truth;
    for (const auto& c : rs.cameras) {
      events += double(c.events);
      if (rs.has_truth) events_with_truth += double(c.events);
      ball += double(c.ball_events);
      camera_seconds += c.duration_s;
      ds.max_rate_100ms_mevps = std::max(ds.max_rate_100ms_mevps, c.max_rate_100ms_mevps);
      maxima.push_back(c.max_rate_100ms_mevps);
    }
    ds.recordings.push_back(std::move(rs));
  }
  ds.mean_rate_mevps = camera_seconds > 0 ? events / camera_seconds * 1e-6 : 0.0;
  ds.ball_share = events_with_truth > 0 ? ball / events_with_truth : 0.0;
  if (!maxima.empty()) {
    std::sort(maxima.begin(), maxima.end());
    const std::size_t n = maxima.size();
    ds.median_max_rate_100ms_mevps =
        n % 2 ? maxima[n / 2] : 0.5 * (maxima[n / 2 - 1] + maxima[n / 2]);
  }
  return ds;
}

void writeEventSeries(const DatasetStats& ds, const std::filesystem::path& path) {
  std::ofstream out(path);
  if (!out) throw Error("cannot write '" + path.string() + "'");
  out << "recording,camera,t_ms,events,ball_events,rate_mevps\n";
  char rate[32];
  for (const auto& r : ds.recordings) {
    for (const auto& cs : r.cameras) {
      for (std::size_t b = 0; b < cs.events_10ms.size(); ++b) {
        std::snprintf(rate, sizeof rate, "%.4f", cs.events_10ms[b] / 0.01 * 1e-6);
        out << r.dir.filename().string() << ',' << cs.name << ',' << b * 10 << ','
            << cs.events_10ms[b] << ',';
        if (r.has_truth) out << cs.ball_events_10ms[b];  // empty: not known without truth
        out << ',' << rate << '\n';
      }
    }
  }
  if (!out) throw Error("cannot write '" + path.string() + "'");
}

}  // namespace rallies::sim
