// rallies rally: generates rallies from a preset and reports their shots.
#include <cstdio>
#include <limits>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/physics/environment.hpp"
#include "rallies/sim/generator.hpp"
#include "rally_plot.hpp"

#ifndef RALLIES_CONFIG_DIR
#define RALLIES_CONFIG_DIR "configs"
#endif

namespace rallies::cli {
namespace {

struct RallyArgs {
  std::string preset = "elite";
  std::size_t rallies = 10;
  std::uint64_t seed = 0;
  std::size_t first = 0;
  bool json = false;
  std::string png;
  std::string physics_file;
};

nlohmann::json vec(const Vec3& v) {
  return {v.x(), v.y(), v.z()};
}

nlohmann::json shotJson(const sim::Shot& s) {
  return {{"t_s", s.t_s},
          {"hitter", sim::toString(s.hitter)},
          {"kind", sim::toString(s.kind)},
          {"speed_mps", s.speed_mps},
          {"spin_rps", s.spin_rps},
          {"spin_radps", vec(s.spin_radps)},
          {"spin_kind", sim::toString(s.spin_kind)},
          {"hit_m", vec(s.hit_m)},
          {"velocity_mps", vec(s.velocity_out_mps)},
          {"target_m", vec(s.target_m)},
          {"landing_m", vec(s.landing_m)},
          {"landing", physics::toString(s.landing)},
          {"net_clearance_m", s.net_clearance_m},
          {"outcome", sim::toString(s.outcome)}};
}

nlohmann::json summaryJson(const sim::RallySummary& s) {
  nlohmann::json outcomes, ends;
  for (std::size_t i = 0; i < s.outcomes.size(); ++i) {
    outcomes[sim::toString(static_cast<sim::Outcome>(i))] = s.outcomes[i];
    ends[sim::toString(static_cast<sim::RallyEnd>(i))] = s.ends[i];
  }
  return {{"rallies", s.rallies},           {"shots", s.shots},
          {"duration_s", s.duration_s},     {"max_speed_mps", s.max_speed_mps},
          {"max_spin_rps", s.max_spin_rps}, {"mean_shots_per_rally", s.mean_shots},
          {"outcomes", outcomes},           {"ends", ends}};
}

std::string summaryText(const sim::RallySummary& s) {
  return fmt::format(
      "rallies {}  shots {}  duration {:.2f} s  max speed {:.2f} m/s  max spin {:.1f} rps  "
      "mean shots/rally {:.2f}\n",
      s.rallies, s.shots, s.duration_s, s.max_speed_mps, s.max_spin_rps, s.mean_shots);
}

void runRally(const RallyArgs& a) {
  prepareOutputFile(a.png, "--png");
  if (a.rallies > 0 && a.first > std::numeric_limits<std::size_t>::max() - (a.rallies - 1))
    throw UsageError(fmt::format("--first {} with --rallies {} runs past the largest rally index",
                                 a.first, a.rallies));
  const auto preset_file = sim::resolvePreset(a.preset, RALLIES_CONFIG_DIR);
  const sim::RallyPreset preset = sim::loadPreset(preset_file);
  const physics::Environment env =
      a.physics_file.empty() ? physics::Environment{} : physics::loadEnvironment(a.physics_file);
  if (!a.physics_file.empty()) sim::requireIttfTable(env, a.physics_file);
  const sim::RallyGenerator gen(preset, env, a.seed);
  const auto rallies = gen.generate(a.first, a.rallies);
  const sim::RallySummary summary = sim::summarize(rallies);

  if (!a.png.empty() && !rallies.empty()) plotRally(rallies.front(), env, a.png);

  if (a.json) {
    nlohmann::json j;
    j["preset"] = preset.name;
    j["preset_file"] = preset_file.string();
    j["seed"] = a.seed;
    j["rallies"] = nlohmann::json::array();
    for (const auto& r : rallies) {
      nlohmann::json jr{{"index", r.index},
                        {"server", sim::toString(r.server)},
                        {"end", sim::toString(r.end)},
                        {"duration_s", r.duration_s()},
                        {"samples", r.trajectory.samples().size()}};
      jr["contacts"] = nlohmann::json::array();
      for (const auto& c : r.contacts) {
        jr["contacts"].push_back(
            {{"type", physics::toString(c.type)}, {"t_s", c.t_s}, {"p_m", vec(c.before.p_m)}});
      }
      jr["shots"] = nlohmann::json::array();
      for (const auto& s : r.shots) jr["shots"].push_back(shotJson(s));
      j["rallies"].push_back(jr);
    }
    j["summary"] = summaryJson(summary);
    emitJson(j);
    return;
  }
  std::printf("preset %s (%s), seed %llu\n", preset.name.c_str(), preset_file.string().c_str(),
              static_cast<unsigned long long>(a.seed));
  for (const auto& r : rallies) {
    std::printf("\nrally %zu: server %s, %zu shot%s, %.2f s, ends: %s\n", r.index,
                sim::toString(r.server), r.shots.size(), r.shots.size() == 1 ? "" : "s",
                r.duration_s(),
                r.end == sim::RallyEnd::MaxShots
                    ? "max_shots (the preset's shot limit; the last shot was not returned)"
                    : sim::toString(r.end));
    Table t({"t (s)", "hitter", "kind", "speed (m/s)", "spin (rps)", "spin kind", "aim (m)",
             "landing (m)", "outcome"});
    for (const auto& s : r.shots) {
      t.row({fmt::format("{:.3f}", s.t_s), sim::toString(s.hitter), sim::toString(s.kind),
             fmt::format("{:.2f}", s.speed_mps), fmt::format("{:.1f}", s.spin_rps),
             sim::toString(s.spin_kind),
             fmt::format("({:+.2f}, {:+.2f})", s.target_m.x(), s.target_m.y()),
             fmt::format("({:+.2f}, {:+.2f}) {}", s.landing_m.x(), s.landing_m.y(),
                         physics::toString(s.landing)),
             sim::toString(s.outcome)});
    }
    std::fputs(t.str().c_str(), stdout);
  }
  std::printf(
      "\naim: the point each shot was solved for, x and y on the table (a serve's: its first "
      "bounce, on the server's half; a net shot's: where it meets the net's plane; an out "
      "shot's: where it crosses the table's plane beyond the table); landing: what the ball "
      "first met past the net (JSON: target_m, landing_m)\n");
  std::printf("\n%s", summaryText(summary).c_str());
  if (!a.png.empty()) std::printf("wrote %s\n", a.png.c_str());
}

}  // namespace

void addRallyCommand(CLI::App& app) {
  auto args = std::make_shared<RallyArgs>();
  auto* cmd = app.add_subcommand("rally", "Generate table-tennis rallies from a preset");
  cmd->add_option("--preset", args->preset,
                  "Preset name (configs/presets/<name>.yaml) or a path to a preset YAML file")
      ->capture_default_str();
  cmd->add_option("--rallies", args->rallies, "Number of rallies")
      ->check(CLI::Range(1, 100000))
      ->capture_default_str();
  addWholeNumberOption(cmd, "--seed", args->seed,
                       "Random seed (rally k depends only on seed and k)");
  addWholeNumberOption(cmd, "--first", args->first, "Index of the first rally");
  cmd->add_flag("--json", args->json, "Print the rallies and the summary as JSON");
  cmd->add_option("--png", args->png, "Write a picture of the first rally's trajectory")
      ->check(pngName());
  cmd->add_option("--physics", args->physics_file, "Physics YAML (flight and contact constants)");
  cmd->callback([args] { runRally(*args); });
}

}  // namespace rallies::cli
