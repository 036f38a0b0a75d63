// rallies: event-camera ball-state estimation for robotic table tennis.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

#include "commands.hpp"
#include "rallies/core/error.hpp"

namespace {

/// The leading words of the command line name commands; returns an error message when one of
/// them is not a subcommand of the command before it ("" when they all are). CLI11 alone would
/// only say that a subcommand is required.
std::string unknownCommand(CLI::App& app, int argc, char** argv) {
  CLI::App* cmd = &app;
  std::string path = "rallies";
  for (int i = 1; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') return "";
    const auto subs = cmd->get_subcommands([](CLI::App*) { return true; });
    if (subs.empty()) return "";
    CLI::App* next = nullptr;
    std::string names;
    for (auto* s : subs) {
      if (s->check_name(word)) next = s;
      names += (names.empty() ? "" : ", ") + s->get_name();
    }
    if (next == nullptr) {
      return "'" + path + " " + word + "': no such command (" + path + " has: " + names + ")";
    }
    cmd = next;
    path += " " + word;
  }
  return "";
}

/// An empty argument, or one that reads as a number but not a finite one ("nan", "inf",
/// "1e999"): no option takes such a value, and range checks let NaN through. Returns an error
/// message naming the option the value belongs to ("" if none).
std::string badArgumentValue(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    // "--opt=value" carries its value after the '='.
    const std::size_t eq = !arg.empty() && arg[0] == '-' ? arg.find('=') : std::string::npos;
    const std::string value = eq == std::string::npos ? arg : arg.substr(eq + 1);
    // The option a value belongs to, for messages: "--opt=value", or the argument before it.
    std::string option;
    if (eq != std::string::npos) {
      option = arg.substr(0, eq);
    } else if (i > 1 && argv[i - 1][0] == '-' && std::strchr(argv[i - 1], '=') == nullptr) {
      option = argv[i - 1];
    }
    const std::string which =
        "argument " + std::to_string(i) + (option.empty() ? "" : ", the value of " + option);
    // An empty value ('' from a shell variable that was not set) would be taken as "not given"
    // by some options, as a path by others (the current folder): no option takes one.
    if (value.empty()) {
      return "an empty value (" + which + "): options take a value (--help lists the options)";
    }
    char* end = nullptr;
    errno = 0;
    const double v = std::strtod(value.c_str(), &end);
    if (end == value.c_str() || *end != '\0') continue;  // not a number
    if (std::isfinite(v)) continue;                      // (a tiny number rounds to 0: fine)
    return "'" + arg + "' (" + which +
           "): not a finite number; options take finite values (a file of that name: write ./" +
           value + ") (--help lists the options)";
  }
  return "";
}

/// In every command that prints either, JSON and markdown exclude each other (the parser says
/// so, exit 2), rather than one of them winning unsaid.
void excludeJsonAndMarkdown(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) {
    CLI::Option* json = sub->get_option_no_throw("--json");
    CLI::Option* md = sub->get_option_no_throw("--md");
    if (json != nullptr && md != nullptr) json->excludes(md);
    excludeJsonAndMarkdown(*sub);
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"rallies: simulate, label, detect and track table-tennis balls with event cameras"};
  app.set_version_flag("--version", std::string("rallies ") + RALLIES_VERSION);
  app.require_subcommand(1);
  app.fallthrough(false);
  rallies::cli::addRigCommand(app);
  rallies::cli::addPhysicsCommand(app);
  rallies::cli::addRallyCommand(app);
  rallies::cli::addConvertCommand(app);
  rallies::cli::addImportCommand(app);
  rallies::cli::addSimulateCommand(app);
  rallies::cli::addStatsCommand(app);
  rallies::cli::addRenderCommand(app);
  rallies::cli::addBenchCommand(app);
  rallies::cli::addEvalCommand(app);
  rallies::cli::addLabelCommand(app);
  rallies::cli::addTrackCommand(app);
  rallies::cli::addTrainCommands(app, argc, argv);
  rallies::cli::addDetectCommand(app);
  excludeJsonAndMarkdown(app);
  if (const std::string bad = unknownCommand(app, argc, argv); !bad.empty()) {
    std::fprintf(stderr, "error: %s\n", bad.c_str());
    return 2;  // a command-line mistake, as the parser's
  }
  if (const std::string bad = badArgumentValue(argc, argv); !bad.empty()) {
    std::fprintf(stderr, "error: %s\n", bad.c_str());
    return 2;
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
    // A mistake on the command line: one line like every other error, and exit status 2.
    std::fprintf(stderr, "error: %s (--help lists the options)\n", e.what());
    return 2;
  } catch (const rallies::cli::UsageError& e) {
    std::fprintf(stderr, "error: %s (--help lists the options)\n", e.what());
    return 2;
  } catch (const rallies::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
