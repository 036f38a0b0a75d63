// rallies eval baselines, rallies eval tune-baselines: the prior detectors against the CNN.
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include "commands.hpp"
#include "model_loading.hpp"
#include "output.hpp"
#include "progress.hpp"
#include "rallies/core/error.hpp"
#include "rallies/detect/baselines.hpp"
#include "rallies/eval/baselines_eval.hpp"
#include "rallies/eval/detector_eval.hpp"
#include "rallies/io/event_crops.hpp"

namespace rallies::cli {

namespace {

/// {mean, std}, or null where there is nothing to average.
nlohmann::json meanStdJson(const eval::MeanStd& v) {
  return rallies::cli::meanStdJson(v.mean, v.std, v.n);
}

/// A method's mean error and IoU, or "-" where it answered no label.
std::string errorText(const eval::MethodResult& m) {
  return meanPm(m.error_px.mean, m.error_px.std, m.error_px.n, 2);
}
std::string iouText(const eval::MethodResult& m) {
  return m.iou.n ? fmt::format("{:.2f}", m.iou.mean) : "-";
}

struct BaselinesArgs {
  std::string backend = "opencv";
  std::vector<std::string> recordings;
  std::string model;
  std::vector<std::string> methods;
  std::string real_crops;
  std::string real_crops_model;
  std::string config;
  int threads = 1;
  bool json = false;
  bool md = false;
  bool quiet = false;
};

// The estimators of an agreement table, in their order.
std::vector<std::string> agreementNames(const std::vector<eval::AnswerAgreement>& g) {
  std::vector<std::string> names;
  for (const auto& x : g) {
    for (const auto* n : {&x.a, &x.b})
      if (std::find(names.begin(), names.end(), *n) == names.end()) names.push_back(*n);
  }
  return names;
}

// The agreement as a symmetric matrix: one row per estimator, its name first, and last the
// mean of its distances to the others.
std::vector<std::vector<std::string>> agreementRows(const std::vector<eval::AnswerAgreement>& g) {
  const auto names = agreementNames(g);
  std::vector<std::vector<std::string>> rows;
  for (const auto& r : names) {
    std::vector<std::string> line{r};
    double sum = 0;
    int n = 0;
    for (const auto& c : names) {
      std::string cell = "-";
      for (const auto& x : g)
        if ((x.a == r && x.b == c) || (x.a == c && x.b == r)) {
          cell = fmt::format("{:.2f}", x.median_distance_px);
          sum += x.median_distance_px;
          ++n;
        }
      line.push_back(cell);
    }
    line.push_back(n ? fmt::format("{:.2f}", sum / n) : "-");
    rows.push_back(line);
  }
  return rows;
}

// How far the labels, the real-crop model (with --real-crops-model), the methods and the
// crops' centroids lie from each other on the real crops.
std::vector<eval::AnswerAgreement> realCropsAgreement(
    const BaselinesArgs& a, const std::vector<io::EventCrop>& crops,
    const std::vector<eval::RealCropsBaseline>& real, std::size_t* common) {
  std::vector<eval::CropAnswers> sets;
  eval::CropAnswers labels{"label", {}}, centroid{"centroid", {}};
  for (const auto& c : crops) {
    labels.centre_px.emplace_back(c.centre_px);
    centroid.centre_px.push_back(c.centroid());
  }
  sets.push_back(labels);
  if (!a.real_crops_model.empty()) {
    detect::Detector model = loadRealCropsModel(a.real_crops_model, a.backend, a.threads);
    const auto r = eval::evaluateRealCrops(model, crops);
    eval::CropAnswers m{"model", {}};
    for (const auto& p : r.per_crop)
      m.centre_px.push_back(p.answer.confidence > 0.0
                                ? std::optional<Vec2>(Vec2(p.answer.x_px, p.answer.y_px))
                                : std::nullopt);
    sets.push_back(m);
  }
  for (const auto& x : real) sets.push_back({x.method, x.answers_px});
  sets.push_back(centroid);
  return eval::answerAgreement(sets, common);
}

// --methods as given, each once, in the order given; a name that is no baseline is a mistake of
// the command line.
std::vector<std::string> chosenMethods(const std::vector<std::string>& given) {
  std::vector<std::string> out;
  const auto known = detect::baselineNames();
  for (const auto& m : given) {
    if (std::find(known.begin(), known.end(), m) == known.end())
      throw UsageError(
          fmt::format("--methods: unknown baseline '{}' (known: {})", m, fmt::join(known, ", ")));
    if (std::find(out.begin(), out.end(), m) == out.end()) out.push_back(m);
  }
  return out;
}

void runEvalBaselines(const BaselinesArgs& a) {
  const auto t_start = std::chrono::steady_clock::now();
  if (!a.real_crops_model.empty() && a.real_crops.empty())
    throw UsageError("eval baselines: --real-crops-model needs --real-crops DIR");
  if (a.recordings.empty() && a.real_crops.empty())
    throw UsageError("eval baselines: give recordings, --real-crops DIR, or both");
  if (!a.model.empty() && a.recordings.empty())
    throw UsageError("--model is the CNN on recordings; the real crops take --real-crops-model");
  const std::vector<std::string> methods = chosenMethods(a.methods);
  // The methods asked for that run on single crops (all of those when none is asked for).
  std::vector<std::string> crop_methods;
  const auto crop_capable = eval::cropBaselineNames();
  for (const auto& m : methods)
    if (std::find(crop_capable.begin(), crop_capable.end(), m) != crop_capable.end())
      crop_methods.push_back(m);
  if (!a.real_crops.empty() && !methods.empty() && crop_methods.empty()) {
    const std::string why = fmt::format(
        "none of --methods {} runs on single crops (median, particle and eros-hough do)",
        fmt::join(methods, " "));
    if (a.recordings.empty()) throw UsageError(why);
    std::cerr << "note: " << why << ": the real crops get no method rows\n";
  }
  std::optional<detect::Detector> cnn;
  if (!a.model.empty()) {
    cnn.emplace(loadModel(a.model, a.backend, a.threads));
    if (cnn->config().in_channels != 2)
      throw Error(a.model +
                  ": recordings need a 2-channel surface model (a real-crop model goes "
                  "with --real-crops-model)");
  }
  const bool with_recordings = !a.recordings.empty();
  const auto recs =
      with_recordings ? expandRecordings(a.recordings) : std::vector<std::filesystem::path>{};
  eval::BaselineEvalConfig cfg;
  if (!methods.empty()) cfg.methods = methods;
  if (!a.config.empty()) cfg.configs = detect::loadBaselineConfigs(a.config);
  eval::BaselineEvalResult res;
  if (with_recordings) {
    Progress bar("eval baselines", 1.0, !a.quiet && !a.json && !a.md);
    res =
        eval::evaluateBaselines(recs, cfg, cnn ? &*cnn : nullptr, [&](double f) { bar.update(f); });
    bar.finish();
    if (res.trajectories == 0)
      throw Error(fmt::format(
          "eval baselines: no ball trajectory of at least {} ms in the {} recording(s): nothing "
          "to evaluate (are they long enough?)",
          cfg.min_trajectory_us / 1000, recs.size()));
  }
  std::vector<eval::RealCropsBaseline> real;
  std::vector<eval::AnswerAgreement> agreement;
  std::size_t agreement_crops = 0;
  if (!a.real_crops.empty()) {
    const auto crops = io::readEventCrops(a.real_crops);
    if (methods.empty() || !crop_methods.empty())
      real = eval::baselinesOnRealCrops(crops, cfg.configs, 1, crop_methods);
    agreement = realCropsAgreement(a, crops, real, &agreement_crops);
  }
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  if (a.json) {
    nlohmann::json j{{"recordings", recs.size()},
                     {"config", a.config.empty() ? "defaults" : a.config},
                     {"trajectories", res.trajectories},
                     {"labels", res.labels},
                     {"wall_s", wall_s}};
    for (const auto& m : res.methods) {
      const bool is_cnn = m.method == "cnn";
      j["methods"].push_back(
          {{"method", m.method},
           {"trajectories", m.trajectories},
           {"initialised", m.initialised},
           {"detection_rate", m.detection_rate},
           {"labels", m.labels},
           {"answered", m.answered},
           {"missed", m.labels - m.answered},
           {"error_px", meanStdJson(m.error_px)},
           {"iou", meanStdJson(m.iou)},
           // A method that never started has no rate; the tuning objective is the baselines'.
           {"update_rate_hz", jsonIf(is_cnn || m.initialised > 0, m.update_rate_hz)},
           {"capped_error_px", jsonIf(!is_cnn, m.capped_error_px)}});
    }
    const auto bias = [](const eval::LabelBias& x) {
      return nlohmann::json{{"median_offset_px", {x.median_offset_px.x(), x.median_offset_px.y()}},
                            {"median_along_px", x.median_along_px},
                            {"median_across_px", x.median_across_px}};
    };
    for (const auto& r : real) {
      nlohmann::json dirs = nlohmann::json::array();
      for (const auto& g : r.by_direction)
        dirs.push_back({{"direction", g.direction},
                        {"recordings", g.recordings},
                        {"crops", g.crops},
                        {"median_error_px", g.median_error_px},
                        {"bias", bias(g.bias)}});
      j["real_crops"].push_back({{"method", r.method},
                                 {"crops", r.crops},
                                 {"answered", r.answered},
                                 {"median_error_px", r.median_error_px},
                                 {"mean_error_px", r.mean_error_px},
                                 {"bias", bias(r.bias)},
                                 {"by_direction", dirs}});
    }
    for (const auto& g : agreement)
      j["real_crops_agreement"].push_back(
          {{"a", g.a}, {"b", g.b}, {"median_distance_px", g.median_distance_px}});
    if (!agreement.empty()) j["real_crops_agreement_crops"] = agreement_crops;
    emitJson(j);
    return;
  }
  const std::map<std::string, std::string> paper{
      {"median", "3.13 +- 2.84 | n/a | 36.0 % | 13750"},
      {"particle", "3.10 +- 2.78 | 0.63 | 36.0 % | 3493"},
      {"eros-hough", "3.03 +- 2.54 | 0.64 | 36.0 % | 4136"},
      {"alberico", "4.31 +- 4.22 | 0.75 | 98.2 % | 200"},
      {"cnn", "0.75 +- 2.95 | 0.80 | 96.8 % | 400 (3 cameras, GPU)"}};
  if (a.md) {
    if (with_recordings)
      std::cout
          << fmt::format("{} trajectories ({} labels) in {} recording{}\n\n", res.trajectories,
                         res.labels, recs.size(), recs.size() == 1 ? "" : "s")
          << "| method | error (px) | IoU | detection rate | update rate (Hz, one thread) | "
             "paper: error | IoU | detection | rate |\n|---|---|---|---|---|---|---|---|---|\n";
    for (const auto& m : res.methods) {
      const auto it = paper.find(m.method);
      std::cout << fmt::format("| {} | {} | {} | {:.1f} % ({}/{}) | {:.0f} | {} |\n", m.method,
                               errorText(m), iouText(m), 100 * m.detection_rate,
                               m.method == "cnn" ? m.answered : m.initialised,
                               m.method == "cnn" ? m.labels : m.trajectories, m.update_rate_hz,
                               it == paper.end() ? "- | - | - | -" : it->second);
    }
    if (!real.empty()) {
      std::cout
          << "\n| method on the real crops | median error (px) | mean error (px) | answered | "
             "median offset x, y (px) | along, across the motion (px) |\n"
             "|---|---|---|---|---|---|\n";
      for (const auto& r : real)
        std::cout << fmt::format(
            "| {} | {:.2f} | {:.2f} | {:.1f} % | {:+.2f}, {:+.2f} | {:+.2f}, {:+.2f} |\n", r.method,
            r.median_error_px, r.mean_error_px,
            r.crops ? 100.0 * double(r.answered) / double(r.crops) : 0.0,
            r.bias.median_offset_px.x(), r.bias.median_offset_px.y(), r.bias.median_along_px,
            r.bias.median_across_px);
      std::cout << "\nBy the image direction of the recording's motion (medians over recordings, "
                   "as `rallies eval real-crops --by-recording` gives them for a model):\n\n"
                   "| method | direction of motion | recordings | crops | median error (px) | "
                   "along, across the motion (px) |\n|---|---|---|---|---|---|\n";
      for (const auto& r : real)
        for (const auto& g : r.by_direction)
          std::cout << fmt::format("| {} | {} | {} | {} | {:.2f} | {:+.2f}, {:+.2f} |\n", r.method,
                                   g.direction, g.recordings, g.crops, g.median_error_px,
                                   g.bias.median_along_px, g.bias.median_across_px);
      const auto names = agreementNames(agreement);
      std::string sep;
      for (std::size_t k = 0; k < names.size(); ++k) sep += "---|";
      std::cout << fmt::format(
          "\nMedian distance between the answers (px), over the {} crops that every one "
          "answered:\n\n| | {} | mean to the others |\n|---|{}---|\n",
          agreement_crops, fmt::join(names, " | "), sep);
      for (const auto& line : agreementRows(agreement))
        std::cout << "| " << fmt::format("{}", fmt::join(line, " | ")) << " |\n";
    }
    return;
  }
  if (with_recordings) {
    std::cout << fmt::format("{} trajectories, {} labels, {:.0f} s of evaluation\n",
                             res.trajectories, res.labels, res.wall_s);
    Table t(
        {"method", "error (px)", "IoU", "detection rate", "labels answered", "update rate (Hz)"});
    for (const auto& m : res.methods)
      t.row(
          {m.method, errorText(m), iouText(m), fmt::format("{:.1f} %", 100 * m.detection_rate),
           m.labels ? fmt::format("{} of {}", m.answered, m.labels) : "-",
           m.method == "cnn" || m.initialised > 0 ? fmt::format("{:.0f}", m.update_rate_hz) : "-"});
    std::cout << t.str();
  }
  if (!real.empty()) {
    Table r({"real crops", "median error (px)", "mean error (px)", "answered",
             "median offset x, y (px)", "along, across (px)"});
    for (const auto& x : real)
      r.row({x.method, fmt::format("{:.2f}", x.median_error_px),
             fmt::format("{:.2f}", x.mean_error_px), std::to_string(x.answered),
             fmt::format("{:+.2f}, {:+.2f}", x.bias.median_offset_px.x(),
                         x.bias.median_offset_px.y()),
             fmt::format("{:+.2f}, {:+.2f}", x.bias.median_along_px, x.bias.median_across_px)});
    std::cout << "\n" << r.str();
    Table d({"real crops", "direction of motion", "recordings", "crops", "median error (px)",
             "along, across (px)"});
    for (const auto& x : real)
      for (const auto& g : x.by_direction)
        d.row({x.method, g.direction, std::to_string(g.recordings), std::to_string(g.crops),
               fmt::format("{:.2f}", g.median_error_px),
               fmt::format("{:+.2f}, {:+.2f}", g.bias.median_along_px, g.bias.median_across_px)});
    std::cout << "\nby the image direction of the recordings' motion (medians over recordings)\n"
              << d.str();
    std::vector<std::string> head{""};
    for (const auto& n : agreementNames(agreement)) head.push_back(n);
    head.push_back("mean to the others");
    Table g(head);
    for (const auto& line : agreementRows(agreement)) g.row(line);
    std::cout << fmt::format(
                     "\nmedian distance between the answers (px), over the {} crops that every "
                     "one answered\n",
                     agreement_crops)
              << g.str();
  }
}

struct TuneBaselinesArgs {
  std::vector<std::string> recordings;
  std::string out;
  std::vector<std::string> methods;
  double miss_penalty_px = 20.0;
  int passes = 1;
  bool json = false;
  bool quiet = false;
  bool overwrite = false;
};

void runTuneBaselines(const TuneBaselinesArgs& a) {
  prepareOutputFile(a.out, "--out");  // the tuning takes minutes: not lost on a mistyped name
  // A config of someone's (the shipped configs/baselines.yaml among them) is replaced only when
  // asked, before the minutes of work.
  if (std::filesystem::exists(a.out) && !a.overwrite)
    throw Error("--out '" + a.out + "' exists: give a new name, or --overwrite to replace it");
  const auto recs = expandRecordings(a.recordings);
  eval::TuningConfig tc;
  tc.miss_penalty_px = a.miss_penalty_px;
  tc.passes = a.passes;
  if (const auto methods = chosenMethods(a.methods); !methods.empty()) {
    std::erase_if(tc.grid, [&](const eval::TuningParameter& p) {
      return std::find(methods.begin(), methods.end(), p.method) == methods.end();
    });
  }
  Progress bar("eval tune-baselines", 1.0, !a.quiet && !a.json);
  const auto res =
      eval::tuneBaselines(recs, eval::BaselineEvalConfig{}, tc, [&](double f) { bar.update(f); });
  bar.finish();
  std::ofstream out(a.out);
  if (!out) throw Error(a.out + ": cannot write");
  // The whole command line, so that the file says how to make it again.
  std::string data;
  for (const auto& r : a.recordings) data += " " + r;
  if (!a.methods.empty()) data += fmt::format(" --methods {}", fmt::join(a.methods, " "));
  if (a.miss_penalty_px != TuneBaselinesArgs{}.miss_penalty_px)
    data += fmt::format(" --miss-penalty {:g}", a.miss_penalty_px);
  if (a.passes != TuneBaselinesArgs{}.passes) data += fmt::format(" --passes {}", a.passes);
  out << "# Parameters of the classical baselines (docs/baselines.md), tuned by\n"
      << "#   rallies eval tune-baselines" << data << " --out " << a.out << "\n"
      << fmt::format(
             "# ({} recording{}, miss penalty {:g} px, {} pass(es), {:.0f} s). Objective "
             "(px) per method, start -> tuned:",
             recs.size(), recs.size() == 1 ? "" : "s", a.miss_penalty_px, a.passes, res.wall_s);
  for (const auto& [m, j] : res.objective_px)
    out << fmt::format(" {} {:.2f} -> {:.2f};", m, j.first, j.second);
  out << "\n" << detect::toYaml(res.configs);
  if (!out) throw Error(a.out + ": write failed");
  if (a.json) {
    nlohmann::json j{{"recordings", recs.size()}, {"out", a.out}, {"wall_s", res.wall_s}};
    for (const auto& t : res.trials)
      j["trials"].push_back({{"method", t.method},
                             {"parameter", t.name},
                             {"value", jsonIf(t.name != "(start)", t.value)},
                             {"objective_px", t.objective_px},
                             {"detection_rate", t.detection_rate},
                             {"error_px", t.error_px}});
    for (const auto& [m, v] : res.objective_px)
      j["objective_px"][m] = {{"start", v.first}, {"tuned", v.second}};
    emitJson(j);
    return;
  }
  Table t({"method", "parameter", "value", "objective (px)", "detection rate", "error (px)"});
  for (const auto& x : res.trials)
    t.row({x.method, x.name, x.name == "(start)" ? "-" : fmt::format("{:g}", x.value),
           fmt::format("{:.2f}", x.objective_px), fmt::format("{:.1f} %", 100 * x.detection_rate),
           fmt::format("{:.2f}", x.error_px)});
  std::cout << t.str() << fmt::format("\nwrote {} ({:.0f} s)\n", a.out, res.wall_s);
}

}  // namespace

void addEvalBaselinesCommands(CLI::App& eval) {
  auto b = std::make_shared<BaselinesArgs>();
  auto* bc = eval.add_subcommand(
      "baselines", "Prior event-based detectors against the CNN, the paper's protocol (Table IV)");
  bc->add_option("recordings", b->recordings,
                 "Recordings or data-set folders (may be left out with --real-crops)");
  bc->add_option("--model", b->model, "Also the CNN (a 2-channel surface model)");
  bc->add_option("--methods", b->methods,
                 "Only these methods (median, particle, eros-hough, alberico)");
  bc->add_option("--real-crops", b->real_crops, "Also the crop-capable methods on the real crops")
      ->check(CLI::ExistingDirectory);
  bc->add_option("--real-crops-model", b->real_crops_model,
                 "With --real-crops: also this real-crop model (rallies train --sim-crops) in the "
                 "table of how far the answers lie from each other");
  bc->add_option("--config", b->config,
                 "The methods' parameters (YAML, e.g. configs/baselines.yaml; default: the "
                 "documented defaults)")
      ->check(CLI::ExistingFile);
  addThreadsOption(bc, b->threads, "Inference threads for the CNN");
  addBackendOption(bc, b->backend);
  bc->add_flag("--json", b->json, "Print JSON");
  bc->add_flag("--md", b->md, "Print the markdown table of docs/results.md");
  bc->add_flag("--quiet", b->quiet, "No progress bar");
  bc->callback([b, bc] {
    // --threads and --backend are the CNN's: without a model they would do nothing.
    for (const char* opt : {"--threads", "--backend"})
      if (bc->count(opt) > 0 && b->model.empty() && b->real_crops_model.empty())
        throw UsageError(std::string(opt) +
                         " is for the CNN: give --model (recordings) or --real-crops-model");
    requireDistinct(b->methods, "--methods");
    runEvalBaselines(*b);
  });

  auto tb = std::make_shared<TuneBaselinesArgs>();
  auto* tbc = eval.add_subcommand(
      "tune-baselines",
      "Tune the classical methods' unpublished parameters on a training split (coordinate "
      "descent over docs/baselines.md's grid) and write them as YAML");
  tbc->add_option("recordings", tb->recordings, "Training recordings or data-set folders")
      ->required();
  tbc->add_option("--out", tb->out, "Write the tuned parameters here (YAML)")->required();
  tbc->add_option("--methods", tb->methods,
                  "Only these methods (median, particle, eros-hough, alberico)");
  tbc->add_option("--miss-penalty", tb->miss_penalty_px,
                  "Error counted for an unanswered label (px), and the cap of an answer's "
                  "error (a far-off answer costs no more than none)")
      ->check(CLI::Range(0.5, 10000.0))
      ->capture_default_str();
  tbc->add_option("--passes", tb->passes, "Coordinate-descent rounds")
      ->check(CLI::Range(1, 10))
      ->capture_default_str();
  tbc->add_flag("--json", tb->json, "Print JSON");
  tbc->add_flag("--quiet", tb->quiet, "No progress bar");
  tbc->add_flag("--overwrite", tb->overwrite, "Replace an existing --out file");
  tbc->callback([tb] {
    requireDistinct(tb->methods, "--methods");
    runTuneBaselines(*tb);
  });
}

}  // namespace rallies::cli
