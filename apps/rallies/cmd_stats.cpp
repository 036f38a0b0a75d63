// rallies stats: event rates of recordings (the paper's Table I), ball vs rest.
#include <fmt/format.h>

#include <iostream>
#include <set>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/recording_stats.hpp"

namespace rallies::cli {

namespace {

// The paper's Table I row for the recordings' preset and lab, or "" when they are mixed or the
// preset is not one of the paper's.
std::string paperRow(const sim::DatasetStats& ds) {
  std::set<std::string> kinds;
  for (const auto& r : ds.recordings) kinds.insert(r.preset + "/" + r.lab);
  if (kinds.size() != 1) return "";
  const std::string& k = *kinds.begin();
  if (k == "elite/A")
    return "| paper, Table I (elite, lab A) | 1167 | 16590 | 0.8 | 1.5 | 1.5 | - | 25.9 | - |\n";
  if (k == "robot/A")
    return "| paper, Table I (robot, lab A) | 35 | 1740 | 0.6 | 0.9 | 0.9 | - | 6.5 | - |\n";
  if (k == "amateur/B")
    return "| paper, Table I (amateur, lab B) | 27 | 318 | 1.4 | 2 | 2 | - | 6.5 | - |\n";
  return "";
}

// What reading the files skipped, and files that hold another number of events than
// recording.yaml says they held when they were written: one line each, on stderr.
void warnAboutFiles(const sim::DatasetStats& ds) {
  for (const auto& r : ds.recordings) {
    for (const auto& cs : r.cameras) {
      const std::string where = fmt::format("{} ({})", r.dir.string(), cs.name);
      if (cs.decode.skipped() > 0)
        std::cerr << fmt::format(
            "note: {}: skipped {} invalid words, {} invalid events, {} truncated bytes (first: "
            "{})\n",
            where, cs.decode.invalid_words, cs.decode.invalid_events, cs.decode.truncated_bytes,
            cs.decode.first_issue);
      if (cs.events_expected && *cs.events_expected != cs.events)
        std::cerr << fmt::format(
            "warning: {}: the file holds {} events, recording.yaml says it held {} when it was "
            "written (changed or damaged since)\n",
            where, cs.events, *cs.events_expected);
    }
  }
}

}  // namespace

void addStatsCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto md = std::make_shared<bool>(false);
  auto series = std::make_shared<std::string>();
  auto skip_invalid = std::make_shared<bool>(false);
  auto* c = app.add_subcommand("stats", "Event rates of recordings: mean, max over 100 ms, ball");
  c->add_option("DIR", *dir, "A recording or a folder of recordings")->required();
  c->add_flag("--json", *json, "Print JSON");
  c->add_flag("--md", *md, "Print a markdown table against the paper's Table I");
  c->add_option("--series", *series,
                "Also write events per 10 ms bin per recording and camera to this CSV file");
  c->add_flag("--skip-invalid", *skip_invalid,
              "count the readable events of a damaged event file (RAW, DAT) and say what was "
              "skipped, instead of failing");
  c->callback([dir, json, md, series, skip_invalid] {
    prepareOutputFile(*series, "--series");
    io::ReadOptions read;
    read.skip_invalid = *skip_invalid;
    const auto ds = [&] {
      try {
        return sim::datasetStats(sim::findRecordings(*dir), 3.0, read);
      } catch (const sim::EventFileError& e) {
        if (*skip_invalid) throw;
        throw Error(std::string(e.what()) +
                    " (--skip-invalid counts what can be read and says what was skipped)");
      }
    }();
    warnAboutFiles(ds);
    if (!series->empty()) sim::writeEventSeries(ds, *series);
    if (*md) {
      std::cout
          << "| | recordings | duration (s) | mean rate (Mev/s per camera) | max rate, 100 ms "
             "(Mev/s): median over cameras / highest | highest recording's mean rate (Mev/s) | "
             "ball events | max ball speed (m/s) | max spin (rps) |\n"
             "|---|---|---|---|---|---|---|---|---|\n"
          << fmt::format("| {} | {} | {:.1f} | {:.2f} | {:.2f} / {:.2f} | {:.2f} | {} |\n",
                         ds.has_truth ? "simulated" : "recorded", ds.recordings.size(),
                         ds.duration_s, ds.mean_rate_mevps, ds.median_max_rate_100ms_mevps,
                         ds.max_rate_100ms_mevps, ds.max_recording_rate_mevps,
                         ds.has_truth
                             ? fmt::format("{:.1f} % | {:.1f} | {:.0f}", 100.0 * ds.ball_share,
                                           ds.max_speed_mps, ds.max_spin_rps)
                             : std::string("- | - | -"))
          << paperRow(ds);
      return;
    }
    if (*json) {
      nlohmann::json j;
      j["recordings"] = ds.recordings.size();
      j["duration_s"] = ds.duration_s;
      j["mean_rate_mevps"] = ds.mean_rate_mevps;
      j["max_rate_100ms_mevps"] = ds.max_rate_100ms_mevps;
      j["median_max_rate_100ms_mevps"] = ds.median_max_rate_100ms_mevps;
      j["max_recording_rate_mevps"] = ds.max_recording_rate_mevps;
      // What needs the truth is null where no recording has it (imported recordings).
      const auto known = [](bool has, double v) { return has ? nlohmann::json(v) : nullptr; };
      j["ball_event_share"] = known(ds.has_truth, ds.ball_share);
      j["max_ball_speed_mps"] = known(ds.has_truth, ds.max_speed_mps);
      j["max_spin_rps"] = known(ds.has_truth, ds.max_spin_rps);
      for (const auto& r : ds.recordings) {
        nlohmann::json rj{{"dir", r.dir.string()},
                          {"lab", r.lab},
                          {"preset", r.preset},
                          {"duration_s", r.duration_s},
                          {"has_truth", r.has_truth},
                          {"max_ball_speed_mps", known(r.has_truth, r.max_speed_mps)},
                          {"max_spin_rps", known(r.has_truth, r.max_spin_rps)}};
        for (const auto& cs : r.cameras) {
          rj["cameras"].push_back(
              {{"name", cs.name},
               {"events", cs.events},
               {"ball_events",
                r.has_truth ? nlohmann::json(cs.ball_events) : nlohmann::json(nullptr)},
               {"mean_rate_mevps", cs.mean_rate_mevps},
               {"max_rate_100ms_mevps", cs.max_rate_100ms_mevps},
               {"events_in_recording_yaml",
                jsonIf(cs.events_expected.has_value(), cs.events_expected.value_or(0))},
               {"skipped",
                {{"invalid_words", cs.decode.invalid_words},
                 {"invalid_events", cs.decode.invalid_events},
                 {"truncated_bytes", cs.decode.truncated_bytes},
                 {"damaged_jumps", cs.decode.damaged_jumps},
                 {"total", cs.decode.skipped()},
                 {"first_problem", cs.decode.first_issue}}}});
        }
        j["per_recording"].push_back(rj);
      }
      emitJson(j);
      return;
    }
    Table t({"recording", "camera", "events", "ball events", "mean (Mev/s)", "max 100 ms (Mev/s)"});
    for (const auto& r : ds.recordings) {
      for (const auto& cs : r.cameras) {
        t.row({r.dir.filename().string(), cs.name, std::to_string(cs.events),
               r.has_truth ? std::to_string(cs.ball_events) : "-",
               fmt::format("{:.3f}", cs.mean_rate_mevps),
               fmt::format("{:.3f}", cs.max_rate_100ms_mevps)});
      }
    }
    std::cout << t.str() << "\n"
              << fmt::format(
                     "recordings {}  duration {:.2f} s  mean rate {:.3f} Mev/s per camera  max "
                     "(100 ms) {:.3f} Mev/s (median over cameras {:.3f})  highest recording "
                     "{:.3f} Mev/s  {}\n",
                     ds.recordings.size(), ds.duration_s, ds.mean_rate_mevps,
                     ds.max_rate_100ms_mevps, ds.median_max_rate_100ms_mevps,
                     ds.max_recording_rate_mevps,
                     ds.has_truth
                         ? fmt::format("ball events {:.2f} %  max ball speed {:.1f} m/s  "
                                       "max spin {:.0f} rps",
                                       100.0 * ds.ball_share, ds.max_speed_mps, ds.max_spin_rps)
                         : std::string("ball events - (no truth)"));
  });
}

}  // namespace rallies::cli
