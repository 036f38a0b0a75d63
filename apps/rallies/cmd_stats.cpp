// rallies stats: event rates of recordings (the paper's Table I), ball vs rest.
#include <fmt/format.h>

#include <iostream>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/recording_stats.hpp"

namespace rallies::cli {

void addStatsCommand(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  auto json = std::make_shared<bool>(false);
  auto md = std::make_shared<bool>(false);
  auto* c = app.add_subcommand("stats", "Event rates of recordings: mean, max over 100 ms, ball");
  c->add_option("DIR", *dir, "A recording or a folder of recordings")->required();
  c->add_flag("--json", *json, "Print JSON");
  c->add_flag("--md", *md, "Print a markdown table against the paper's Table I");
  c->callback([dir, json, md] {
    const auto ds = sim::datasetStats(sim::findRecordings(*dir));
    if (*md) {
      std::cout << "| | recordings | duration (s) | mean rate (Mev/s per camera) | max rate, 100 ms "
                   "(Mev/s) | ball events | max ball speed (m/s) | max spin (rps) |\n"
                   "|---|---|---|---|---|---|---|---|\n"
                << fmt::format("| simulated | {} | {:.1f} | {:.2f} | {:.2f} | {:.1f} % | {:.1f} | "
                               "{:.0f} |\n",
                               ds.recordings.size(), ds.duration_s, ds.mean_rate_mevps,
                               ds.max_rate_100ms_mevps, 100.0 * ds.ball_share, ds.max_speed_mps,
                               ds.max_spin_rps)
                << "| paper, Table I (elite, lab A) | 1167 | 16590 | 0.8 | 1.5 | - | 25.9 | - |\n";
      return;
    }
    if (*json) {
      nlohmann::json j;
      j["recordings"] = ds.recordings.size();
      j["duration_s"] = ds.duration_s;
      j["mean_rate_mevps"] = ds.mean_rate_mevps;
      j["max_rate_100ms_mevps"] = ds.max_rate_100ms_mevps;
      j["ball_event_share"] = ds.ball_share;
      j["max_ball_speed_mps"] = ds.max_speed_mps;
      j["max_spin_rps"] = ds.max_spin_rps;
      for (const auto& r : ds.recordings) {
        nlohmann::json rj{{"dir", r.dir.string()},
                          {"duration_s", r.duration_s},
                          {"max_ball_speed_mps", r.max_speed_mps},
                          {"max_spin_rps", r.max_spin_rps}};
        for (const auto& cs : r.cameras) {
          rj["cameras"].push_back({{"name", cs.name},
                                   {"events", cs.events},
                                   {"ball_events", cs.ball_events},
                                   {"mean_rate_mevps", cs.mean_rate_mevps},
                                   {"max_rate_100ms_mevps", cs.max_rate_100ms_mevps}});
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
               std::to_string(cs.ball_events), fmt::format("{:.3f}", cs.mean_rate_mevps),
               fmt::format("{:.3f}", cs.max_rate_100ms_mevps)});
      }
    }
    std::cout << t.str() << "\n"
              << fmt::format(
                     "recordings {}  duration {:.1f} s  mean rate {:.3f} Mev/s per camera  max "
                     "(100 ms) {:.3f} Mev/s  ball events {:.2f} %  max ball speed {:.1f} m/s  "
                     "max spin {:.0f} rps\n",
                     ds.recordings.size(), ds.duration_s, ds.mean_rate_mevps,
                     ds.max_rate_100ms_mevps, 100.0 * ds.ball_share, ds.max_speed_mps,
                     ds.max_spin_rps);
  });
}

}  // namespace rallies::cli
