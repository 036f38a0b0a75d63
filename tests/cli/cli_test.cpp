// The `rallies` command line as a user meets it: the version, every subcommand's --help, clear
// errors with a non-zero exit (and no crash) on bad input, and short chains on fresh simulated
// recordings (simulate -> stats -> convert -> detect -> track -> render), checked against the
// files the commands wrote and against the recordings' exact truth.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "rallies/core/camera.hpp"
#include "rallies/core/config.hpp"
#include "rallies/core/rig.hpp"
#include "rallies/io/dat.hpp"
#include "rallies/io/event_crops.hpp"
#include "rallies/io/hdf5_frames.hpp"
#include "rallies/sim/recording.hpp"
#include "rallies/sim/truth.hpp"
#include "rallies/test_support/dat_file.hpp"
#include "rallies/test_support/temp_dir.hpp"

namespace rallies::cli::test {
namespace {

namespace fs = std::filesystem;
using Args = std::vector<std::string>;
using nlohmann::json;

const fs::path kModels = fs::path(RALLIES_SOURCE_DIR) / "models";

struct Result {
  int rc = -1;             ///< exit status, or -1 when the process was killed by a signal
  bool signalled = false;  ///< a crash (abort, segmentation fault...)
  std::string out, err;
};

std::string quoted(const std::string& s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') {
      q.append("'\\''");
    } else {
      q.push_back(c);
    }
  }
  q.push_back('\'');
  return q;
}

std::string slurp(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// A scratch folder per test, removed afterwards.
class Cli : public ::testing::Test {
 protected:
  /// Runs the built binary with `args`, capturing stdout and stderr.
  Result run(const Args& args) const {
    std::string cmd = quoted(RALLIES_BIN);
    const fs::path out = dir_ / "stdout.txt", err = dir_ / "stderr.txt";
    for (const auto& a : args) {
      cmd.push_back(' ');
      cmd.append(quoted(a));
    }
    cmd.append(" > ").append(quoted(out.string()));
    cmd.append(" 2> ").append(quoted(err.string())).append(" < /dev/null");
    const int status = std::system(cmd.c_str());
    Result r;
    r.out = slurp(out);
    r.err = slurp(err);
    // std::system runs /bin/sh, which reports a child killed by signal N as exit status 128 + N.
    if (status != -1 && WIFEXITED(status)) {
      r.rc = WEXITSTATUS(status);
      r.signalled = r.rc > 128;
      if (r.signalled) r.rc = -1;
    } else {
      r.signalled = true;
    }
    return r;
  }
  /// Runs and expects success; returns stdout.
  std::string ok(const Args& args) const {
    const Result r = run(args);
    EXPECT_EQ(r.rc, 0) << "rallies " << join(args) << "\nstderr: " << r.err;
    return r.out;
  }
  /// Runs and expects a clean failure (non-zero exit, no crash) whose message contains `needle`.
  void fails(const Args& args, const std::string& needle) const {
    const Result r = run(args);
    EXPECT_FALSE(r.signalled) << "rallies " << join(args) << " crashed\n" << r.err;
    EXPECT_NE(r.rc, 0) << "rallies " << join(args) << " succeeded on bad input";
    EXPECT_NE((r.err + r.out).find(needle), std::string::npos)
        << "rallies " << join(args) << ": the message does not name '" << needle
        << "'\nstderr: " << r.err;
  }
  static std::string join(const Args& args) {
    std::string s;
    for (const auto& a : args) {
      if (!s.empty()) s.push_back(' ');
      s.append(a);
    }
    return s;
  }
  /// Simulates one short rally of lab A elite into dir_/name and returns the recording folder.
  fs::path simulate(const std::string& name, double seconds, const Args& extra = {}) const {
    Args args{"simulate",
              "--lab",
              "A",
              "--preset",
              "elite",
              "--seed",
              "3",
              "--max-duration",
              std::to_string(seconds),
              "--out",
              (dir_ / name).string(),
              "--quiet",
              "--jobs",
              "1"};
    args.insert(args.end(), extra.begin(), extra.end());
    ok(args);
    return dir_ / name / "rally_00000";
  }

  test_support::TempDir tmp_{"cli"};
  fs::path dir_ = tmp_.path();
};

/// The subcommands listed in a --help text's "Subcommands:" section.
std::vector<std::string> subcommandsOf(const std::string& help) {
  std::vector<std::string> names;
  std::istringstream in(help);
  std::string line;
  bool in_list = false;
  const std::regex entry(R"(^  ([a-z][a-z0-9-]*)\s)");
  while (std::getline(in, line)) {
    if (line.rfind("Subcommands:", 0) == 0) {
      in_list = true;
      continue;
    }
    if (!in_list) continue;
    std::smatch m;
    if (std::regex_search(line, m, entry)) {
      names.push_back(m[1]);
    } else if (!line.empty() && line[0] != ' ') {
      in_list = false;
    }
  }
  return names;
}

TEST_F(Cli, VersionIsTheProjectVersion) {
  const std::string out = ok({"--version"});
  EXPECT_NE(out.find(RALLIES_VERSION), std::string::npos) << out;
}

TEST_F(Cli, EveryCommandAndSubcommandHasHelp) {
  std::vector<Args> todo{{}};
  std::set<std::string> seen;
  while (!todo.empty()) {
    Args path = todo.back();
    todo.pop_back();
    Args args = path;
    args.push_back("--help");
    const std::string help = ok(args);
    EXPECT_NE(help.find("Usage:"), std::string::npos) << join(args) << ":\n" << help;
    EXPECT_NE(help.find("--help"), std::string::npos) << join(args);
    seen.insert(join(path));
    for (const auto& sub : subcommandsOf(help)) {
      Args next = path;
      next.push_back(sub);
      todo.push_back(next);
    }
  }
  // The commands the README and docs name must all be there.
  for (const char* c :
       {"rig show", "physics fit", "rally", "convert", "simulate", "stats", "render", "bench sim",
        "bench detect", "eval sim-vs-real", "eval detector", "eval baselines", "eval real-crops",
        "eval tracking", "label", "track", "train", "detect"}) {
    EXPECT_TRUE(seen.count(c)) << "no help for 'rallies " << c << "'";
  }
}

TEST_F(Cli, UnknownCommandsAndOptionsFailWithAMessage) {
  fails({}, "subcommand is required");
  {
    // A command-line mistake: one line starting with "error:", exit status 2.
    const Result r = run({"stats", "--nosuch", dir_.string()});
    EXPECT_EQ(r.rc, 2);
    EXPECT_EQ(r.err.rfind("error: ", 0), 0U) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(run({"nosuch"}).rc, 2);  // an unknown command too
    // Mistakes found after parsing: options that exclude each other, a value out of its set.
    EXPECT_EQ(run({"simulate", "--lab", "C", "--out", (dir_ / "x").string()}).rc, 2);
    const fs::path d = dir_ / "d.json";
    std::ofstream(d) << "{}";
    const std::string lab = (fs::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml").string();
    EXPECT_EQ(run({"track", "--rig", lab, "--detections", d.string()}).rc, 2);
    EXPECT_EQ(run({"train", "--sim-crops", "10", "--plain-ball"}).rc, 2);  // no --out
    const std::string m = (kModels / "ball_w025.pt").string();
    for (const Args& args :
         {Args{"detect", dir_.string(), "--model", m, "--crop", "10"},
          Args{"detect", dir_.string(), "--model", m, "--backend", "foo"},
          Args{"bench", "detect", "--backend", "foo"},
          Args{"bench", "detect", "--model", m, "--width", "1"},
          Args{"eval", "detector", dir_.string(), "--model", m, "--max-windows", "-1"},
          Args{"eval", "detector", dir_.string(), "--model", m, "--period-us", "1500"},
          Args{"eval", "detector", dir_.string(), "--model", m, "--crop", "50"},
          Args{"eval", "detector", dir_.string(), "--model", m, "--full-frame", "--jitter", "3"},
          Args{"eval", "detector", dir_.string(), "--model", m, "--full-frame", "--seed", "3"},
          Args{"eval", "detector-bounces", dir_.string(), "--model", m, "--horizons-ms", "50",
               "50"},
          Args{"eval", "sim-vs-real", "--real", dir_.string(), "--aligned-png", "a.txt"},
          Args{"eval", "real-crops", "--crops", dir_.string(), "--model", m, "--png-crops", "4"}}) {
      const Result res = run(args);
      EXPECT_EQ(res.rc, 2) << join(args) << "\n" << res.err;
    }
    // A bad file: 1.
    EXPECT_EQ(run({"track", "--rig", d.string(), "--detections", d.string(), d.string()}).rc, 1);
  }
  // A picture's name is checked before any work is done.
  fails({"physics", "fit", "--trajectories", dir_.string(), "--png", "fit"},
        "--png: the name must end in .png, got 'fit'");
  fails({"nosuch"}, "'rallies nosuch': no such command");
  fails({"eval", "nosuch"}, "'rallies eval nosuch': no such command");
  fails({"stats", "--nosuch", dir_.string()}, "--nosuch");
  fails({"simulate"}, "--out");  // a required option
  // NaN and infinities pass range checks: refused for every option.
  for (const char* v : {"nan", "-inf", "1e999", "Infinity"}) {
    fails({"render", dir_.string(), "--camera", "ev_a1", "--png", (dir_ / "x.png").string(),
           "--time", v},
          "not a finite number");
  }
  fails({"render", dir_.string(), "--camera", "ev_a1", "--png", (dir_ / "x.png").string(),
         "--time=nan"},
        "'--time=nan' (argument 7, the value of --time): not a finite number");
  fails({"render", dir_.string(), "--camera", "ev_a1", "--png", (dir_ / "x.png").string(), "--time",
         "inf"},
        "'inf' (argument 8, the value of --time): not a finite number");
  // Values of multi-value options too; a name that reads as "nan" or "inf" (a camera, a file)
  // is a name, not a number.
  fails({"simulate", "--out", (dir_ / "x").string(), "--light-scale", "0.4", "nan"},
        "'nan' (argument 6, the value of --light-scale): not a finite number");
  fails({"simulate", "--out", (dir_ / "x").string(), "--light-scale=0.4", "inf"},
        "'inf' (argument 5, the value of --light-scale): not a finite number");
  fails({"rig", "show", "nan"}, "cannot read rig file 'nan'");
  fails({"rig", "show", "--margin", "0.1", "nan"}, "cannot read rig file 'nan'");
  fails({"rig", "show", "--json", "inf"}, "cannot read rig file 'inf'");
  {
    const Result r =
        run({"render", dir_.string(), "--camera", "inf", "--png", (dir_ / "x.png").string()});
    EXPECT_EQ(r.err.find("not a finite number"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("is not a recording"), std::string::npos) << r.err;  // the next check
  }
  // An empty value (an unset shell variable) is no option's value: '' had written a recording
  // into the current folder (simulate --out '') or been taken as 0 (rig show --margin '').
  fails({"simulate", "--out", ""}, "an empty value (argument 3, the value of --out)");
  fails({"rig", "show", "x.yaml", "--margin="},
        "an empty value (argument 4, the value of --margin)");
  fails({"render", dir_.string(), "--camera", "ev_a1", "--png", (dir_ / "x.png").string(), "--time",
         "-1"},
        "--time");
  fails({"simulate", "--out", (dir_ / "x").string(), "--rallies", "0"}, "--rallies");
  // An output name ending in '/' names no file: refused before any folder is made.
  const std::string model = (kModels / "ball_w025.pt").string();
  fails({"model", "average", model, model, "--out", (dir_ / "avg" / "").string()},
        "ends in '/': give a file name");
  EXPECT_FALSE(fs::exists(dir_ / "avg"));
  // One factor given twice is no LOW HIGH range (it had drawn a light scale between the two).
  fails({"simulate", "--out", (dir_ / "twice").string(), "--light-scale", "0.5", "--light-scale",
         "2"},
        "--light-scale is given 2 times: give one factor, or LOW HIGH once");
  fails({"simulate", "--out", (dir_ / "dup").string(), "--cameras", "ev_a1", "ev_a1"},
        "--cameras: 'ev_a1' is given twice");
  fails({"eval", "sim-vs-real", "--real", dir_.string(), "--label-lag", "2"},
        "--label-lag 2 ms: the label must lie within the 1 ms event window");
}

// rig show: each camera's share of the play volume, a warning for a camera that sees none of it,
// and no statistics of a grid without points.
TEST_F(Cli, RigShowSaysWhatEachCameraSees) {
  const std::string lab_a = (fs::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml").string();
  const json j = json::parse(ok({"rig", "show", lab_a, "--json", "--step", "0.2"}));
  for (const auto& c : j["cameras"]) {
    const double share = c["share_of_play_volume_seen"].get<double>();
    EXPECT_TRUE(share > 0.0 && share <= 1.0) << c["name"];
  }
  // The spin cameras' narrow views hold none of so coarse a grid's points: a warning, each.
  for (const char* as_json : {"", "--json"}) {
    Args args{"rig", "show", lab_a, "--step", "100"};
    if (*as_json) args.emplace_back(as_json);
    const Result coarse = run(args);
    EXPECT_EQ(coarse.rc, 0);
    EXPECT_NE(coarse.err.find("warning: si_a sees none"), std::string::npos) << coarse.err;
    EXPECT_NE(coarse.err.find("warning: si_b sees none"), std::string::npos) << coarse.err;
    EXPECT_EQ(coarse.err.find("warning: ev_a1"), std::string::npos) << coarse.err;
  }
  // A play volume beside the table: nothing over the table to count (null in the JSON).
  std::string text = slurp(lab_a);
  text = std::regex_replace(text, std::regex("min: \\[-2.87, -1.0, -0.36\\]"),
                            "min: [1.6, -1.0, 0.0]");
  const fs::path beside = dir_ / "beside.yaml";
  std::ofstream(beside) << text;
  const json e = json::parse(ok({"rig", "show", beside.string(), "--json"}));
  EXPECT_GT(e["coverage"]["grid_points"].get<int>(), 0);
  EXPECT_EQ(e["coverage"]["over_table"]["grid_points"], 0);
  EXPECT_TRUE(e["coverage"]["over_table"]["min_event"].is_null());
  EXPECT_TRUE(e["coverage"]["over_table"]["share_event_at_least_2"].is_null());
  const std::string none = ok({"rig", "show", beside.string()});
  EXPECT_NE(none.find("over the table (z in [0, 1.0] m): no grid points"), std::string::npos)
      << none;
}

// A file a command writes has its missing folders made before the work; a place that cannot
// take it (a folder of that name, a file where a folder should be) is refused first.
TEST_F(Cli, OutputFilesGetTheirFoldersMade) {
  const std::string lab_a = (fs::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml").string();
  const fs::path png = dir_ / "new" / "deeper" / "rig.png";
  ok({"rig", "show", lab_a, "--step", "0.5", "--png", png.string()});
  EXPECT_TRUE(fs::is_regular_file(png));
  fs::create_directories(dir_ / "folder.png");
  fails({"rig", "show", lab_a, "--png", (dir_ / "folder.png").string()}, "is a folder");
  EXPECT_EQ(run({"rig", "show", lab_a, "--png", (dir_ / "folder.png").string()}).rc, 2);
  std::ofstream(dir_ / "plain") << "x";
  fails({"rig", "show", lab_a, "--png", (dir_ / "plain" / "rig.png").string()},
        "cannot make the folder");
}

TEST_F(Cli, BadInputsGiveAnErrorNamingWhatIsWrong) {
  const fs::path missing = dir_ / "missing.yaml";
  fails({"rig", "show", missing.string()}, missing.string());

  const fs::path bad_rig = dir_ / "bad.yaml";
  std::ofstream(bad_rig) << "name: x\nbogus_key: 1\n";
  fails({"rig", "show", bad_rig.string()}, "bogus_key");

  fails({"simulate", "--lab", "C", "--out", (dir_ / "s").string()}, "'C'");
  fails({"simulate", "--light-scale", "0.9", "0.4", "--out", (dir_ / "s").string()},
        "--light-scale 0.9 0.4");
  fails({"simulate", "--light-scale", "0", "--out", (dir_ / "s").string()}, "--light-scale");
  fails({"simulate", "--ball-brightness", "0.9", "0.3", "--out", (dir_ / "s").string()},
        "--ball-brightness 0.9 0.3");
  fails({"simulate", "--ball-brightness", "3", "--out", (dir_ / "s").string()},
        "--ball-brightness");
  const fs::path bad_ranges = dir_ / "ranges.yaml";
  std::ofstream(bad_ranges) << "contrast: [0.5, 0.2]\n";
  fails({"simulate", "--sensor-ranges", bad_ranges.string(), "--out", (dir_ / "s").string()},
        "contrast: low end 0.5 is above the high end 0.2");
  fails({"simulate", "--sensor-ranges", bad_ranges.string(), "--no-randomise", "--out",
         (dir_ / "s").string()},
        "exclude each other");
  fails({"simulate", "--sensor-ranges", (dir_ / "none.yaml").string(), "--out",
         (dir_ / "s").string()},
        "none.yaml");
  fails({"simulate", "--light-dir", "0.2", "0.1", "-1", "--out", (dir_ / "s").string()},
        "above the horizon");
  fails({"simulate", "--ambient", "1.2", "--out", (dir_ / "s").string()}, "--ambient");
  fails({"simulate", "--randomise-light", "--ambient", "0.5", "--out", (dir_ / "s").string()},
        "excludes --light-dir and --ambient");
  fails({"train", (dir_ / "s").string(), "--out", (dir_ / "m.pt").string(), "--resume",
         "--overwrite"},
        "--overwrite would replace it");
  fails({"train", "--sim-crops", "10", "--crop", "96", "--out", (dir_ / "m.pt").string()},
        "--crop is for recordings");
  fails({"train", "--sim-crops", "10", "--init", (kModels / "ball_w025.pt").string(), "--out",
         (dir_ / "m.pt").string()},
        "is a model of 2 input channels; --sim-crops");
  fails({"train", "--sim-crops", "10", "--negatives", "0.3", "--out", (dir_ / "m.pt").string()},
        "--negatives is for recordings");
  fails({"train", (dir_ / "s").string(), "--physics",
         (fs::path(RALLIES_SOURCE_DIR) / "configs/physics.yaml").string(), "--out",
         (dir_ / "m.pt").string()},
        "--physics is for --sim-crops");
  fails({"train", (dir_ / "s").string(), "--sim-crops", "10", "--out", (dir_ / "m.pt").string()},
        "--sim-crops trains on simulated crops: it excludes recordings");
  fails({"train", "--sim-crops", "10", "--labels", "truth", "--out", (dir_ / "m.pt").string()},
        "--labels is for recordings");
  fails({"train", "--sim-crops", "10", "--resume", "--quiet", "--out", (dir_ / "m.pt").string()},
        "nothing to resume");
  EXPECT_FALSE(fs::exists(dir_ / "m.pt"));
  fails({"train", "--sim-crops", "10", "--polarity-swap", "0.5", "--out", (dir_ / "m.pt").string()},
        "--polarity-swap needs the 2-channel surface");
  fails({"train", "--sim-crops", "10", "--legacy-flip-labels", "--out", (dir_ / "m.pt").string()},
        "--legacy-flip-labels is for recording labels");
  fails({"train", "--sim-crops", "10", "--half-ball-dropout", "0.3", "--out",
         (dir_ / "m.pt").string()},
        "--half-ball-dropout is for recordings");
  fails({"train", "--sim-crops", "10", "--sensor-ranges", bad_ranges.string(), "--out",
         (dir_ / "m.pt").string()},
        "contrast: low end 0.5 is above the high end 0.2");
  fails({"train", (dir_ / "s").string(), "--sensor-ranges", bad_ranges.string(), "--out",
         (dir_ / "m.pt").string()},
        "--sensor-ranges is for --sim-crops");
  fails({"train", (dir_ / "s").string(), "--interior-thinning", "0.5", "--out",
         (dir_ / "m.pt").string()},
        "--interior-thinning is for --sim-crops");
  fails({"train", "--sim-crops", "10", "--interior-thinning", "1.5", "--out",
         (dir_ / "m.pt").string()},
        "--interior-thinning");
  fails({"eval", "baselines"}, "give recordings, --real-crops DIR, or both");
  fs::create_directories(dir_ / "crops");
  fails({"eval", "baselines", "--methods", "kalman", "--real-crops", (dir_ / "crops").string()},
        "kalman");
  fails({"eval", "baselines", "--real-crops", (dir_ / "crops").string(), "--backend", "opencv"},
        "--backend is for the CNN");
  fails({"eval", "baselines", "--real-crops", (dir_ / "crops").string(), "--threads", "2"},
        "--threads is for the CNN");
  // A method or convention named twice (a row twice, at twice the cost): exit 2.
  for (const Args& args : {Args{"eval", "baselines", "--real-crops", (dir_ / "crops").string(),
                                "--methods", "median", "median"},
                           Args{"eval", "tune-baselines", dir_.string(), "--out",
                                (dir_ / "t.yaml").string(), "--methods", "median", "median"},
                           Args{"physics", "fit", "--trajectories", dir_.string(), "--conventions",
                                "ignored", "ignored"}}) {
    const Result r = run(args);
    EXPECT_EQ(r.rc, 2) << join(args) << "\n" << r.err;
    EXPECT_TRUE(r.err.find("'median' is given twice") != std::string::npos ||
                r.err.find("'ignored' is given twice") != std::string::npos)
        << r.err;
  }
  fails({"eval", "tune-baselines", dir_.string(), "--out", (dir_ / "t.yaml").string(),
         "--miss-penalty", "0"},
        "--miss-penalty");
  // Event crops given where recordings are wanted: named as such.
  fs::create_directories(dir_ / "crop_set");
  std::ofstream(dir_ / "crop_set" / "gt.csv") << "x\n";
  fails({"eval", "baselines", (dir_ / "crop_set").string()}, "it holds event crops");
  fs::create_directories(dir_ / "flight_set");
  std::ofstream(dir_ / "flight_set" / "index.csv") << "x\n";
  fails({"eval", "baselines", (dir_ / "flight_set").string()}, "it holds flights");
  fails({"eval", "tracking", "--pixel-noise", "0"}, "--pixel-noise");
  // Without noise the filter would drop the velocity measurements, silently.
  fails({"eval", "tracking", "--velocity-noise", "0"}, "--velocity-noise");
  // A seed past 64 bits is refused, not saturated at the largest (the run would be another).
  fails({"rally", "--seed", "18446744073709551616"}, "larger than the largest allowed");
  fails({"rally", "--first", "99999999999999999999"}, "larger than the largest allowed");
  ok({"rally", "--rallies", "1", "--seed", "018446744073709551615"});
  // Decimal, whatever its leading zeros (not octal).
  EXPECT_NE(ok({"rally", "--rallies", "1", "--seed", "010"}).find("seed 10\n"), std::string::npos);
  EXPECT_NE(ok({"rally", "--rallies", "1", "--seed", "09"}).find("seed 9\n"), std::string::npos);
  {
    const std::string rig = (fs::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml").string();
    fails({"track", "--rig", rig, "--detections", rig, rig, "--horizons-ms", "50", "50"},
          "50 given twice");
    fails({"track", "--rig", rig, "--detections", rig, rig, "--horizons-ms", "600"},
          "--horizons-ms");
    Args eleven{
        "track",        "--rig", rig, "--detections", rig, rig, "--png", (dir_ / "t.png").string(),
        "--horizons-ms"};
    for (int h = 1; h <= 11; ++h) eleven.push_back(std::to_string(10 * h));
    fails(eleven, "at most 10 horizons");
  }
  {
    // The markdown's command line names the options that differ from their defaults.
    const std::string md = ok({"eval", "tracking", "--segments", "2", "--rate", "200", "--mismatch",
                               "0.1", "--spin-prior", "300", "--md"});
    EXPECT_NE(md.find("--velocity-noise 0.74 --rate 200 --mismatch 0.1 --spin-prior 300 --md`"),
              std::string::npos)
        << md.substr(0, 400);
    // The JSON names the noise it drew with; the text gives each cell's RMSE.
    const json j = json::parse(ok({"eval", "tracking", "--segments", "2", "--pixel-noise", "0.9",
                                   "--velocity-noise", "0.5", "--json", "--quiet"}));
    EXPECT_EQ(j["pixel_noise_px"], 0.9);
    EXPECT_EQ(j["velocity_noise_px_per_ms"], 0.5);
    EXPECT_TRUE(j["real"].is_null());
    const std::string text = ok({"eval", "tracking", "--segments", "2", "--quiet"});
    EXPECT_NE(text.find("RMSE (cm)"), std::string::npos) << text.substr(0, 400);
    EXPECT_NE(text.find("failed: segments without a prediction"), std::string::npos);
  }
  fails({"convert", bad_rig.string(), (dir_ / "o.h5").string(), "--evt21-byte-order", "big"},
        "--evt21-byte-order");
  if (fs::exists("/dev/full")) {
    // A report that cannot be written is an error, not a silent success.
    const std::string cmd = quoted(RALLIES_BIN) + " rig show " +
                            quoted((fs::path(RALLIES_SOURCE_DIR) / "configs/lab_a.yaml").string()) +
                            " --json > /dev/full 2> /dev/null";
    const int status = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 1) << status;
  }
  fs::create_directories(dir_ / "crops");
  fails({"eval", "sim-vs-real", "--real", (dir_ / "crops").string(), "--sensor-ranges",
         bad_ranges.string()},
        "contrast: low end 0.5 is above the high end 0.2");
  fails({"train", (dir_ / "s").string(), "--out", (dir_ / "m.pt").string(), "--half-ball-dropout",
         "-0.1"},
        "--half-ball-dropout");
  fails(
      {"train", (dir_ / "s").string(), "--out", (dir_ / "m.pt").string(), "--polarity-swap", "1.5"},
      "--polarity-swap");
  fails({"simulate", "--preset", "no_such_preset", "--out", (dir_ / "s").string()},
        "no_such_preset");
  EXPECT_FALSE(fs::exists(dir_ / "s")) << "a failed simulate left an output folder";

  fails({"simulate", "--cameras", "fi_a1", "--out", (dir_ / "kinds").string()},
        "--cameras fi_a1: a frame camera");
  fails({"simulate", "--frame-cameras", "ev_a1", "--out", (dir_ / "kinds").string()},
        "--frame-cameras ev_a1: an event camera");
  EXPECT_FALSE(fs::exists(dir_ / "kinds"));
  // A physics file the simulated lab cannot take (another net) fails the rally: no folder left.
  const fs::path net = dir_ / "net.yaml";
  std::ofstream(net) << "net:\n  height_m: 0.2\n";
  fails({"simulate", "--physics", net.string(), "--cameras", "ev_a1", "--max-duration", "0.01",
         "--out", (dir_ / "netrec").string()},
        "net.height_m");
  EXPECT_FALSE(fs::exists(dir_ / "netrec"));
  std::ofstream(dir_ / "a_file") << "x";
  fails({"simulate", "--out", (dir_ / "a_file").string()}, "is a file");
  // --json and --md exclude each other in every command that has both (main.cpp), exit 2.
  for (const Args& args : {Args{"stats", dir_.string(), "--json", "--md"},
                           Args{"eval", "tracking", "--segments", "1", "--md", "--json"},
                           Args{"eval", "baselines", dir_.string(), "--json", "--md"}}) {
    const Result r = run(args);
    EXPECT_EQ(r.rc, 2) << join(args) << "\n" << r.err;
    EXPECT_NE(r.err.find("excludes"), std::string::npos) << r.err;
  }
  fails({"stats", (dir_ / "nowhere").string()}, "no such folder");
  fails({"label", dir_.string(), "--md"}, "--md is for --check");
  fails({"label", dir_.string(), "--errors"}, "--errors is for --check");
  fails({"label", dir_.string(), "--check", "--md", "--json"}, "excludes");
  fails({"label", dir_.string(), "--check", "--md", "--errors"}, "not with --md");
  fs::create_directories(dir_ / "empty");
  fails({"stats", (dir_ / "empty").string()}, "no recording");
  fails({"stats", (dir_ / "nothing_here").string()}, "nothing_here");

  const fs::path text = dir_ / "notes.txt";
  std::ofstream(text) << "not events\n";
  fails({"convert", text.string(), (dir_ / "o.h5").string()}, "not a known event file");
  fails({"convert", text.string(), (dir_ / "o.h5").string(), "--format", "evt3"},
        "the other format's extension");
  // A RAW file named .dat would be read back as DAT.
  fails({"convert", text.string(), (dir_ / "o.dat").string(), "--format", "evt2"},
        "cannot tell the output format from the extension");

  fails({"physics", "fit", "--trajectories", (dir_ / "no_flights").string()}, "no_flights");
  fails({"physics", "fit", "--trajectories", dir_.string(), "--fit-spin-yaw"}, "--fixed-spins");
  fails({"physics", "fit", "--trajectories", dir_.string(), "--cross-validate", "1"},
        "at least 2 folds");
  {
    // A flight without a bounce: the table's constants are not determined, and nothing is written.
    const fs::path flat = dir_ / "flat_flights";
    fs::create_directories(flat);
    std::ofstream(flat / "index.csv") << "traj_file,x_spin,y_spin,z_spin\n0,1,2,3\n";
    std::ofstream f0(flat / "000.csv");
    for (int i = 0; i < 5; ++i) f0 << "0.00" << i << ";0.006;0.946;0.241\n";
    f0.close();
    const fs::path cfg = dir_ / "flat.yaml";
    fails({"physics", "fit", "--trajectories", flat.string(), "--quiet", "--out-config",
           cfg.string()},
          "none of the 1 flights");
    EXPECT_FALSE(fs::exists(cfg));
  }
  fails({"eval", "real-crops", "--crops", (dir_ / "no_crops").string(), "--model",
         (kModels / "real_crops_w025.pt").string()},
        "no_crops");
}

// rallies train: a file at --out is not replaced unasked; a resume takes the checkpoint's width
// and names the options that changed; a fine-tune stopped half-way and resumed with its --init
// gives the weights of one uninterrupted run.
TEST_F(Cli, TrainReplacesNothingUnaskedAndResumesAFineTuneAsOneRun) {
  const Args crops{"train", "--sim-crops",        "20", "--plain-ball", "--quiet", "--threads",
                   "1",     "--checkpoint-every", "0"};
  const auto with = [&](std::initializer_list<std::string> extra) {
    Args a = crops;
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  const std::string base = (dir_ / "new_folder" / "base.pt").string();  // its folder is made
  ok(with({"--steps", "6", "--width", "0.5", "--out", base}));
  fails(with({"--steps", "6", "--out", base}), "exists: --resume continues its training");
  ok(with({"--steps", "6", "--width", "0.5", "--out", base, "--overwrite"}));
  const Result more = run(with({"--steps", "8", "--out", base, "--resume"}));
  EXPECT_EQ(more.rc, 0) << more.err;
  EXPECT_NE(more.err.find("resumed with --steps 8 (the checkpoint's run: 6)"), std::string::npos)
      << more.err;
  const json report = json::parse(slurp(base + ".json"));
  EXPECT_EQ(report["status"], "finished");
  EXPECT_EQ(report["width"], 0.5);
  EXPECT_EQ(report["first_step"], 6);
  ASSERT_EQ(report["changed_on_resume"].size(), 1u) << report["changed_on_resume"].dump();

  fs::create_directories(dir_ / "one");
  fs::create_directories(dir_ / "two");
  const std::string one = (dir_ / "one" / "f.pt").string(), two = (dir_ / "two" / "f.pt").string();
  ok(with({"--init", base, "--steps", "8", "--seed", "3", "--out", one}));
  ok(with({"--init", base, "--steps", "4", "--seed", "3", "--out", two}));
  ok(with({"--init", base, "--steps", "8", "--seed", "3", "--out", two, "--resume"}));
  EXPECT_TRUE(slurp(one) == slurp(two)) << "the resumed fine-tune's weights differ";
  EXPECT_EQ(json::parse(slurp(two + ".json"))["init"], base);
  // A report knows its model by the weights' fingerprint: a renamed copy keeps it; a model of
  // the same network with other weights does not get it.
  fs::copy_file(one, dir_ / "f_copy.pt");
  fs::copy_file(one + ".json", dir_ / "f_copy.pt.json");
  EXPECT_TRUE(json::parse(ok(
      {"model", "info", (dir_ / "f_copy.pt").string(), "--json"}))[0]["report"]["of_this_model"]
                  .get<bool>());
  fs::copy_file(base, dir_ / "b_copy.pt");
  fs::copy_file(one + ".json", dir_ / "b_copy.pt.json");
  EXPECT_FALSE(json::parse(ok(
      {"model", "info", (dir_ / "b_copy.pt").string(), "--json"}))[0]["report"]["of_this_model"]
                   .get<bool>());
}

// Ctrl-C during a training: it stops after its step with a checkpoint, a report marked
// interrupted (model info says so) and an error saying how to go on; --resume finishes it.
TEST_F(Cli, AnInterruptedTrainingSavesACheckpointAndResumes) {
  const std::string out = (dir_ / "m.pt").string();
  const Args train{
      "train", "--sim-crops",        "20", "--plain-ball", "--steps", "100000", "--threads",
      "1",     "--checkpoint-every", "0",  "--out",        out};
  std::string cmd = quoted(RALLIES_BIN);
  for (const auto& a : train) {
    cmd.push_back(' ');
    cmd.append(quoted(a));
  }
  // SIGINT once the report says the training runs (its first step is done).
  const fs::path err = dir_ / "train.err";
  std::string script = cmd;
  script.append(" 2> ").append(quoted(err.string()));
  script.append(" & pid=$!; i=0; until grep -q '\"training\"' ").append(quoted(out + ".json"));
  script.append(" 2> /dev/null; do i=$((i+1)); [ $i -gt 600 ] && break; sleep 0.1; done; ");
  // Before its first checkpoint (none until it stops, --checkpoint-every 0) model info names
  // the training, from its report.
  const fs::path info = dir_ / "info.txt";
  script.append(quoted(RALLIES_BIN)).append(" model info ").append(quoted(out));
  script.append(" > ").append(quoted(info.string())).append(" 2>&1; ");
  // A training that did not stop is killed after a minute (exit 137), not waited for.
  script.append("kill -INT $pid; i=0; while kill -0 $pid 2> /dev/null; do i=$((i+1)); ");
  script.append("[ $i -gt 600 ] && kill -KILL $pid; sleep 0.1; done; wait $pid; exit $?");
  std::string shell = "sh -c ";
  shell.append(test::quoted(script));
  const int status = std::system(shell.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 1) << slurp(err);
  EXPECT_NE(slurp(err).find("training interrupted at step"), std::string::npos) << slurp(err);
  EXPECT_NE(slurp(info).find("? (in training, before its first checkpoint)"), std::string::npos)
      << slurp(info);
  EXPECT_NE(slurp(err).find("with --resume continues it"), std::string::npos);
  const json report = json::parse(slurp(out + ".json"));
  EXPECT_EQ(report["status"], "interrupted");
  const int stopped_at = report["steps"].get<int>();
  EXPECT_GT(stopped_at, 0);
  EXPECT_LT(stopped_at, 100000);
  EXPECT_TRUE(fs::exists(out + ".state"));
  EXPECT_NE(ok({"model", "info", out}).find("(interrupted: --resume continues it)"),
            std::string::npos);
  // The same command resumed (here with ten steps more than it had done, to be short).
  Args resume = train;
  resume[5] = std::to_string(stopped_at + 10);
  resume.emplace_back("--resume");
  resume.emplace_back("--quiet");
  const Result r = run(resume);
  EXPECT_EQ(r.rc, 0) << r.err;
  const json done = json::parse(slurp(out + ".json"));
  EXPECT_EQ(done["status"], "finished");
  EXPECT_EQ(done["first_step"], stopped_at);
  EXPECT_EQ(done["steps"], stopped_at + 10);
}

// eval real-crops --by-recording splits a crop set at its labels on the crop centre.
TEST_F(Cli, RealCropsByRecordingSplitsTheSetIntoItsRecordings) {
  std::vector<io::EventCrop> crops;
  for (int rec = 0; rec < 2; ++rec)
    for (int k = 0; k < 12; ++k) {
      io::EventCrop c;
      c.centre_px = k == 0 ? Vec2(31, 31) : Vec2(rec == 0 ? 38.0 : 25.0, 31.0);
      for (int i = 0; i < 32; ++i) {  // a ring of radius 8 about the label
        const double a = i * 2 * M_PI / 32;
        c.set(int(std::lround(c.centre_px.x() + 8 * std::cos(a))),
              int(std::lround(c.centre_px.y() + 8 * std::sin(a))));
      }
      crops.push_back(c);
    }
  io::writeEventCrops(dir_ / "crops", crops);
  const json j =
      json::parse(ok({"eval", "real-crops", "--crops", (dir_ / "crops").string(), "--model",
                      (kModels / "real_crops_w025.pt").string(), "--by-recording", "--json"}));
  ASSERT_EQ(j["recordings"].size(), 2u);
  EXPECT_EQ(j["recordings"][0]["first"], 0);
  EXPECT_EQ(j["recordings"][1]["first"], 12);
  EXPECT_EQ(j["recordings"][1]["crops"], 12);
  EXPECT_NEAR(j["recordings"][0]["median_step_px"][0].get<double>(), 7.0, 1e-9);
  EXPECT_NEAR(j["recordings"][1]["median_step_px"][0].get<double>(), -6.0, 1e-9);
  // Rings drawn on their labels: the centroid and the labels agree inside each recording.
  EXPECT_EQ(j["within_recordings"]["crops"].get<int>(), j["detected"].get<int>());
  EXPECT_LT(j["within_recordings"]["centroid_label_px"].get<double>(), 0.3);
  const std::string table =
      ok({"eval", "real-crops", "--crops", (dir_ / "crops").string(), "--model",
          (kModels / "real_crops_w025.pt").string(), "--by-recording"});
  EXPECT_NE(table.find("2 recordings"), std::string::npos) << table;
  EXPECT_NE(table.find("model answer from event centroid"), std::string::npos) << table;

  // Crops without a single active pixel: no answer, no centroid, so no statistics ("-", null).
  {
    std::vector<io::EventCrop> blank(4);
    for (auto& c : blank) c.centre_px = Vec2(31, 31);
    io::writeEventCrops(dir_ / "blank", blank);
    const json e =
        json::parse(ok({"eval", "real-crops", "--crops", (dir_ / "blank").string(), "--model",
                        (kModels / "real_crops_w025.pt").string(), "--json", "--by-recording"}));
    EXPECT_EQ(e["detected"], 0);
    for (const char* key : {"median_error_px", "mean_error_px", "centroid_median_error_px", "bias"})
      EXPECT_TRUE(e[key].is_null()) << key;
    EXPECT_TRUE(e["within_recordings"]["answer_label_lag1"].is_null());
    const std::string text = ok({"eval", "real-crops", "--crops", (dir_ / "blank").string(),
                                 "--model", (kModels / "real_crops_w025.pt").string()});
    EXPECT_EQ(text.find("0.00"), std::string::npos) << text;
  }
  // How far the labels, the model, the crop methods and the centroids lie from each other.
  const json b =
      json::parse(ok({"eval", "baselines", "--real-crops", (dir_ / "crops").string(),
                      "--real-crops-model", (kModels / "real_crops_w025.pt").string(), "--json"}));
  const auto& g = b["real_crops_agreement"];
  ASSERT_EQ(g.size(), 15u);  // label, model, median, particle, eros-hough, centroid: 6 x 5 / 2
  EXPECT_EQ(b["real_crops_agreement_crops"].get<int>(), 24);
  for (const auto& x : g) {
    SCOPED_TRACE(x.dump());
    EXPECT_NE(x["a"], x["b"]);
    EXPECT_LT(x["median_distance_px"].get<double>(), 1.5);  // every one finds the rings
    if (x["a"] == "label" && x["b"] == "centroid") {
      EXPECT_LT(x["median_distance_px"].get<double>(), 0.3);
    }
  }
  const std::string md =
      ok({"eval", "baselines", "--real-crops", (dir_ / "crops").string(), "--real-crops-model",
          (kModels / "real_crops_w025.pt").string(), "--md"});
  EXPECT_NE(
      md.find(
          "| | label | model | median | particle | eros-hough | centroid | mean to the others |"),
      std::string::npos)
      << md;
  fails({"eval", "baselines", "--real-crops", (dir_ / "crops").string(), "--real-crops-model",
         (kModels / "ball_w025.pt").string()},
        "the real crops need a model of their representation");
  // The picture of crops with their labels and answers.
  const fs::path png = dir_ / "crops.png";
  ok({"eval", "real-crops", "--crops", (dir_ / "crops").string(), "--model",
      (kModels / "real_crops_w025.pt").string(), "--png", png.string(), "--png-crops", "4"});
  EXPECT_EQ(slurp(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  fails({"eval", "real-crops", "--crops", (dir_ / "crops").string(), "--model",
         (kModels / "real_crops_w025.pt").string(), "--png", png.string(), "--png-crops", "0"},
        "--png-crops");
  fails({"eval", "baselines", "dummy_recording", "--real-crops-model",
         (kModels / "real_crops_w025.pt").string()},
        "--real-crops-model needs --real-crops");
  // The per-crop table to a file that cannot take it, and a real-crop model as the recordings'
  // CNN: clear errors.
  if (fs::exists("/dev/full"))
    fails({"eval", "real-crops", "--crops", (dir_ / "crops").string(), "--model",
           (kModels / "real_crops_w025.pt").string(), "--per-crop", "/dev/full"},
          "/dev/full: write failed");
  fails({"eval", "baselines", "--real-crops", (dir_ / "crops").string(), "--model",
         (kModels / "real_crops_w025.pt").string()},
        "the real crops take --real-crops-model");
  fails({"eval", "baselines", "dummy_recording", "--model",
         (kModels / "real_crops_w025.pt").string()},
        "recordings need a 2-channel surface model");
}

TEST_F(Cli, SimulateWritesWhatItReportsAndStatsAgrees) {
  const json sim = json::parse(
      ok({"simulate", "--lab", "A", "--preset", "elite", "--seed", "3", "--max-duration", "0.1",
          "--out", (dir_ / "rec").string(), "--events", "both", "--quiet", "--json"}));
  ASSERT_EQ(sim["recordings"].size(), 1u);
  const auto& cams = sim["recordings"][0]["cameras"];
  ASSERT_EQ(cams.size(), 4u);  // lab A's four event cameras
  const fs::path rec = dir_ / "rec" / "rally_00000";
  for (const char* f : {"rig.yaml", "recording.yaml", "truth.h5"}) {
    EXPECT_TRUE(fs::is_regular_file(rec / f)) << f;
  }

  const json st = json::parse(ok({"stats", rec.string(), "--json"}));
  ASSERT_EQ(st["per_recording"].size(), 1u);
  const auto& scams = st["per_recording"][0]["cameras"];
  ASSERT_EQ(scams.size(), cams.size());
  const double duration_s = st["duration_s"].get<double>();
  EXPECT_NEAR(duration_s, 0.1, 1e-6);
  for (std::size_t i = 0; i < cams.size(); ++i) {
    const std::string name = cams[i]["name"];
    EXPECT_TRUE(fs::is_regular_file(rec / "events" / (name + ".raw"))) << name;
    EXPECT_TRUE(fs::is_regular_file(rec / "events" / (name + ".hdf5"))) << name;
    const auto s =
        std::find_if(scams.begin(), scams.end(), [&](const json& c) { return c["name"] == name; });
    ASSERT_NE(s, scams.end()) << name;
    const auto events = (*s)["events"].get<std::int64_t>();
    EXPECT_EQ(events, cams[i]["events"].get<std::int64_t>()) << name;
    EXPECT_GT(events, 0) << name;
    EXPECT_NEAR((*s)["mean_rate_mevps"].get<double>(), double(events) / duration_s * 1e-6, 1e-9);
    EXPECT_LE((*s)["ball_events"].get<std::int64_t>(), events);
  }
}

// A recording whose event file was cut: stats names it and offers --skip-invalid, which counts
// the rest and says what was skipped and that the file no longer holds what recording.yaml says.
TEST_F(Cli, StatsOfADamagedEventFile) {
  const fs::path rec = simulate("rec", 0.05, {"--cameras", "ev_a1", "ev_b1"});
  const json whole = json::parse(ok({"stats", rec.string(), "--json"}));
  for (const auto& c : whole["per_recording"][0]["cameras"]) {
    EXPECT_EQ(c["events_in_recording_yaml"], c["events"]);
    EXPECT_EQ(c["skipped"]["total"], 0);
  }
  const fs::path file = rec / "events" / "ev_a1.raw";
  const std::string bytes = slurp(file);
  std::ofstream(file, std::ios::binary | std::ios::trunc)
      .write(bytes.data(), std::streamsize(bytes.size() / 2 | 1));  // inside a 2-byte word
  fails({"stats", rec.string()}, "--skip-invalid counts what can be read");
  const Result r = run({"stats", rec.string(), "--json", "--skip-invalid"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const json cut = json::parse(r.out);
  const auto& cams = cut["per_recording"][0]["cameras"];
  ASSERT_EQ(cams.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const auto& c = cams[i];
    const bool damaged = c["name"] == "ev_a1";
    SCOPED_TRACE(c["name"].get<std::string>());
    EXPECT_EQ(c["skipped"]["truncated_bytes"], damaged ? 1 : 0);
    EXPECT_EQ(c["events_in_recording_yaml"], whole["per_recording"][0]["cameras"][i]["events"]);
    if (damaged) {
      EXPECT_LT(c["events"].get<std::int64_t>(), c["events_in_recording_yaml"].get<std::int64_t>());
      EXPECT_GT(c["events"].get<std::int64_t>(), 0);
    } else {
      EXPECT_EQ(c["events"], c["events_in_recording_yaml"]);
    }
  }
  EXPECT_NE(r.err.find("(ev_a1): skipped 0 invalid words, 0 invalid events, 1 truncated bytes"),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("(ev_a1): the file holds"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("ev_b1"), std::string::npos) << r.err;
}

// eval baselines on a recording: answered and missed labels per method, null for what was not
// measured (the CNN's tuning objective), and a recording without trajectories is an error.
TEST_F(Cli, EvalBaselinesCountsTheLabelsEachMethodAnswered) {
  const fs::path rec = simulate("rec", 0.3, {"--cameras", "ev_a1"});
  const json j = json::parse(
      ok({"eval", "baselines", rec.string(), "--model", (kModels / "ball_w025.pt").string(),
          "--json", "--quiet", "--methods", "median", "alberico"}));
  ASSERT_GT(j["trajectories"].get<int>(), 0);
  ASSERT_EQ(j["methods"].size(), 3u);  // median, alberico, cnn (a name twice is refused)
  for (const auto& m : j["methods"]) {
    SCOPED_TRACE(m.dump());
    EXPECT_EQ(m["missed"].get<int>(), m["labels"].get<int>() - m["answered"].get<int>());
    EXPECT_EQ(m["error_px"].is_null(), m["answered"].get<int>() == 0);
    EXPECT_EQ(m["capped_error_px"].is_null(), m["method"] == "cnn");
  }
  const std::string text =
      ok({"eval", "baselines", rec.string(), "--quiet", "--methods", "median"});
  EXPECT_NE(text.find("labels answered"), std::string::npos) << text;
  const fs::path none = simulate("short", 0.02, {"--cameras", "ev_a1"});
  fails({"eval", "baselines", none.string(), "--quiet"}, "no ball trajectory");
  // tune-baselines: its file's header is the command that made it, and eval baselines reads it.
  const fs::path tuned = dir_ / "tuned.yaml";
  ok({"eval", "tune-baselines", rec.string(), "--methods", "median", "--miss-penalty", "15",
      "--out", tuned.string(), "--quiet"});
  const std::string header = slurp(tuned);
  EXPECT_NE(header.find("#   rallies eval tune-baselines " + rec.string() +
                        " --methods median --miss-penalty 15 --out " + tuned.string() + "\n"),
            std::string::npos)
      << header.substr(0, 300);
  ok({"eval", "baselines", rec.string(), "--config", tuned.string(), "--methods", "median",
      "--quiet"});
  // A place that cannot take the result is refused before the tuning runs.
  std::ofstream(dir_ / "a_file") << "x";
  fails({"eval", "tune-baselines", rec.string(), "--out", (dir_ / "a_file" / "t.yaml").string()},
        "cannot make the folder");
  fails({"eval", "tune-baselines", rec.string(), "--out", dir_.string()}, "is a folder");
  // An existing config is replaced only with --overwrite (checked before the tuning).
  fails({"eval", "tune-baselines", rec.string(), "--methods", "median", "--out", tuned.string()},
        "exists: give a new name, or --overwrite");
  EXPECT_EQ(slurp(tuned), header);
}

// physics fit: how many of the flights read it used, which it left out, and its outputs' places
// checked before the fit.
TEST_F(Cli, PhysicsFitSaysWhichFlightsItUsed) {
  std::ofstream(dir_ / "a_file") << "x";
  fails({"physics", "fit", "--trajectories", dir_.string(), "--out-config",
         (dir_ / "a_file" / "p.yaml").string()},
        "cannot make the folder");
  fails({"physics", "fit", "--trajectories", dir_.string(), "--png",
         (dir_ / "a_file" / "p.png").string()},
        "cannot make the folder");
  const fs::path real = fs::path(RALLIES_SHARED_DIR) / "data/real/spindoe-trajectories";
  if (!fs::exists(real / "index.csv")) GTEST_SKIP() << "no real flights at " << real;
  const fs::path cfg = dir_ / "fit.yaml", report = dir_ / "fit.json";
  const std::string text =
      ok({"physics", "fit", "--trajectories", real.string(), "--max-flights", "3", "--conventions",
          "negated", "--quiet", "--out-config", cfg.string(), "--json-file", report.string()});
  const json j = json::parse(slurp(report));
  EXPECT_EQ(j["flights"], 3);
  const auto used = j["flights_used"].get<std::size_t>();
  const auto& left = j["flights_left_out"];
  EXPECT_EQ(used + left.size(), 3U);
  EXPECT_EQ(j["per_flight"].size(), used);
  for (const auto& id : left) {
    EXPECT_NE(text.find(id.get<std::string>()), std::string::npos) << text.substr(0, 300);
    for (const auto& f : j["per_flight"]) EXPECT_NE(f["id"], id);
  }
  EXPECT_NE(slurp(cfg).find("on " + std::to_string(used) + " measured flight"), std::string::npos);
}

// label --json: each segment's estimated spin; the check's statistics of nothing are null.
TEST_F(Cli, LabelReportsTheSpinOfEachSegment) {
  const fs::path rec =
      simulate("rec", 0.5, {"--frame-cameras", "fi_a1", "fi_b1", "--cameras", "ev_a1"});
  const json j = json::parse(ok({"label", rec.string(), "--check", "--json", "--quiet"}));
  ASSERT_GE(j["segments"].get<int>(), 1);
  ASSERT_EQ(j["spins"].size(), j["segments"].get<std::size_t>());
  for (const auto& s : j["spins"]) {
    SCOPED_TRACE(s.dump());
    const std::string status = s["status"];
    EXPECT_TRUE(status == "ok" || status == "ambiguous" || status == "too_few");
    if (status == "too_few") {
      EXPECT_TRUE(s["spin_rps"].is_null());
      continue;
    }
    const auto& w = s["w_radps"];
    const double norm = std::hypot(w[0].get<double>(), w[1].get<double>(), w[2].get<double>());
    EXPECT_NEAR(s["spin_rps"].get<double>(), norm / (2 * M_PI), 1e-9);
  }
  EXPECT_TRUE(j["check"]["detection_tolerance"].is_string());
  std::size_t empty_bins = 0;
  for (const auto& b : j["check"]["spin"]["bins"])
    if (b["segments"] == 0) {
      ++empty_bins;
      EXPECT_TRUE(b["magnitude_error_pct"].is_null()) << b.dump();
      EXPECT_TRUE(b["axis_error_deg"].is_null()) << b.dump();
    }
  EXPECT_GT(empty_bins, 0u);  // one flight leaves most of the rate bins empty
  // The text's targets say met, not met or nothing to measure, as the JSON does.
  const std::string text = ok({"label", rec.string(), "--check", "--quiet"});
  for (const auto& t : j["check"]["targets"]) {
    const std::string what = t["what"];
    const auto at = text.rfind(what);
    ASSERT_NE(at, std::string::npos) << what;
    const std::string line = text.substr(at, text.find('\n', at) - at);
    const std::string last = line.substr(line.find_last_not_of(' ') - 2, 3);
    const std::string want = t["met"].is_null() ? "  -" : t["met"].get<bool>() ? "yes" : " NO";
    EXPECT_EQ(last, want) << line;
  }

  // A folder of recordings, nested: each checked before any is labelled, named by its path.
  // a/x keeps the labels of `rec`.
  const fs::path set = dir_ / "set";
  for (const char* sub : {"a/x", "b/x"}) {
    fs::create_directories((set / sub).parent_path());
    fs::copy(rec, set / sub, fs::copy_options::recursive);
  }
  const auto labelled_at = fs::last_write_time(set / "a/x/labels/labels.h5");
  // A file where b/x's labels folder should be: refused before any work.
  fs::remove_all(set / "b/x/labels");
  std::ofstream(set / "b/x/labels") << "x";
  fails({"label", set.string(), "--quiet"}, "cannot make the folder");
  EXPECT_EQ(fs::last_write_time(set / "a/x/labels/labels.h5"), labelled_at);
  fs::remove(set / "b/x/labels");
  // One that fails while labelled (its frames beyond its span): named, the other labelled.
  {
    const std::string yaml = slurp(set / "b/x/recording.yaml");
    const std::regex end_re("end_us: [0-9]+");
    ASSERT_TRUE(std::regex_search(yaml, end_re)) << yaml;
    std::ofstream(set / "b/x/recording.yaml") << std::regex_replace(yaml, end_re, "end_us: 1000");
  }
  const Result r = run({"label", set.string(), "--json", "--quiet"});
  EXPECT_EQ(r.rc, 1) << r.err;
  EXPECT_NE(r.err.find("error: b/x: "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("beyond the recording's span"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 of the 2 recordings could not be labelled"), std::string::npos) << r.err;
  const json js = json::parse(r.out);
  ASSERT_EQ(js.size(), 2U);
  EXPECT_FALSE(js[0].contains("error"));
  EXPECT_TRUE(js[0]["replaced"].get<bool>());  // a/x's labels, made again
  EXPECT_TRUE(js[1]["error"].is_string());
  EXPECT_FALSE(fs::exists(set / "b/x/labels/labels.h5"));
}

// --sensor-ranges: each camera's drawn parameters (recording.yaml) lie in the file's ranges.
TEST_F(Cli, SimulateDrawsTheSensorFromTheGivenRanges) {
  const fs::path ranges = dir_ / "ranges.yaml";
  std::ofstream(ranges) << "contrast: [0.21, 0.22]\nshot_noise_hz: [0.7, 0.8]\n";
  const fs::path rec =
      simulate("rec", 0.01, {"--cameras", "ev_a1", "ev_b1", "--sensor-ranges", ranges.string()});
  const std::string yaml = slurp(rec / "recording.yaml");
  const auto values = [&](const std::string& key) {
    std::vector<double> v;
    const std::regex re(key + ": ([0-9.e+-]+)");
    for (auto it = std::sregex_iterator(yaml.begin(), yaml.end(), re); it != std::sregex_iterator();
         ++it)
      v.push_back(std::stod((*it)[1].str()));
    return v;
  };
  const auto contrast = values("contrast_on"), shot = values("shot_noise_rate_hz");
  ASSERT_EQ(contrast.size(), 2u) << yaml;
  ASSERT_EQ(shot.size(), 2u) << yaml;
  for (int i = 0; i < 2; ++i) {
    EXPECT_TRUE(contrast[i] >= 0.21 && contrast[i] <= 0.22) << contrast[i];
    EXPECT_TRUE(shot[i] >= 0.7 && shot[i] <= 0.8) << shot[i];
  }
}

// --no-slow-tiles: recording.yaml says how the event cameras were stepped.
TEST_F(Cli, SimulateRecordsWhetherItUsedSlowTilesAndHowRacketsHandOver) {
  const auto key = [&](const fs::path& rec, const char* k) {
    return config::Node::loadFile(rec / "recording.yaml")[k];
  };
  const fs::path on = simulate("on", 0.01, {"--cameras", "ev_a1"});
  const fs::path off =
      simulate("off", 0.01, {"--cameras", "ev_a1", "--no-slow-tiles", "--legacy-racket-handover"});
  EXPECT_TRUE(key(on, "slow_tiles").asBool());
  EXPECT_FALSE(key(off, "slow_tiles").asBool());
  EXPECT_EQ(key(on, "racket_handover").asString(), "blended");
  EXPECT_EQ(key(off, "racket_handover").asString(), "legacy");
}

TEST_F(Cli, ConvertRoundTripsASimulatedCameraExactly) {
  const fs::path rec = simulate("rec", 0.05, {"--cameras", "ev_a1", "--events", "both"});
  const fs::path raw = rec / "events" / "ev_a1.raw";
  const fs::path h5 = dir_ / "a1.h5", back = dir_ / "a1.raw", from_sim_h5 = dir_ / "b1.raw";
  const json to_h5 = json::parse(ok({"convert", raw.string(), h5.string(), "--json"}));
  const json to_raw = json::parse(ok({"convert", h5.string(), back.string(), "--json"}));
  EXPECT_GT(to_h5["events"].get<std::int64_t>(), 0);
  EXPECT_EQ(to_h5["events"], to_raw["events"]);
  EXPECT_EQ(to_h5["triggers"], to_raw["triggers"]);
  EXPECT_EQ(to_h5["skipped"]["total"], 0);
  EXPECT_EQ(slurp(raw), slurp(back)) << "RAW -> HDF5 -> RAW changed the file";
  // simulate's own HDF5 holds the same stream as its RAW file.
  ok({"convert", (rec / "events" / "ev_a1.hdf5").string(), from_sim_h5.string()});
  EXPECT_EQ(slurp(raw), slurp(from_sim_h5));
  // Through each older RAW version and back: the same file again.
  for (const char* format : {"evt2", "evt21", "evt21-legacy"}) {
    const fs::path old_raw = dir_ / (std::string(format) + ".raw"), again = dir_ / "again.raw";
    const json to_old =
        json::parse(ok({"convert", raw.string(), old_raw.string(), "--format", format, "--json"}));
    EXPECT_EQ(to_old["events"], to_h5["events"]) << format;
    ok({"convert", old_raw.string(), again.string(), "--overwrite"});
    EXPECT_EQ(slurp(raw), slurp(again)) << format;
  }
  fails({"convert", raw.string(), (dir_ / "x.h5").string(), "--format", "evt2"},
        "the other format's extension");
  // An existing output is kept unless --overwrite; a byte order for a file of another format
  // is a mistake (exit 2), not ignored.
  std::ofstream(dir_ / "mine.h5") << "someone's file";
  fails({"convert", raw.string(), (dir_ / "mine.h5").string()}, "--overwrite to replace it");
  EXPECT_EQ(slurp(dir_ / "mine.h5"), "someone's file");
  const Result bo =
      run({"convert", raw.string(), (dir_ / "bo.h5").string(), "--evt21-byte-order", "legacy"});
  EXPECT_EQ(bo.rc, 2) << bo.err;
  EXPECT_NE(bo.err.find("is EVT 3.0"), std::string::npos) << bo.err;
  EXPECT_FALSE(fs::exists(dir_ / "bo.h5"));
  ok({"convert", (dir_ / "evt21.raw").string(), (dir_ / "bo.h5").string(), "--evt21-byte-order",
      "normal"});
  // The summary counts what each format holds: HDF5 rows, no RAW word kinds.
  const std::string text = ok({"convert", h5.string(), (dir_ / "t.raw").string()});
  EXPECT_NE(text.find("rows read"), std::string::npos) << text;
  EXPECT_EQ(text.find("words read"), std::string::npos) << text;
  EXPECT_EQ(text.find("ignored words"), std::string::npos) << text;

  // A file cut inside a word: an error naming the byte, or with --skip-invalid the count.
  const std::string bytes = slurp(raw);
  const std::size_t cut = bytes.size() / 2 | 1;  // odd: inside a 2-byte word
  const fs::path cut_file = dir_ / "cut.raw";
  std::ofstream(cut_file, std::ios::binary).write(bytes.data(), std::streamsize(cut));
  fails({"convert", cut_file.string(), (dir_ / "cut.h5").string()}, "truncated");
  const json skipped = json::parse(
      ok({"convert", cut_file.string(), (dir_ / "cut.h5").string(), "--skip-invalid", "--json"}));
  EXPECT_EQ(skipped["skipped"]["truncated_bytes"], 1);
  EXPECT_LT(skipped["events"].get<std::int64_t>(), to_h5["events"].get<std::int64_t>());
}

TEST_F(Cli, SimulateIsDeterministicBySeed) {
  const fs::path a = simulate("a", 0.03, {"--cameras", "ev_b1"});
  const fs::path b = simulate("b", 0.03, {"--cameras", "ev_b1"});
  const std::string ea = slurp(a / "events" / "ev_b1.raw");
  EXPECT_FALSE(ea.empty());
  // Every file of the two recordings, byte for byte (HDF5 files store no modification times).
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), a);
    ASSERT_TRUE(fs::exists(b / rel)) << rel;
    EXPECT_TRUE(slurp(entry.path()) == slurp(b / rel)) << rel << " differs";
    ++files;
  }
  EXPECT_GE(files, 4);  // events, truth, rig, recording.yaml
}

TEST_F(Cli, ModelAverage) {
  const std::string ball = (kModels / "ball_w025.pt").string();
  const fs::path out = dir_ / "avg.pt";
  {
    const Result twice = run({"model", "average", ball, ball, "--out", out.string()});
    EXPECT_EQ(twice.rc, 0) << twice.err;
    EXPECT_NE(twice.err.find("is given more than once"), std::string::npos) << twice.err;
  }
  fails({"model", "average", ball, "--out", out.string()}, "exists: --overwrite replaces it");
  std::ofstream(out.string() + ".state") << "step 3\n";  // another training's, now stale
  ok({"model", "average", ball, "--out", out.string(), "--overwrite"});
  EXPECT_FALSE(fs::exists(out.string() + ".state"));
  // The mean of a model with itself is the same network: the same detections.
  const fs::path rec = simulate("rec", 0.1, {"--cameras", "ev_a1"});
  const Args detect{"detect",  rec.string(), "--camera", "ev_a1",  "--json",
                    "--quiet", "--threads",  "1",        "--model"};
  Args a = detect, b = detect;
  a.push_back(ball);
  b.push_back(out.string());
  const json da = json::parse(ok(a))["detections"];
  EXPECT_FALSE(da.empty());
  EXPECT_EQ(da, json::parse(ok(b))["detections"]);
  const std::string crops = (kModels / "real_crops_w025.pt").string();
  fails({"model", "average", ball, crops, "--out", (dir_ / "x.pt").string()},
        "real_crops_w025.pt: another network or input");
  fails({"model", "average", ball, (dir_ / "none.pt").string(), "--out", out.string()}, "none.pt");
  EXPECT_FALSE(fs::exists(dir_ / "x.pt"));
}

TEST_F(Cli, ImportMakesARecordingThatDetectReadsAsTheOriginal) {
  const fs::path rec = simulate("rec", 0.1, {"--cameras", "ev_a1"});
  const fs::path own = dir_ / "own";
  const std::string events = "ev_a1=" + (rec / "events/ev_a1.raw").string();
  const json j = json::parse(ok({"import", "--rig", (rec / "rig.yaml").string(), "--events", events,
                                 "--out", own.string(), "--lab", "tue", "--json", "--quiet"}));
  EXPECT_EQ(j["lab"], "tue");
  ASSERT_EQ(j["event_cameras"].size(), 1u);
  EXPECT_EQ(j["event_cameras"][0]["file"], "events/ev_a1.raw");
  EXPECT_GT(j["event_cameras"][0]["events"].get<int>(), 1000);
  const json st = json::parse(ok({"stats", own.string(), "--json"}));
  EXPECT_EQ(st["per_recording"][0]["lab"], "tue");
  EXPECT_TRUE(st["ball_event_share"].is_null());  // no truth: not known
  EXPECT_GT(st["per_recording"][0]["cameras"][0]["events"].get<int>(), 1000);
  // Given as "own/", it keeps its name; its series leave the unknown ball events empty.
  const fs::path series = dir_ / "series.csv";
  const std::string table = ok({"stats", own.string() + "/", "--series", series.string()});
  EXPECT_NE(table.find("\nown "), std::string::npos) << table;
  const std::string csv = slurp(series);
  EXPECT_NE(csv.find("\nown,ev_a1,0,"), std::string::npos) << csv.substr(0, 200);
  EXPECT_NE(csv.find(",,"), std::string::npos) << csv.substr(0, 200);
  // --check needs a truth: refused before any labelling.
  fails({"label", own.string(), "--check"}, "--check needs a simulated recording");
  fails({"label", own.string(), "--contacts", "recording"}, "has no contact list");
  const Args detect{"detect", "--camera", "ev_a1",
                    "--json", "--quiet",  "--threads",
                    "1",      "--model",  (kModels / "ball_w025.pt").string()};
  Args a = detect, b = detect;
  a.push_back(rec.string());
  b.push_back(own.string());
  const json da = json::parse(ok(a))["detections"];
  EXPECT_FALSE(da.empty());
  EXPECT_EQ(json::parse(ok(b))["detections"], da);
  // Mistakes: a camera without its file, an existing recording, a missing rig.
  fails({"import", "--rig", (rec / "rig.yaml").string(), "--events", "ev_a1", "--out",
         (dir_ / "x").string()},
        "--events ev_a1: expected CAMERA=FILE");
  fails({"import", "--rig", (rec / "rig.yaml").string(), "--events", events, "--out", own.string()},
        "exists and is not an empty folder");
  fails({"import", "--events", events, "--out", (dir_ / "x").string()}, "--rig");
  fails({"import", "--rig", (rec / "rig.yaml").string(), "--events", events, "--out",
         (dir_ / "x").string(), "--evt21-byte-order", "normal"},
        "ev_a1.raw is EVT 3.0");
  EXPECT_FALSE(fs::exists(dir_ / "x"));
}

namespace {
// A 16-bit binary PGM (P5, big-endian values), as raw-image tools write a Bayer mosaic.
void writePgm(const fs::path& file, int w, int h, const std::vector<std::uint16_t>& v,
              unsigned maxval = 4095) {
  std::ofstream out(file, std::ios::binary);
  out << "P5\n# a comment\n" << w << " " << h << "\n" << maxval << "\n";
  for (const std::uint16_t x : v) out << char(x >> 8) << char(x & 0xFF);
}
}  // namespace

TEST_F(Cli, ImportFramesWritesTheImagesAsAFrameFile) {
  const int w = 40, h = 24, n = 5;
  std::vector<std::vector<std::uint16_t>> frames(n, std::vector<std::uint16_t>(w * h));
  std::uint32_t seed = 7;
  for (auto& f : frames)
    for (auto& v : f) v = std::uint16_t((seed = seed * 1664525u + 1013904223u) >> 20);  // 12 bit
  const fs::path plain = dir_ / "plain", msb = dir_ / "msb";
  fs::create_directories(plain);
  fs::create_directories(msb);
  std::ofstream times(dir_ / "times.csv");
  times << "trigger_us\n";
  for (int k = 0; k < n; ++k) {
    const std::string name = "f00" + std::to_string(k) + ".pgm";
    writePgm(plain / name, w, h, frames[std::size_t(k)]);
    std::vector<std::uint16_t> shifted = frames[std::size_t(k)];
    for (auto& v : shifted) v = std::uint16_t(v << 4);
    writePgm(msb / name, w, h, shifted, 65535);
    times << 1000 + 5000 * k << "\n";
  }
  times.close();
  const std::string csv = (dir_ / "times.csv").string();
  for (const bool top_bits : {false, true}) {
    const fs::path out = dir_ / (top_bits ? "msb.h5" : "plain.h5");
    Args args{"import-frames", (top_bits ? msb : plain).string(),
              "--times",       csv,
              "--camera",      "fr_x",
              "--bit-depth",   "12",
              "--bayer",       "GRBG",
              "--exposure-us", "800",
              "--out",         out.string(),
              "--quiet"};
    if (top_bits) args.push_back("--msb-aligned");
    ok(args);
    const io::Hdf5FrameReader r(out);
    ASSERT_EQ(r.frameCount(), std::uint64_t(n));
    EXPECT_EQ(r.info().width_px, w);
    EXPECT_EQ(r.info().height_px, h);
    EXPECT_EQ(r.info().bayer_pattern, "GRBG");
    EXPECT_EQ(r.info().camera_name, "fr_x");
    EXPECT_EQ(r.info().exposure_us, 800);
    for (int k = 0; k < n; ++k) {
      EXPECT_EQ(r.triggerTimes()[std::size_t(k)], 1000 + 5000 * k);
      EXPECT_EQ(r.readFrame(std::uint64_t(k)), frames[std::size_t(k)]) << k;
    }
  }
  // 12-bit values given as 16 bits: stored, with a warning that the depth looks wrong.
  {
    const Result r = run({"import-frames", plain.string(), "--times", csv, "--camera", "fr_x",
                          "--bit-depth", "16", "--out", (dir_ / "deep.h5").string(), "--quiet"});
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_NE(r.err.find("the 16 bits' range (--bit-depth 16): is that"), std::string::npos)
        << r.err;
  }
  // Without --bit-depth a PGM's maxval gives the depth: 4095 is 12 bits, 1023 is 10.
  EXPECT_EQ(io::Hdf5FrameReader(dir_ / "plain.h5").info().bit_depth, 12);
  {
    const fs::path ten = dir_ / "ten";
    fs::create_directories(ten);
    writePgm(ten / "a.pgm", 2, 2, {0, 1, 1023, 7}, 1023);
    writePgm(ten / "b.pgm", 2, 2, {3, 1, 1000, 7}, 1023);
    std::ofstream(dir_ / "two.csv") << "0\n5000\n";
    ok({"import-frames", ten.string(), "--times", (dir_ / "two.csv").string(), "--camera", "fr_x",
        "--out", (dir_ / "ten.h5").string(), "--quiet"});
    const io::Hdf5FrameReader r(dir_ / "ten.h5");
    EXPECT_EQ(r.info().bit_depth, 10);
    EXPECT_EQ(r.readFrame(0), (std::vector<std::uint16_t>{0, 1, 1023, 7}));
    fails({"import-frames", ten.string(), "--times", (dir_ / "two.csv").string(), "--camera",
           "fr_x", "--msb-aligned", "--out", (dir_ / "mixed.h5").string()},
          "--msb-aligned needs --bit-depth");
    writePgm(ten / "b.pgm", 2, 2, {3, 1, 1000, 7}, 4095);
    fails({"import-frames", ten.string(), "--times", (dir_ / "two.csv").string(), "--camera",
           "fr_x", "--out", (dir_ / "mixed.h5").string()},
          "b.pgm: maxval 4095 where");
    // A PGM after an image of another kind: its maxval would go unread. --msb-aligned needs
    // --bit-depth whatever the images (both refused before any image is decoded).
    std::ofstream(ten / "0.png") << "not read";
    fails({"import-frames", ten.string(), "--times", (dir_ / "two.csv").string(), "--camera",
           "fr_x", "--out", (dir_ / "mixed.h5").string()},
          "a.pgm: a PGM (maxval 1023) where " + (ten / "0.png").string() + " is not one");
    fails({"import-frames", (ten / "0.png").string(), "--times", (dir_ / "two.csv").string(),
           "--camera", "fr_x", "--msb-aligned", "--out", (dir_ / "mixed.h5").string()},
          "--msb-aligned needs --bit-depth");
  }
  // A truncated image, a negative time, a camera name no rig could hold, a missing folder: each
  // said as such, and nothing written.
  {
    const std::string whole = slurp(plain / "f000.pgm");
    std::ofstream(dir_ / "cut.pgm", std::ios::binary) << whole.substr(0, whole.size() / 2);
    std::ofstream(dir_ / "one.csv") << "1000\n";
    const std::string one = (dir_ / "one.csv").string(), out = (dir_ / "bad.h5").string();
    const Result cut = run({"import-frames", (dir_ / "cut.pgm").string(), "--times", one,
                            "--camera", "fr_x", "--out", out});
    EXPECT_EQ(cut.rc, 1);
    EXPECT_NE(cut.err.find("cut.pgm: a damaged or truncated image"), std::string::npos) << cut.err;
    EXPECT_EQ(std::count(cut.err.begin(), cut.err.end(), '\n'), 1) << cut.err;  // one line
    std::ofstream(dir_ / "neg.csv") << "-3000\n";
    fails({"import-frames", (plain / "f000.pgm").string(), "--times", (dir_ / "neg.csv").string(),
           "--camera", "fr_x", "--out", out},
          "a trigger time may not be negative");
    EXPECT_EQ(run({"import-frames", (plain / "f000.pgm").string(), "--times", one, "--camera", "",
                   "--out", out})
                  .rc,
              2);
    fails({"import-frames", (plain / "f000.pgm").string(), "--times", one, "--camera", "fr_x",
           "--out", (plain / "f000.pgm" / "f.h5").string()},
          "cannot make the folder");
    EXPECT_FALSE(fs::exists(out));
  }
  // A header after a UTF-8 byte-order mark is still a header.
  std::ofstream(dir_ / "bom.csv") << "\xEF\xBB\xBFtrigger_us\n1000\n";
  ok({"import-frames", (plain / "f000.pgm").string(), "--times", (dir_ / "bom.csv").string(),
      "--camera", "fr_x", "--out", (dir_ / "bom.h5").string(), "--quiet"});
  EXPECT_EQ(io::Hdf5FrameReader(dir_ / "bom.h5").triggerTimes(), std::vector<TimeUs>{1000});
  // A camera's counter in the names without leading zeros: natural order (u_2 before u_10).
  const fs::path unpadded = dir_ / "unpadded";
  fs::create_directories(unpadded);
  std::ofstream times12(dir_ / "times12.csv");
  for (int k = 0; k < 12; ++k) {
    writePgm(unpadded / ("u_" + std::to_string(k) + ".pgm"), 2, 2,
             std::vector<std::uint16_t>(4, std::uint16_t(k)));
    times12 << 5000 * k << "\n";
  }
  times12.close();
  ok({"import-frames", unpadded.string(), "--times", (dir_ / "times12.csv").string(), "--camera",
      "fr_x", "--out", (dir_ / "u.h5").string(), "--quiet"});
  const io::Hdf5FrameReader u(dir_ / "u.h5");
  for (std::uint64_t k = 0; k < 12; ++k) EXPECT_EQ(u.readFrame(k)[0], k);
  fails({"import-frames", unpadded.string(), "--times", (dir_ / "times12.csv").string(), "--camera",
         "fr_x", "--out", (dir_ / "u.h5").string()},
        "exists");
  std::ofstream(dir_ / "pairs.csv") << "0,1000\n1,6000\n";
  fails({"import-frames", (plain / "f000.pgm").string(), "--times", (dir_ / "pairs.csv").string(),
         "--camera", "fr_x", "--out", (dir_ / "p.h5").string()},
        "pairs.csv:1: '0,1000': expected one trigger time");

  // Mistakes, each named, and no file left behind.
  const fs::path bad = dir_ / "bad.h5";
  fails({"import-frames", msb.string(), "--times", csv, "--camera", "fr_x", "--bit-depth", "12",
         "--out", bad.string()},
        "does not fit 12 bits (a larger --bit-depth, or --msb-aligned for values in the top "
        "bits)");
  fails({"import-frames", (plain / "f000.pgm").string(), "--times", csv, "--camera", "fr_x",
         "--out", bad.string()},
        "1 images but 5 trigger times");
  std::ofstream(dir_ / "back.csv") << "1000\n6000\n6000\n";
  fails({"import-frames", (plain / "f000.pgm").string(), "--times", (dir_ / "back.csv").string(),
         "--camera", "fr_x", "--out", bad.string()},
        "back.csv:3: 6000 us is not after the previous trigger");
  {
    std::ofstream rgb(dir_ / "rgb.ppm", std::ios::binary);
    rgb << "P6\n2 2\n255\n" << std::string(12, '\x40');
  }
  std::ofstream(dir_ / "one.csv") << "5\n";
  fails({"import-frames", (dir_ / "rgb.ppm").string(), "--times", (dir_ / "one.csv").string(),
         "--camera", "fr_x", "--out", bad.string()},
        "3 channels; a raw Bayer image has one");
  EXPECT_FALSE(fs::exists(bad));
  EXPECT_FALSE(fs::exists(bad.string() + ".part"));
}

// rallies bench: the figures with what they were measured on (backend, seed, rally).
TEST_F(Cli, BenchReportsWhatItMeasured) {
  const json d = json::parse(
      ok({"bench", "detect", "--width", "0.0625", "--repeats", "1", "--threads", "1", "--json"}));
  EXPECT_EQ(d["backend"], "opencv");  // the default, as rallies detect's
  EXPECT_EQ(d["model"], "untrained");
  EXPECT_EQ(d["repeats"], 1);
  ASSERT_EQ(d["cases"].size(), 5U);
  for (const auto& c : d["cases"]) {
    EXPECT_GT(c["opencv_ms_per_window"].get<double>(), 0.0) << c.dump();
    EXPECT_FALSE(c.contains("libtorch_ms_per_window")) << c.dump();
  }
  const json s = json::parse(ok({"bench", "sim", "--seconds", "0.05", "--no-frames", "--seed", "3",
                                 "--jobs", "1", "--json", "--quiet"}));
  EXPECT_EQ(s["seed"], 3);
  EXPECT_EQ(s["lab"], "A");
  EXPECT_EQ(s["seconds_asked"], 0.05);
  EXPECT_NEAR(s["recorded_s"].get<double>(), 0.05, 1e-6);
  EXPECT_TRUE(s["rally"].is_number_integer());
  EXPECT_TRUE(s["frame_cameras_wall_s_per_recorded_s"].is_null());  // --no-frames
  EXPECT_GT(s["one_event_camera_events_per_s"].get<double>(), 0.0);
}

TEST_F(Cli, ModelInfoDescribesAndChecksModels) {
  const fs::path ball = kModels / "ball_w025.pt", crops = kModels / "real_crops_w025.pt";
  const json j = json::parse(ok({"model", "info", ball.string(), crops.string(), "--json"}));
  ASSERT_EQ(j.size(), 2u);
  EXPECT_EQ(j[0]["in_channels"], 2);
  EXPECT_EQ(j[1]["in_channels"], 1);
  EXPECT_EQ(j[0]["input"]["window_us"], 5000);
  EXPECT_EQ(j[1]["input"]["window_us"], 1000);
  EXPECT_EQ(j[0]["bytes"], fs::file_size(ball));
  EXPECT_GT(j[0]["archive_entries"].get<int>(), 100);
  // The training report beside each model: its command trains that file.
  const std::string command = j[1]["report"]["command"];
  EXPECT_NE(command.find("--out models/real_crops_w025.pt"), std::string::npos) << command;
  EXPECT_NE(ok({"model", "info", ball.string()}).find("CRC-32 ok"), std::string::npos);
  // One flipped byte in the middle of the weights is named, with the entry it is in.
  std::string bytes = slurp(ball);
  bytes[bytes.size() / 2] = char(bytes[bytes.size() / 2] ^ 0x20);
  const fs::path bad = dir_ / "flipped.pt";
  std::ofstream(bad, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
  fails({"model", "info", bad.string()},
        "flipped.pt: not a readable rallies model (damaged archive: entry 'ball_w025.pt/data/");
  {
    // Several files: each described, the damaged one named, and the command fails.
    const Result r = run({"model", "info", bad.string(), ball.string()});
    EXPECT_EQ(r.rc, 1);
    EXPECT_NE(r.out.find("ball_w025.pt"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("damaged or not a model"), std::string::npos) << r.out;
    EXPECT_NE(r.err.find("1 of the 2 files is not a readable model"), std::string::npos) << r.err;
  }
  {
    // An average gets its own report; a report of another model beside a file is named as such.
    const fs::path avg = dir_ / "avg.pt";
    std::ofstream(avg.string() + ".json") << slurp(crops.string() + ".json");  // a stale one
    ok({"model", "average", ball.string(), "--out", avg.string()});
    const json rep = json::parse(slurp(avg.string() + ".json"));
    EXPECT_EQ(rep["averaged"], json::array({ball.string()}));
    const json info = json::parse(ok({"model", "info", avg.string(), "--json"}));
    EXPECT_TRUE(info[0]["report"]["of_this_model"].get<bool>());
    EXPECT_EQ(info[0]["report"]["averaged"].size(), 1u);
    // Its report names the weights' fingerprint: a copy under another name keeps its report,
    // and another model beside that report does not get it.
    const fs::path renamed = dir_ / "renamed.pt";
    fs::copy_file(avg, renamed);
    fs::copy_file(avg.string() + ".json", renamed.string() + ".json");
    EXPECT_TRUE(
        json::parse(ok({"model", "info", renamed.string(), "--json"}))[0]["report"]["of_this_model"]
            .get<bool>());
    fs::copy_file(crops, dir_ / "other.pt");
    fs::copy_file(avg.string() + ".json", dir_ / "other.pt.json");
    EXPECT_FALSE(json::parse(ok(
        {"model", "info", (dir_ / "other.pt").string(), "--json"}))[0]["report"]["of_this_model"]
                     .get<bool>());
    const fs::path copy = dir_ / "copy.pt";
    fs::copy_file(ball, copy);
    std::ofstream(copy.string() + ".json") << slurp(crops.string() + ".json");
    const Result r = run({"model", "info", copy.string(), "--json"});
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_FALSE(json::parse(r.out)[0]["report"]["of_this_model"].get<bool>());
    EXPECT_NE(r.err.find("does not describe"), std::string::npos) << r.err;
    std::ofstream(copy.string() + ".json") << "{bad";
    EXPECT_EQ(run({"model", "info", copy.string()}).rc, 0);  // the model is fine
    fails({"model", "average", ball.string(), "--out", dir_.string()}, "is a folder");
  }
  fs::create_directories(dir_ / "rec");
  fails({"detect", "--model", bad.string(), "--camera", "ev_a1", (dir_ / "rec").string()},
        "flipped.pt: not a readable rallies model (damaged archive");
}

TEST_F(Cli, DetectFindsTheSimulatedBallAndTrackTriangulatesIt) {
  const Args cameras{"ev_a1", "ev_b2"};
  Args sim_extra{"--cameras"};
  sim_extra.insert(sim_extra.end(), cameras.begin(), cameras.end());
  const fs::path rec = simulate("rec", 0.1, sim_extra);
  const Rig rig = loadRig(rec / "rig.yaml");
  const auto truth = sim::TruthBall::read(rec);

  Args track{"track", rec.string(), "--json", "--detections"};
  for (const auto& cam_name : cameras) {
    const std::string out =
        ok({"detect", rec.string(), "--model", (kModels / "ball_w025.pt").string(), "--camera",
            cam_name, "--json", "--quiet", "--threads", "1"});
    const fs::path file = dir_ / (cam_name + ".json");
    std::ofstream(file) << out;
    track.push_back(file.string());

    const json det = json::parse(out);
    EXPECT_EQ(det["camera"], cam_name);
    // What ran: full frames (no crop), from the start, to the end, on one thread.
    EXPECT_TRUE(det["crop_px"].is_null());
    EXPECT_TRUE(det["start_s"].is_null());
    EXPECT_TRUE(det["duration_s"].is_null());
    EXPECT_EQ(det["threads"], 1);
    const CameraModel& cam = rig.camera(cam_name);
    std::vector<double> err_px;
    for (const auto& d : det["detections"]) {
      EXPECT_GE(d["confidence"].get<double>(), 0.0);
      EXPECT_LE(d["confidence"].get<double>(), 1.0);
      if (d["confidence"].get<double>() < 0.5) continue;
      const auto uv = project(cam, truth.at(d["t_us"].get<TimeUs>()).p_m);
      ASSERT_TRUE(uv.has_value());
      err_px.push_back(
          std::hypot(d["x_px"].get<double>() - uv->x(), d["y_px"].get<double>() - uv->y()));
    }
    ASSERT_GE(err_px.size(), 20u) << cam_name << ": too few confident detections";
    std::nth_element(err_px.begin(), err_px.begin() + long(err_px.size() / 2), err_px.end());
    EXPECT_LT(err_px[err_px.size() / 2], 1.5) << cam_name << ": median error against the truth";
  }

  fails({"detect", rec.string(), "--model", (kModels / "ball_w025.pt").string(), "--camera",
         "ev_a1", "--crop", "1024"},
        "--crop 1024 is larger than camera ev_a1's 1280x720 sensor");
  fails({"detect", rec.string(), "--model", (kModels / "ball_w025.pt").string(), "--camera",
         "ev_a1", "--start", "500", "--quiet"},
        "the events run from 0.");
  fails({"detect", rec.parent_path().string(), "--model", (kModels / "ball_w025.pt").string(),
         "--camera", "ev_a1"},
        "give one of them");
  const json tr = json::parse(ok(track));
  ASSERT_GE(tr["track"].size(), 20u);
  std::size_t measured = 0;
  for (const auto& step : tr["track"]) {
    if (!step.contains("measured_p_m")) continue;
    ++measured;
    const auto t_us = TimeUs(std::llround(step["t_s"].get<double>() * 1e6));
    const Vec3 p{step["measured_p_m"][0].get<double>(), step["measured_p_m"][1].get<double>(),
                 step["measured_p_m"][2].get<double>()};
    EXPECT_LT((p - truth.at(t_us).p_m).norm(), 0.02) << "t " << t_us << " us";
  }
  EXPECT_GE(measured, 20u);
  EXPECT_EQ(tr["measured"].get<std::size_t>(), measured);

  // Malformed detections files: an error naming the file and the entry.
  const json good = json::parse(std::ifstream(track[4]));
  const auto withEdit = [&](const std::function<void(json&)>& edit) {
    json bad = good;
    edit(bad);
    const fs::path file = dir_ / "bad.json";
    std::ofstream(file) << bad.dump();
    return Args{"track", rec.string(), "--json", "--detections", file.string(), track[5]};
  };
  fails(withEdit([](json& j) { j["detections"][0]["t_us"] = 1e30; }), "detections[0]: t_us");
  fails(withEdit([](json& j) { j["detections"][1]["x_px"] = 1e308; }), "detections[1]: x_px");
  fails(withEdit([](json& j) { j["detections"][0]["confidence"] = -1; }),
        "detections[0]: confidence");
  fails(withEdit([](json& j) { j["detections"] = json::object(); }), "must be a list");
  fails(withEdit([](json& j) { std::swap(j["detections"][0], j["detections"][5]); }),
        "times go backwards");
}

// A launched ball (no racket before its bounce): its bounce is scored against the truth, and
// without the truth (a rig file) the track gives the bounce it reached, as last predicted.
TEST_F(Cli, TrackScoresALaunchedBallAndPredictsItsBounceWithoutTruth) {
  const fs::path rec = dir_ / "launch";
  ok({"simulate", "--preset", "launcher", "--seed", "1", "--max-duration", "0.5", "--cameras",
      "ev_a1", "ev_b2", "--out", rec.string(), "--quiet", "--jobs", "1"});
  const fs::path r = rec / "rally_00000";
  Args files;
  for (const char* cam : {"ev_a1", "ev_b2"}) {
    const fs::path f = dir_ / (std::string(cam) + ".json");
    std::ofstream(f) << ok({"detect", r.string(), "--model", (kModels / "ball_w025.pt").string(),
                            "--camera", cam, "--crop", "96", "--json", "--quiet", "--threads",
                            "1"});
    files.push_back(f.string());
  }
  EXPECT_EQ(json::parse(slurp(files.front()))["crop_px"], 96);
  const auto truth = sim::readTruthContacts(r);
  ASSERT_FALSE(truth.empty());
  ASSERT_EQ(truth.front().type, physics::ContactType::Table);
  Args track{"track", r.string(), "--json", "--detections"};
  track.insert(track.end(), files.begin(), files.end());
  const json with_truth = json::parse(ok(track));
  ASSERT_EQ(with_truth["true_bounces"].size(), 1u);
  const json& b = with_truth["true_bounces"][0];
  EXPECT_NEAR(b["t_s"].get<double>(), double(truth.front().t_us) * 1e-6, 1e-6);
  ASSERT_EQ(b["predictions"].size(), 2u);  // 50 and 100 ms ahead
  for (const auto& p : b["predictions"]) {
    ASSERT_TRUE(p.contains("error_m")) << p.dump();
    EXPECT_LT(p["error_m"].get<double>(), 0.05) << p.dump();
  }
  // Right before the bounce the filter may have bounced already and predict the next flight's:
  // such a step is not this bounce's prediction.
  Args close = track;
  for (const char* h : {"--horizons-ms", "0", "1", "2"}) close.emplace_back(h);
  for (const auto& p : json::parse(ok(close))["true_bounces"][0]["predictions"]) {
    ASSERT_TRUE(p.contains("error_m")) << p.dump();
    EXPECT_LT(p["error_m"].get<double>(), 0.05) << p.dump();
    EXPECT_LT(std::abs(p["dt_ms"].get<double>()), 10.0) << p.dump();
  }
  Args rig_track{"track", "--rig", (r / "rig.yaml").string(), "--json", "--detections"};
  rig_track.insert(rig_track.end(), files.begin(), files.end());
  const json without = json::parse(ok(rig_track));
  ASSERT_EQ(without["predicted_bounces"].size(), 1u);
  const json& pb = without["predicted_bounces"][0];
  const Vec3 p_true = truth.front().p_m;
  EXPECT_NEAR(pb["t_s"].get<double>(), double(truth.front().t_us) * 1e-6, 0.003);
  EXPECT_LT(
      std::hypot(pb["p_m"][0].get<double>() - p_true.x(), pb["p_m"][1].get<double>() - p_true.y()),
      0.02);
  EXPECT_TRUE(pb["predictions"][0].contains("p_m"));
  // Without a truth there is no error, only the distance from the last prediction.
  EXPECT_FALSE(pb["predictions"][0].contains("error_m"));
  EXPECT_TRUE(pb["predictions"][0].contains("from_last_prediction_m"));
  // Every step's estimate is of its own time: the JSON's steps move on.
  const json& steps = without["track"];
  for (std::size_t i = 1; i < steps.size(); ++i) {
    if (steps[i].contains("p_m") && steps[i - 1].contains("p_m") &&
        steps[i]["segment"] == steps[i - 1]["segment"]) {
      EXPECT_NE(steps[i]["p_m"], steps[i - 1]["p_m"]) << i;
    }
  }
}

// A user's own cameras: `rallies detect` on bare event files (RAW, HDF5) as a camera records
// them, `rallies track` with a rig file; the same answers as on the recording they came from.
TEST_F(Cli, DetectRunsOnBareEventFilesAndTrackOnARigFile) {
  const fs::path rec = simulate("rec", 0.1, {"--cameras", "ev_a1", "ev_b2"});
  const std::string model = (kModels / "ball_w025.pt").string();
  const fs::path h5 = dir_ / "cam.hdf5", raw = dir_ / "ev_b2.raw", rig = dir_ / "lab.yaml";
  ok({"convert", (rec / "events" / "ev_a1.raw").string(), h5.string()});
  fs::copy_file(rec / "events" / "ev_b2.raw", raw);
  fs::copy_file(rec / "rig.yaml", rig);
  const Args common{"--model", model, "--json", "--quiet", "--threads", "1"};
  const auto detect = [&](Args args) {
    args.insert(args.begin(), "detect");
    args.insert(args.end(), common.begin(), common.end());
    return json::parse(ok(args));
  };

  const json a_rec = detect({rec.string(), "--camera", "ev_a1"});
  const json a_file = detect({h5.string(), "--camera", "ev_a1"});
  const json b_rec = detect({rec.string(), "--camera", "ev_b2"});
  const json b_file = detect({raw.string()});  // named after the file
  EXPECT_EQ(a_rec["format"], "EVT 3.0");
  EXPECT_EQ(a_file["format"], "HDF5");
  EXPECT_EQ(b_file["format"], "EVT 3.0");
  EXPECT_EQ(a_file["camera"], "ev_a1");
  EXPECT_EQ(b_file["camera"], "ev_b2");
  EXPECT_EQ(a_file["sensor"], json::array({1280, 720}));
  EXPECT_EQ(a_file["events_read"], a_rec["events_read"]);
  EXPECT_GT(a_file["events_read"].get<std::int64_t>(), 1000);
  EXPECT_GE(a_rec["detections"].size(), 20u);
  EXPECT_EQ(a_file["detections"], a_rec["detections"]);
  EXPECT_EQ(b_file["detections"], b_rec["detections"]);
  // A recording folder without a truth (not made by the simulator) is detected as well.
  const fs::path bare_rec = dir_ / "bare_rec";
  fs::copy(rec, bare_rec, fs::copy_options::recursive);
  fs::remove(bare_rec / "truth.h5");
  EXPECT_EQ(detect({bare_rec.string(), "--camera", "ev_b2"})["detections"], b_rec["detections"]);
  {
    // Its recording.yaml still names the truth it lost: track says so.
    std::ofstream(dir_ / "ar.json") << a_rec.dump();
    std::ofstream(dir_ / "br.json") << b_rec.dump();
    const Result r = run({"track", bare_rec.string(), "--detections", (dir_ / "ar.json").string(),
                          (dir_ / "br.json").string()});
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_NE(r.err.find("recording.yaml names its truth truth.h5, which is missing"),
              std::string::npos)
        << r.err;
  }

  const auto save = [&](const json& j, const std::string& name) {
    const fs::path f = dir_ / name;
    std::ofstream(f) << j.dump();
    return f.string();
  };
  const std::string da = save(a_file, "a.json"), db = save(b_file, "b.json");
  const json from_rig =
      json::parse(ok({"track", "--rig", rig.string(), "--json", "--detections", da, db}));
  const json from_rec = json::parse(ok({"track", rec.string(), "--json", "--detections",
                                        save(a_rec, "ar.json"), save(b_rec, "br.json")}));
  EXPECT_GE(from_rig["measured"].get<int>(), 20);
  EXPECT_EQ(from_rig["track"], from_rec["track"]);
  EXPECT_EQ(from_rig["rig"], rig.string());
  EXPECT_TRUE(from_rig["recording"].is_null());
  EXPECT_TRUE(from_rig["true_bounces"].is_null());  // no truth without a recording
  EXPECT_TRUE(from_rig["predicted_bounces"].is_array());
  EXPECT_TRUE(from_rec["predicted_bounces"].is_null());
  EXPECT_TRUE(from_rec["true_bounces"].is_array());
  EXPECT_TRUE(a_file["recording_id"].is_null());  // a bare file's
  EXPECT_EQ(a_rec["recording_id"], sim::recordingId(rec));
  // Detections of another recording, of a sensor of another size, on another grid: errors; on
  // shifted clocks: a warning.
  {
    const fs::path other = dir_ / "other_rec";
    fs::copy(rec, other, fs::copy_options::recursive);
    std::ofstream(other / "recording.yaml", std::ios::app) << "# another\n";
    fails({"track", other.string(), "--detections", save(a_rec, "ar.json"), save(b_rec, "br.json")},
          "ar.json: detections of another recording than");
    fails({"render", other.string(), "--camera", "ev_a1", "--detections", save(a_rec, "ar.json"),
           "--png", (dir_ / "o.png").string()},
          "detections of another recording");
    json odd = a_file;
    odd["sensor"] = json::array({640, 480});
    fails({"track", "--rig", rig.string(), "--detections", save(odd, "odd.json"), db},
          "detections on a 640x480 sensor, but camera ev_a1 is 1280x720");
    odd = a_file;
    odd["period_us"] = 3000;
    fails({"track", "--rig", rig.string(), "--detections", save(odd, "odd.json"), db},
          "every 3000 us");
    odd = a_file;
    for (auto& d : odd["detections"]) d["t_us"] = d["t_us"].get<TimeUs>() + 1250;
    const Result shifted =
        run({"track", "--rig", rig.string(), "--detections", save(odd, "odd.json"), db});
    EXPECT_EQ(shifted.rc, 0) << shifted.err;
    EXPECT_NE(shifted.err.find("are the files' times on one grid"), std::string::npos)
        << shifted.err;
    odd = a_rec;
    odd["detections"].back()["t_us"] = TimeUs(1'000'000'000'000);
    fails({"track", rec.string(), "--detections", save(odd, "odd.json"), save(b_rec, "br.json")},
          "outside");
  }

  // Pictures of the answers: the detection nearest to the time, on the recording or the file.
  const json& d0 = a_rec["detections"][a_rec["detections"].size() / 2];
  const auto t_us = d0["t_us"].get<TimeUs>();
  const fs::path png = dir_ / "view.png";
  const std::string said =
      ok({"render", rec.string(), "--camera", "ev_a1", "--time",
          std::to_string(1e-6 * double(t_us - sim::readRecordingInfo(rec).start_us)),
          "--detections", da, "--png", png.string()});
  char expected[96];
  std::snprintf(expected, sizeof expected, "detection +0.0 ms: (%.1f, %.1f)",
                d0["x_px"].get<double>(), d0["y_px"].get<double>());
  EXPECT_NE(said.find(expected), std::string::npos) << said;
  EXPECT_EQ(slurp(png).substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_NE(
      ok({"render", h5.string(), "--detections", da, "--png", png.string()}).find("detection"),
      std::string::npos);
  fails({"render", raw.string(), "--camera", "ev_b2", "--detections", da, "--png", png.string()},
        "detections of camera ev_a1, not ev_b2");
  // Without --camera, the camera the file's header names; the picture's sensor size.
  fails({"render", h5.string(), "--detections", db, "--png", png.string()},
        "detections of camera ev_b2, not ev_a1");
  {
    json odd = a_file;
    odd["sensor"] = json::array({640, 480});
    fails({"render", h5.string(), "--detections", save(odd, "odd.json"), "--png", png.string()},
          "detections on a 640x480 sensor, but " + h5.string() + " is 1280x720");
  }
  // The camera asked for is the one the file's header names.
  fails({"render", h5.string(), "--camera", "ev_b2", "--png", png.string()},
        "holds the events of camera 'ev_a1', not of 'ev_b2'");
  fails({"render", h5.string(), "--evt21-byte-order", "legacy", "--png", png.string()},
        "--evt21-byte-order is for EVT 2.1 input");
  fails({"render", rec.string(), "--camera", "ev_a1", "--geometry", "1280x720", "--png",
         png.string()},
        "--geometry is for a bare event file");

  // A DAT file whose header gives no sensor size: an error that says so, then --geometry.
  {
    std::vector<std::pair<std::uint32_t, std::uint32_t>> records;
    for (std::uint32_t i = 0; i < 3000; ++i)
      records.emplace_back(i * 10, io::dat::cdData(600 + i % 20, 300 + (i / 20) % 20, i % 2));
    const fs::path f = dir_ / "old.dat";
    std::ofstream(f, std::ios::binary) << test_support::datFile("% Version 2\n", records);
    fails({"detect", f.string(), "--model", model}, "gives no sensor geometry");
    const json j = detect({f.string(), "--geometry", "1280x720"});
    EXPECT_EQ(j["format"], "DAT");
    EXPECT_EQ(j["sensor"], json::array({1280, 720}));
    EXPECT_EQ(j["events_read"], 3000);
    EXPECT_GT(j["windows"].get<int>(), 0);
  }

  // Bad input.
  fails({"detect", rec.string(), "--camera", "ev_zz", "--model", model},
        "no event camera 'ev_zz' (it has ev_a1, ev_b2)");
  fails({"render", rec.string(), "--png", png.string()}, "a recording folder needs --camera");
  const fs::path notes = dir_ / "notes.txt";
  std::ofstream(notes) << "not events\n";
  fails({"render", rec.string(), "--camera", "ev_a1", "--detections", notes.string(), "--png",
         png.string()},
        "not JSON");
  fails({"detect", rec.string(), "--model", model}, "needs --camera");
  fails(
      {"eval", "detector", rec.string(), (rec / ".." / rec.filename()).string(), "--model", model},
      "recording given twice");
  fails({"detect", rec.string(), "--camera", "ev_a1", "--geometry", "1280x720", "--model", model},
        "--geometry is for a bare event file");
  fails({"detect", h5.string(), "--geometry", "12x", "--model", model}, "--geometry");
  fails({"detect", h5.string(), "--geometry", "640x480", "--model", model},
        "gives the sensor as 1280x720, not the 640x480 asked for");
  fails({"detect", notes.string(), "--model", model}, "not a known event file");
  const std::string bytes = slurp(raw);
  const fs::path cut = dir_ / "cut.raw";
  std::ofstream(cut, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size() / 2 | 1));
  fails({"detect", cut.string(), "--model", model}, "truncated");
  fails({"render", cut.string(), "--png", png.string()}, "--skip-invalid` keeps what can be read");
  const json skipped = detect({cut.string(), "--skip-invalid"});
  EXPECT_EQ(skipped["skipped_invalid"], 1);
  fails({"track", "--detections", da, db}, "give a recording folder or --rig");
  fails({"track", rec.string(), "--rig", rig.string(), "--detections", da, db}, "not both");
  // A file whose header names its camera keeps that name; a file of a camera the rig lacks is
  // named in track's error.
  fails({"detect", raw.string(), "--camera", "cam1", "--model", model},
        "holds the events of camera 'ev_b2', not of 'cam1'");
  const fs::path h5_copy = dir_ / "copy_of_a.hdf5";
  fs::copy_file(h5, h5_copy);
  EXPECT_EQ(detect({h5_copy.string(), "--duration", "0.02"})["camera"], "ev_a1");
  json renamed = b_file;
  renamed["camera"] = "cam1";
  fails({"track", "--rig", rig.string(), "--detections", da, save(renamed, "c.json")},
        "no camera named 'cam1'");
}

// Detections files made here from a thrown ball projected into two of lab A's event cameras
// (the exact image positions and velocities), tracked with the rig file: what `track` does with
// odd and damaged files.
TEST_F(Cli, TrackReadsDetectionsFilesStrictlyAndKeepsItsTimes) {
  const std::string rig = std::string(RALLIES_SOURCE_DIR) + "/configs/lab_a.yaml";
  const Rig lab = loadRig(rig);
  const auto ball = [](double t) {  // a free flight, no drag: only its images matter here
    return Vec3(-1.2 + 5.0 * t, 0.3 * t, 0.3 + 1.0 * t - 4.905 * t * t);
  };
  const auto file = [&](const std::string& camera, TimeUs t0_us) {
    const CameraModel& cam = lab.camera(camera);
    json j{{"camera", camera},
           {"recording_id", nullptr},
           {"sensor", json::array({cam.width_px, cam.height_px})},
           {"period_us", 2500}};
    j["detections"] = json::array();
    for (int k = 0; k <= 80; ++k) {
      const double t = 2.5e-3 * k;
      const auto uv = project(cam, ball(t));
      const auto ahead = project(cam, ball(t + 1e-4)), behind = project(cam, ball(t - 1e-4));
      if (!uv || !ahead || !behind) continue;
      const Vec2 v_px_per_ms = (*ahead - *behind) / 0.2;
      j["detections"].push_back({{"t_us", t0_us + TimeUs(k) * 2500},
                                 {"x_px", uv->x()},
                                 {"y_px", uv->y()},
                                 {"r_px", 8.0},
                                 {"vx_px_per_ms", v_px_per_ms.x()},
                                 {"vy_px_per_ms", v_px_per_ms.y()},
                                 {"confidence", 0.9}});
    }
    return j;
  };
  const auto save = [&](const json& j, const std::string& name) {
    const fs::path f = dir_ / name;
    std::ofstream(f) << j.dump();
    return f.string();
  };
  const auto track = [&](const json& a, const json& b) {
    return run(
        {"track", "--rig", rig, "--json", "--detections", save(a, "a.json"), save(b, "b.json")});
  };
  const json a = file("ev_a1", 1'000'000), b = file("ev_b1", 1'000'000);
  ASSERT_GE(a["detections"].size(), 60u);
  ASSERT_GE(b["detections"].size(), 60u);
  const Result plain = track(a, b);
  ASSERT_EQ(plain.rc, 0) << plain.err;
  const json base = json::parse(plain.out);
  EXPECT_GE(base["measured"].get<int>(), 60);
  EXPECT_TRUE(plain.err.empty()) << plain.err;
  std::size_t estimated = 0;
  for (const auto& p : base["track"]) {
    EXPECT_EQ(p["t_us"].get<TimeUs>() % 2500, 0) << p;
    if (!p.contains("v_mps")) continue;
    ++estimated;
    EXPECT_LT(std::abs(p["v_mps"][0].get<double>() - 5.0), 0.5) << p;
  }
  EXPECT_GE(estimated, 50u);

  // Absolute times (Unix-epoch microseconds, and near the 4e18 limit) give the same track: it
  // runs from the first detection, and each step keeps its whole microseconds.
  for (const TimeUs t0 : {TimeUs(1'700'000'000'000'000), TimeUs(3'900'000'000'000'000'000)}) {
    const Result shifted = track(file("ev_a1", t0), file("ev_b1", t0));
    ASSERT_EQ(shifted.rc, 0) << shifted.err;
    const json j = json::parse(shifted.out);
    ASSERT_EQ(j["track"].size(), base["track"].size());
    for (std::size_t i = 0; i < j["track"].size(); ++i) {
      const json &p = j["track"][i], &q = base["track"][i];
      EXPECT_EQ(p["t_us"].get<TimeUs>() - t0, q["t_us"].get<TimeUs>() - 1'000'000) << i;
      EXPECT_EQ(p.value("v_mps", json()), q.value("v_mps", json())) << i;
      EXPECT_EQ(p.value("p_m", json()), q.value("p_m", json())) << i;
    }
  }

  // Image velocities in px/s instead of px/ms: a 3D speed no ball has. The steps are used
  // without them, the JSON on stdout stays JSON, and a warning says so.
  {
    json fa = a, fb = b;
    for (json* f : {&fa, &fb})
      for (auto& d : (*f)["detections"]) {
        d["vx_px_per_ms"] = d["vx_px_per_ms"].get<double>() * 1000;
        d["vy_px_per_ms"] = d["vy_px_per_ms"].get<double>() * 1000;
      }
    const Result fast = track(fa, fb);
    ASSERT_EQ(fast.rc, 0) << fast.err;
    const json j = json::parse(fast.out);
    EXPECT_EQ(j["measured"], base["measured"]);
    EXPECT_NE(fast.err.find("give a speed above 60 m/s, and the step was used without its "
                            "velocity"),
              std::string::npos)
        << fast.err;
    std::size_t with_estimate = 0;
    for (const auto& p : j["track"]) with_estimate += p.contains("v_mps");
    EXPECT_GE(with_estimate, 50u);
  }

  // Detections off the camera's image: a warning naming the file; a ball cut by the border,
  // answered a few pixels beyond it, is none.
  {
    json edge = a;
    edge["detections"][0]["x_px"] = -3.0;
    const Result r = track(edge, b);
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_EQ(r.err.find("lie outside"), std::string::npos) << r.err;
  }
  {
    json off = a;
    for (auto& d : off["detections"]) d["x_px"] = 5000.0;
    const Result r = track(off, b);
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_NE(r.err.find("lie outside camera ev_a1's 1280x720 image"), std::string::npos) << r.err;
  }

  // Damaged files: each named, with the detection's index where one is at fault.
  const std::string db = save(b, "b.json");
  const auto refused = [&](const json& j, const std::string& needle) {
    fails({"track", "--rig", rig, "--detections", save(j, "bad.json"), db}, needle);
  };
  json bad = a;
  bad["detections"][5]["x_px"] = "1.0";
  refused(bad, "bad.json: detections[5]: x_px must be a number in [-100000, 100000], got \"1.0\"");
  bad = a;
  bad["detections"][3].erase("confidence");
  refused(bad, "detections[3]: 'confidence' is missing");
  bad = a;
  bad["detections"][2] = 7;
  refused(bad, "detections[2]: not an object, got 7");
  bad = a;
  bad["camera"] = 5;
  refused(bad, "'camera' must be a string, got 5");
  bad["camera"] = std::string("ev_a1") + '\n';
  refused(bad, "'camera' holds a control character");
  bad = a;
  bad["sensor"] = json::array({4294968576LL, 720});  // 2^32 + 1280
  refused(bad, "'sensor' must be [width, height] in pixels (1 to 16384 each)");
  bad = a;
  bad["camera"] = "fi_a1";
  bad.erase("sensor");
  refused(bad, "camera fi_a1 is a frame camera");
  bad = json::array({a});
  refused(bad, "its top level is not an object");
  // Two files joined: the second is not ignored.
  const fs::path joined = dir_ / "joined.json";
  std::ofstream(joined) << a.dump() << "\n" << a.dump() << "\n";
  fails({"track", "--rig", rig, "--detections", joined.string(), db}, "not JSON");
}

TEST_F(Cli, EvaluationsRunOnEitherBackendWithTheSameScores) {
  const fs::path rec = simulate("rec", 0.1, {"--cameras", "ev_a1"});
  std::vector<json> results;
  for (const char* backend : {"libtorch", "opencv"}) {
    results.push_back(json::parse(
        ok({"eval", "detector", rec.string(), "--model", (kModels / "ball_w025.pt").string(),
            "--backend", backend, "--threads", "1", "--json", "--quiet"})));
    EXPECT_EQ(results.back()["backend"], backend);
    // What else the numbers depend on, to repeat the run.
    EXPECT_EQ(results.back()["seed"], 1);
    EXPECT_EQ(results.back()["threads"], 1);
    EXPECT_TRUE(results.back()["max_windows_per_camera"].is_null());
    EXPECT_EQ(results.back()["recordings"], json::array({rec.string()}));
  }
  const json &a = results[0]["labs"][0], &b = results[1]["labs"][0];
  EXPECT_GT(a["visible"].get<int>(), 10);
  EXPECT_EQ(a["visible"], b["visible"]);
  EXPECT_EQ(a["detected"], b["detected"]);
  EXPECT_NEAR(a["error_px"]["mean"].get<double>(), b["error_px"]["mean"].get<double>(), 0.01);
  // The speed bins hold every window with a visible ball.
  int binned = 0, binned_detected = 0;
  for (const auto& bin : a["by_speed"]) {
    binned += bin["visible"].get<int>();
    binned_detected += bin["detected"].get<int>();
  }
  EXPECT_EQ(binned, a["visible"].get<int>());
  EXPECT_EQ(binned_detected, a["detected"].get<int>());
  // --by-camera: the same bins per camera name, summing to them.
  const json per = json::parse(
      ok({"eval", "detector", rec.string(), "--model", (kModels / "ball_w025.pt").string(),
          "--threads", "1", "--json", "--quiet", "--by-camera", "--by-ball-events",
          "--by-direction", "--backend", "libtorch"}));
  const json& cams = per["labs"][0]["by_camera"];
  ASSERT_EQ(cams.size(), 1U);
  EXPECT_EQ(cams[0]["camera"], "ev_a1");
  ASSERT_EQ(cams[0]["by_speed"].size(), a["by_speed"].size());
  for (std::size_t i = 0; i < a["by_speed"].size(); ++i) {
    EXPECT_EQ(cams[0]["by_speed"][i]["visible"], a["by_speed"][i]["visible"]);
    EXPECT_EQ(cams[0]["by_speed"][i]["median_along_px"], a["by_speed"][i]["median_along_px"]);
  }
  // --by-ball-events: the speed bins split by the events on the ball's path, summing to them.
  int in_cells = 0;
  for (const auto& cell : per["labs"][0]["by_ball_events"]) in_cells += cell["visible"].get<int>();
  EXPECT_EQ(in_cells, a["visible"].get<int>());
  // --by-direction: the windows fast enough for a direction (0.5 px/ms), split by it; their
  // detections are at most the bins' from 0.25 px/ms on, and the directions are the 8 names.
  int moving = 0, moving_detected = 0, upper_detected = 0;
  for (const auto& cell : per["labs"][0]["by_direction"]) {
    moving += cell["visible"].get<int>();
    moving_detected += cell["detected"].get<int>();
    EXPECT_NE(std::string("right down-right down down-left left up-left up up-right")
                  .find(cell["direction"].get<std::string>()),
              std::string::npos);
  }
  for (const auto& bin : a["by_speed"])
    if (bin["min_px_per_ms"].get<double>() >= 0.25) upper_detected += bin["detected"].get<int>();
  EXPECT_GT(moving, 0);
  EXPECT_LE(moving_detected, upper_detected);
  // With --by-camera also per camera: one camera here, so the same cells.
  EXPECT_EQ(cams[0]["by_direction"], per["labs"][0]["by_direction"]);
  // --windows: one CSV row per window, agreeing with the counts.
  const fs::path csv = dir_ / "windows.csv";
  ok({"eval", "detector", rec.string(), "--model", (kModels / "ball_w025.pt").string(), "--threads",
      "1", "--quiet", "--windows", csv.string()});
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("lab,camera,t_us,visible,", 0), 0U) << line;
  int rows = 0, detected = 0;
  while (std::getline(in, line)) {
    ++rows;
    std::vector<std::string> f;
    std::istringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 22U) << line;
    detected += f[9] == "1";
  }
  EXPECT_EQ(rows, a["windows"].get<int>());
  EXPECT_EQ(detected, a["detected"].get<int>());
  fails({"eval", "detector", rec.string(), "--model", (kModels / "ball_w025.pt").string(),
         "--backend", "cuda"},
        "--backend");
  // A period longer than the recording gives no window: an error, not a table of nothing.
  fails({"eval", "detector", rec.string(), "--model", (kModels / "ball_w025.pt").string(),
         "--period-us", "1000000", "--quiet"},
        "give no window at --period-us 1000000");
  // No answer at all (threshold 1): the statistics of nothing are null, not 0.
  const json none = json::parse(
      ok({"eval", "detector", rec.string(), "--model", (kModels / "ball_w025.pt").string(),
          "--threads", "1", "--json", "--quiet", "--threshold", "1"}));
  const json& n0 = none["labs"][0];
  EXPECT_EQ(n0["detected"], 0);
  EXPECT_TRUE(n0["error_px"].is_null());
  EXPECT_TRUE(n0["median_error_px"].is_null());
  EXPECT_EQ(n0["detection_rate"], 0.0);
  for (const auto& bin : n0["by_speed"]) {
    EXPECT_TRUE(bin["error_px"].is_null()) << bin.dump();
    EXPECT_EQ(bin["detection_rate"].is_null(), bin["visible"] == 0) << bin.dump();
  }
  // One camera: nothing to triangulate; said so, and no statistics.
  const Result dt = run({"eval", "detector-tracking", rec.string(), "--model",
                         (kModels / "ball_w025.pt").string(), "--threads", "1"});
  EXPECT_EQ(dt.rc, 0) << dt.err;
  EXPECT_NE(dt.err.find("no tick was measured"), std::string::npos) << dt.err;
  const json dtj =
      json::parse(ok({"eval", "detector-tracking", rec.string(), "--model",
                      (kModels / "ball_w025.pt").string(), "--threads", "1", "--json"}));
  EXPECT_TRUE(dtj["recordings"][0]["position_error_mm"].is_null());
  EXPECT_TRUE(dtj["recordings"][0]["median_position_error_mm"].is_null());
}

// --by-recording: every camera of every recording with the sensor parameters of its
// recording.yaml, and the fit of the error on them once there are enough cameras.
TEST_F(Cli, EvalDetectorByRecordingListsTheSensorDrawsAndFitsTheErrorOnThem) {
  const fs::path one = simulate("one", 0.1, {"--cameras", "ev_a1", "ev_b1"});
  const std::string model = (kModels / "ball_w025.pt").string();
  const json j =
      json::parse(ok({"eval", "detector", one.string(), "--model", model, "--threads", "1",
                      "--json", "--quiet", "--by-recording", "--period-us", "10000"}));
  ASSERT_EQ(j["by_recording"].size(), 2U);
  const auto info = sim::readRecordingInfo(one);
  ASSERT_EQ(info.event_sensors.size(), 2U);
  for (std::size_t k = 0; k < 2; ++k) {
    const json& c = j["by_recording"][k];
    const sim::EventSensorConfig& s = info.event_sensors[k].value();
    EXPECT_EQ(c["camera"], "rally_00000/" + info.event_files[k].first);
    EXPECT_NEAR(c["cutoff_hz"].get<double>(), s.cutoff_hz, 1e-9);
    EXPECT_NEAR(c["contrast"].get<double>(), 0.5 * (s.contrast_on + s.contrast_off), 1e-12);
    EXPECT_EQ(c["visible"], j["labs"][0]["cameras"][k]["visible"]);
  }
  // Two cameras cannot carry a fit of three terms: said, not fatal.
  EXPECT_TRUE(j["draw_fit"].is_null());
  EXPECT_NE(j["draw_fit_error"].get<std::string>().find("cameras"), std::string::npos);
  // Three recordings of two cameras: a fit with its terms and their standard errors.
  const fs::path three = dir_ / "three";
  ok({"simulate", "--lab", "A", "--preset", "elite", "--seed", "5", "--rallies", "3",
      "--max-duration", "0.1", "--cameras", "ev_a1", "ev_b1", "--out", three.string(), "--quiet",
      "--jobs", "1"});
  const json f =
      json::parse(ok({"eval", "detector", three.string(), "--model", model, "--threads", "1",
                      "--json", "--quiet", "--by-recording", "--period-us", "10000"}));
  ASSERT_EQ(f["by_recording"].size(), 6U);
  ASSERT_TRUE(f["draw_fit"].is_object()) << f.dump();
  EXPECT_EQ(f["draw_fit"]["reference_lab"], "A");
  ASSERT_EQ(f["draw_fit"]["terms"].size(), 3U);
  EXPECT_EQ(f["draw_fit"]["terms"][1]["name"], "contrast");
  EXPECT_EQ(f["draw_fit"]["terms"][2]["name"], "lag (ms)");
  const std::string text = ok({"eval", "detector", three.string(), "--model", model, "--threads",
                               "1", "--quiet", "--by-recording", "--period-us", "10000"});
  EXPECT_NE(text.find("cut-off (Hz)"), std::string::npos) << text;
  EXPECT_NE(text.find("fitted on the draws"), std::string::npos) << text;
}

TEST_F(Cli, SimVsRealReportsTheMeanShapes) {
  const fs::path real = fs::path(RALLIES_SHARED_DIR) / "data/real/tuebingen-event-crops";
  if (!fs::exists(real / "crops.bin")) GTEST_SKIP() << "no real crops at " << real;
  const json j = json::parse(ok({"eval", "sim-vs-real", "--real", real.string(), "--calibrated",
                                 "--samples", "60", "--json"}));
  for (const char* set : {"real", "simulated"}) {
    const json& p = j[set]["mean_shape_profile"];
    const int half = p["half_px"].get<int>();
    ASSERT_EQ(p["along"].size(), std::size_t(2 * half + 1)) << set;
    ASSERT_EQ(p["across"].size(), std::size_t(2 * half + 1)) << set;
    // A ring: the profile along the motion peaks on the ball's outline, ahead and behind.
    const auto along = p["along"].get<std::vector<double>>();
    const auto peak = [&](int from, int to) {
      int best = from;
      for (int k = from; k <= to; ++k) {
        if (along[std::size_t(k + half)] > along[std::size_t(best + half)]) best = k;
      }
      return best;
    };
    EXPECT_NEAR(peak(-half, -1), -8, 2) << set;
    EXPECT_NEAR(peak(1, half), 7.5, 2) << set;
  }
  EXPECT_GT(j["shape_distance"].get<double>(), 0.0);
}

TEST_F(Cli, RenderWritesAPng) {
  const fs::path rec = simulate("rec", 0.03, {"--cameras", "ev_a1"});
  const fs::path png = dir_ / "view.png";
  ok({"render", rec.string(), "--camera", "ev_a1", "--png", png.string()});
  const std::string bytes = slurp(png);
  ASSERT_GE(bytes.size(), 8u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  fails({"render", rec.string(), "--camera", "fi_a1_no_such", "--png", png.string()},
        "fi_a1_no_such");
}

}  // namespace
}  // namespace rallies::cli::test
