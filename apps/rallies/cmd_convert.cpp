// `rallies convert`: event files from one format to another (RAW EVT 2.0/2.1/3.0, DAT, HDF5 in;
// EVT 3.0, 2.0 or 2.1 RAW, HDF5 out), streamed chunk by chunk, with a summary of what was read.
#include <cstdio>
#include <memory>
#include <string>

#include <fmt/format.h>

#include "commands.hpp"
#include "output.hpp"
#include "rallies/core/error.hpp"
#include "rallies/io/event_file.hpp"

namespace rallies::cli {
namespace {

struct ConvertOptions {
  std::string input;
  std::string output;
  std::string format;
  std::string geometry;
  std::string evt21_byte_order;  // "", normal or legacy
  bool skip_invalid = false;
  bool overwrite = false;
  bool json = false;
};

// What the reader counts in DecodeStats::words: RAW words, DAT records, HDF5 rows.
const char* wordsName(io::EventFormat format) {
  switch (format) {
    case io::EventFormat::Dat:
      return "records read";
    case io::EventFormat::Hdf5:
      return "rows read";
    default:
      return "words read";
  }
}

io::EventFormat outputFormat(const ConvertOptions& o) {
  // The extension names the kind of file (RAW or HDF5) for every later reader.
  const io::EventFormat by_extension = io::writerFormatFor(o.output);
  if (o.format.empty()) return by_extension;
  io::EventFormat f{};
  if (o.format == "evt3") {
    f = io::EventFormat::Evt3;
  } else if (o.format == "evt2") {
    f = io::EventFormat::Evt2;
  } else if (o.format == "evt21" || o.format == "evt21-legacy") {
    f = io::EventFormat::Evt21;
  } else if (o.format == "hdf5") {
    f = io::EventFormat::Hdf5;
  } else {
    throw UsageError("--format: expected evt3, evt2, evt21, evt21-legacy or hdf5, got '" +
                     o.format + "'");
  }
  // A name whose extension says the other kind of file (RAW or HDF5) would mislead every later
  // reader. Every EVT version is a .raw file.
  if ((by_extension == io::EventFormat::Hdf5) != (f == io::EventFormat::Hdf5))
    throw UsageError("--format " + o.format + " but the output is named '" + o.output +
                     "', the other format's extension");
  return f;
}

std::string timeRange(const io::ConvertSummary& s) {
  if (!s.t_first_us) return "empty";
  return fmt::format("{} .. {} us ({:.6f} s)", *s.t_first_us, *s.t_last_us,
                     1e-6 * double(*s.t_last_us - *s.t_first_us));
}

void printText(const ConvertOptions& o, const io::ConvertSummary& s) {
  const auto& st = s.stats;
  std::string text =
      fmt::format("converted {} ({}, {}x{}) -> {} ({})\n", o.input, io::formatName(s.input.format),
                  s.input.geometry.width_px, s.input.geometry.height_px, o.output,
                  io::formatName(s.output_format));
  const auto line = [&](const char* key, const std::string& value) {
    text += fmt::format("  {:<19}{}\n", key, value);
  };
  line("events", std::to_string(st.events));
  line("triggers", std::to_string(st.triggers));
  line("time range", timeRange(s));
  line(wordsName(s.input.format), std::to_string(st.words));
  if (s.input.format != io::EventFormat::Dat && s.input.format != io::EventFormat::Hdf5)
    line("ignored words", fmt::format("{} (OTHERS, CONTINUED, IMU)", st.ignored_words));
  line("before first time", fmt::format("{} (dropped: no valid time yet)", st.before_first_time));
  line("skipped", fmt::format("{} invalid words, {} invalid events, {} truncated bytes",
                              st.invalid_words, st.invalid_events, st.truncated_bytes));
  if (st.damaged_jumps > 0)
    line("damaged times", fmt::format("{} (jumps ahead undone: the time went on from before them)",
                                      st.damaged_jumps));
  if (!st.first_issue.empty()) line("first problem", st.first_issue);
  if (s.input.format == io::EventFormat::Evt21)
    line("byte order", fmt::format("{}{}", s.input.legacy_byte_order ? "legacy" : "normal",
                                   s.input.byte_order_from_data ? " (read from the data)" : ""));
  std::fwrite(text.data(), 1, text.size(), stdout);
}

nlohmann::json toJson(const ConvertOptions& o, const io::ConvertSummary& s) {
  const auto& st = s.stats;
  nlohmann::json j = {
      {"input",
       {{"path", o.input},
        {"format", io::formatName(s.input.format)},
        {"geometry", {s.input.geometry.width_px, s.input.geometry.height_px}}}},
      {"output", {{"path", o.output}, {"format", io::formatName(s.output_format)}}},
      {"events", st.events},
      {"triggers", st.triggers},
      {"t_first_us", nullptr},
      {"t_last_us", nullptr},
      {"words", st.words},
      {"ignored_words", st.ignored_words},
      {"before_first_time", st.before_first_time},
      {"skipped",
       {{"invalid_words", st.invalid_words},
        {"invalid_events", st.invalid_events},
        {"truncated_bytes", st.truncated_bytes},
        {"damaged_jumps", st.damaged_jumps},
        {"total", st.skipped()}}},
      {"first_problem", st.first_issue},
  };
  if (s.input.format == io::EventFormat::Evt21) {
    j["input"]["byte_order"] = s.input.legacy_byte_order ? "legacy" : "normal";
    j["input"]["byte_order_from_data"] = s.input.byte_order_from_data;
  }
  if (s.t_first_us) {
    j["t_first_us"] = *s.t_first_us;
    j["t_last_us"] = *s.t_last_us;
  }
  return j;
}

void runConvert(const ConvertOptions& o) {
  prepareOutputFile(o.output, "OUT");
  // Before any work: nothing of someone's is replaced without being asked, and every option
  // given applies.
  if (std::filesystem::exists(o.output) && !std::filesystem::is_directory(o.output) && !o.overwrite)
    throw Error("'" + o.output + "' exists: give a new name, or --overwrite to replace it");
  checkEvt21ByteOrderApplies(o.evt21_byte_order, {o.input});
  io::ReadOptions ro;
  ro.skip_invalid = o.skip_invalid;
  ro.evt21_legacy = evt21ByteOrder(o.evt21_byte_order);
  if (const auto g = geometryOption(o.geometry)) ro.geometry = *g;
  const io::ConvertSummary s =
      io::convertEventFile(o.input, o.output, outputFormat(o), ro, o.format == "evt21-legacy");
  // Skipping is for a few damaged words: skipping more than was kept (or everything before a
  // time that never came) reads like a file of another format, or no event file at all.
  const auto& st = s.stats;
  if (st.skipped() + st.before_first_time > st.events + st.triggers)
    std::cerr << fmt::format(
        "warning: {} words, events or bytes were skipped or dropped before a valid time, more "
        "than the {} events and triggers kept: is {} in the format its header says ({})?\n",
        st.skipped() + st.before_first_time, st.events + st.triggers, o.input,
        io::formatName(s.input.format));
  if (o.json) {
    emitJson(toJson(o, s));
  } else {
    printText(o, s);
  }
}

}  // namespace

void addEvt21ByteOrderOption(CLI::App* cmd, std::string& value) {
  cmd->add_option("--evt21-byte-order", value,
                  "EVT 2.1 input: normal, or legacy (the two 32-bit halves of each word swapped, "
                  "as IMX636 cameras write them); default: the header's 'endianness', else the "
                  "order the data show")
      ->check(CLI::IsMember({"normal", "legacy"}));
}

std::optional<SensorGeometry> geometryOption(const std::string& value) {
  if (value.empty()) return std::nullopt;
  const SensorGeometry g = io::parseGeometry(value);
  if (!g.valid()) throw UsageError("--geometry: expected WxH, e.g. 1280x720, got '" + value + "'");
  return g;
}

std::optional<bool> evt21ByteOrder(const std::string& value) {
  if (value.empty()) return std::nullopt;
  return value == "legacy";
}

void checkEvt21ByteOrderApplies(const std::string& value,
                                const std::vector<std::filesystem::path>& files) {
  if (value.empty() || files.empty()) return;
  std::string formats;
  for (const auto& f : files) {
    if (!std::filesystem::is_regular_file(f)) return;  // the command's own check names it
    const io::EventFormat format = io::detectEventFormat(f);
    if (format == io::EventFormat::Evt21) return;
    formats +=
        fmt::format("{}{} is {}", formats.empty() ? "" : ", ", f.string(), io::formatName(format));
  }
  throw UsageError("--evt21-byte-order is for EVT 2.1 input, and " + formats);
}

void addConvertCommand(CLI::App& app) {
  auto opt = std::make_shared<ConvertOptions>();
  CLI::App* cmd = app.add_subcommand(
      "convert",
      "Convert an event file: reads RAW (EVT 2.0, 2.1, 3.0), DAT and HDF5; writes RAW (EVT 3.0, "
      "2.0, 2.1) or HDF5 (Prophesee's layout, deflate). Times are kept absolute.");
  cmd->add_option("IN", opt->input, "input event file (.raw, .dat, .hdf5, .h5)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("OUT", opt->output, "output file (.raw for EVT 3.0, .hdf5/.h5 for HDF5)")
      ->required();
  cmd->add_option("--format", opt->format,
                  "output format: evt3, evt2, evt21, evt21-legacy (EVT 2.1 with the IMX636's "
                  "swapped halves) or hdf5 (default: from the output extension, .raw EVT 3.0)");
  cmd->add_flag("--skip-invalid", opt->skip_invalid,
                "skip and count invalid words and events instead of failing (RAW, DAT; a "
                "damaged HDF5 chunk still stops the conversion)");
  cmd->add_option("--geometry", opt->geometry,
                  "sensor size WxH for input files whose header does not give it");
  addEvt21ByteOrderOption(cmd, opt->evt21_byte_order);
  cmd->add_flag("--overwrite", opt->overwrite, "replace OUT if it exists (default: refuse)");
  cmd->add_flag("--json", opt->json, "print the summary as JSON");
  cmd->callback([opt] { runConvert(*opt); });
}

}  // namespace rallies::cli
