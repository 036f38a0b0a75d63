#pragma once
// Subcommands of the `rallies` CLI. Each add*Command registers its subcommand and options on the
// app and sets its callback; errors are thrown as rallies::Error and reported by main.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "rallies/core/error.hpp"
#include "rallies/core/event.hpp"

namespace rallies::cli {

/// A mistake on the command line found after parsing (options that exclude each other, a value
/// the parser's checks cannot judge): exit status 2, as the parser's own errors, where bad files
/// and configs give 1.
class UsageError : public Error {
 public:
  using Error::Error;
};

/// A file name ending in .png (checked when the command line is read, before any work).
inline const CLI::Validator& pngName() {
  static const CLI::Validator v(
      [](std::string& text) -> std::string {
        std::string ext = text.size() >= 4 ? text.substr(text.size() - 4) : "";
        for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
        return ext == ".png" ? "" : "the name must end in .png, got '" + text + "'";
      },
      "PNG");
  return v;
}

/// A whole number >= 0 written in decimal digits that fits 64 bits (seeds, indices): CLI11 would
/// read "-1" into an unsigned option as its largest value, saturate a larger number at it, and
/// read a leading zero as octal.
inline const CLI::Validator& wholeNumber() {
  static const CLI::Validator v(
      [](std::string& text) -> std::string {
        if (text.empty() || text.find_first_not_of("0123456789") != std::string::npos)
          return "expected a whole number >= 0, got '" + text + "'";
        // CLI11 would saturate a larger one at the largest: the run would not be the one asked.
        const std::string largest = "18446744073709551615";  // 2^64 - 1
        const std::string digits = text.substr(std::min(text.find_first_not_of('0'), text.size()));
        if (digits.size() > largest.size() || (digits.size() == largest.size() && digits > largest))
          return "'" + text + "' is larger than the largest allowed, " + largest;
        // Leading zeros go (CLI11 would read "010" as octal 8 and refuse "09").
        text = digits.empty() ? "0" : digits;
        return "";
      },
      "UINT");
  return v;
}

/// A seed or an index: a whole number (wholeNumber, which also drops leading zeros) with its
/// default shown.
template <typename T>
CLI::Option* addWholeNumberOption(CLI::App* command, const std::string& name, T& value,
                                  const std::string& help) {
  return command->add_option(name, value, help)->transform(wholeNumber())->capture_default_str();
}

/// A number >= 0 (or > 0 with `strict`), with a message that says so (CLI11's own names its
/// range's upper end, the largest double, in 300 digits).
inline CLI::Validator nonNegative(bool strict = false) {
  return CLI::Validator(
      [strict](std::string& text) -> std::string {
        try {
          std::size_t used = 0;
          const double v = std::stod(text, &used);
          if (used == text.size() && (strict ? v > 0 : v >= 0)) return "";
        } catch (const std::exception&) {
        }
        return std::string("expected a number ") + (strict ? "> 0" : ">= 0") + ", got '" + text +
               "'";
      },
      strict ? "POSITIVE" : "NONNEGATIVE");
}

void addRigCommand(CLI::App& app);
void addPhysicsCommand(CLI::App& app);
void addRallyCommand(CLI::App& app);
void addConvertCommand(CLI::App& app);
void addImportCommand(CLI::App& app);  ///< rallies import: a recording from real cameras' files
void addSimulateCommand(CLI::App& app);
void addStatsCommand(CLI::App& app);
void addRenderCommand(CLI::App& app);
void addBenchCommand(CLI::App& app);
void addEvalCommand(CLI::App& app);
void addLabelCommand(CLI::App& app);
void addTrackCommand(CLI::App& app);          ///< rallies track
void addEvalTrackingCommand(CLI::App& eval);  ///< under `rallies eval`
/// train, model average; the training report records the command line.
void addTrainCommands(CLI::App& app, int argc, const char* const* argv);
void addDetectCommand(CLI::App& app);           ///< rallies detect
void addEvalDetectorCommands(CLI::App& eval);   ///< eval detector, eval detector-tracking
void addEvalBaselinesCommands(CLI::App& eval);  ///< eval baselines, eval tune-baselines
void addEvalRealCropsCommand(CLI::App& eval);   ///< eval real-crops
void addBenchDetectCommand(CLI::App& bench);    ///< bench detect

/// `--evt21-byte-order normal|legacy` for commands that read event files (cmd_convert.cpp), and
/// its value as io::ReadOptions::evt21_legacy (none when not given: the header's, or the data's).
void addEvt21ByteOrderOption(CLI::App* cmd, std::string& value);
std::optional<bool> evt21ByteOrder(const std::string& value);
/// UsageError when `--evt21-byte-order` was given (`value` not empty) and none of `files` is an
/// EVT 2.1 file: the option would be ignored.
void checkEvt21ByteOrderApplies(const std::string& value,
                                const std::vector<std::filesystem::path>& files);
/// A `--geometry WxH` value (cmd_convert.cpp): none when empty; UsageError when not WxH.
std::optional<SensorGeometry> geometryOption(const std::string& value);

}  // namespace rallies::cli
