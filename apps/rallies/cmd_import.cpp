// rallies import: a recording folder from real cameras' files and their rig (sim::importRecording),
// so that label, detect, train, track, stats and render read it as they read a simulated one.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/sim/import.hpp"

namespace rallies::cli {
namespace {

struct ImportArgs {
  std::string rig, out, lab = "own", evt21_byte_order;
  std::vector<std::string> events, frames;
  bool symlink = false, json = false, quiet = false;
};

std::vector<std::pair<std::string, std::filesystem::path>> cameraFiles(
    const std::vector<std::string>& args, const char* option) {
  std::vector<std::pair<std::string, std::filesystem::path>> out;
  for (const std::string& a : args) {
    const auto eq = a.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == a.size())
      throw Error(fmt::format("{} {}: expected CAMERA=FILE", option, a));
    out.emplace_back(a.substr(0, eq), a.substr(eq + 1));
  }
  return out;
}

nlohmann::json fileJson(const sim::ImportedFile& f, const char* count_key) {
  return {{"camera", f.camera},      {"source", f.source.string()}, {"file", f.file},
          {count_key, f.count},      {"first_us", f.first_us},      {"last_us", f.last_us},
          {"converted", f.converted}};
}

void runImport(const ImportArgs& a) {
  sim::ImportConfig cfg;
  cfg.rig_file = a.rig;
  cfg.lab = a.lab;
  cfg.event_files = cameraFiles(a.events, "--events");
  cfg.frame_files = cameraFiles(a.frames, "--frames");
  cfg.symlink = a.symlink;
  cfg.evt21_legacy = evt21ByteOrder(a.evt21_byte_order);
  cfg.version = RALLIES_VERSION;
  const auto progress = [&](const sim::ImportedFile& f) {
    if (!a.quiet)
      std::cerr << fmt::format("import: {}: {} read, {} {} over {:.3f} s{}\n", f.camera,
                               f.source.string(), f.count,
                               f.file.rfind("events/", 0) == 0 ? "events" : "frames",
                               double(f.last_us - f.first_us) * 1e-6,
                               f.converted ? " (no sensor size in its header: to be converted "
                                             "to EVT 3.0 with the rig's)"
                                           : "");
  };
  const sim::ImportSummary s = sim::importRecording(cfg, a.out, progress);
  if (a.json) {
    nlohmann::json j = {{"recording", a.out},
                        {"lab", a.lab},
                        {"start_us", s.start_us},
                        {"end_us", s.end_us},
                        {"event_cameras", nlohmann::json::array()},
                        {"frame_cameras", nlohmann::json::array()}};
    for (const auto& f : s.event_files) j["event_cameras"].push_back(fileJson(f, "events"));
    for (const auto& f : s.frame_files) j["frame_cameras"].push_back(fileJson(f, "frames"));
    emitJson(j);
    return;
  }
  Table t({"camera", "kind", "file", "events / frames", "first (us)", "last (us)", "converted"});
  for (const auto* files : {&s.event_files, &s.frame_files})
    for (const auto& f : *files)
      t.row({f.camera, files == &s.event_files ? "event" : "frame", f.file, std::to_string(f.count),
             std::to_string(f.first_us), std::to_string(f.last_us),
             f.converted ? "to EVT 3.0" : "-"});
  std::cout << fmt::format("recording {} (lab {}): {:.3f} s from t = {} us, {} files {}\n", a.out,
                           a.lab, double(s.end_us - s.start_us) * 1e-6, s.start_us,
                           s.event_files.size() + s.frame_files.size(),
                           a.symlink ? "linked" : "copied")
            << t.str();
}

}  // namespace

void addImportCommand(CLI::App& app) {
  auto a = std::make_shared<ImportArgs>();
  auto* cmd = app.add_subcommand(
      "import",
      "Make a recording folder from real cameras' event and frame files and their rig, for label, "
      "detect, train, track, stats and render");
  cmd->add_option("--rig", a->rig, "Rig file the cameras were calibrated in (formats.md)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--events", a->events,
                  "CAMERA=FILE for each event camera (RAW EVT 2.0/2.1/3.0, DAT, HDF5)")
      ->required();
  cmd->add_option("--frames", a->frames,
                  "CAMERA=FILE for each frame camera (frame HDF5 files, formats.md)");
  cmd->add_option("--out", a->out, "Recording folder to write (new, or empty)")->required();
  cmd->add_option("--lab", a->lab, "The recording's lab name (letters, digits, '_', '-')")
      ->capture_default_str();
  cmd->add_flag("--symlink", a->symlink,
                "Link to the files (absolute paths) instead of copying them");
  addEvt21ByteOrderOption(cmd, a->evt21_byte_order);
  cmd->add_flag("--json", a->json, "Print the summary as JSON");
  cmd->add_flag("--quiet", a->quiet, "No progress output");
  cmd->callback([a] { runImport(*a); });
}

}  // namespace rallies::cli
