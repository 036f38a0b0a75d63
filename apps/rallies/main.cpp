// rallies: event-camera ball-state estimation for robotic table tennis.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <utility>

#include "commands.hpp"
#include "rallies/core/error.hpp"

namespace {

/// The command the leading words of the command line name (the app itself if none), and the
/// index of the first argument after them.
std::pair<CLI::App*, int> commandOf(CLI::App& app, int argc, char** argv) {
  CLI::App* cmd = &app;
  int i = 1;
  for (; i < argc; ++i) {
    const std::string word = argv[i];
    if (word.empty() || word[0] == '-') break;
    CLI::App* next = nullptr;
    for (auto* s : cmd->get_subcommands([](CLI::App*) { return true; }))
      if (s->check_name(word)) next = s;
    if (next == nullptr) break;
    cmd = next;
  }
  return {cmd, i};
}

/// The leading words of the command line name commands; returns an error message when one of
/// them is not a subcommand of the command before it ("" when they all are). CLI11 alone would
/// only say that a subcommand is required.
std::string unknownCommand(CLI::App& app, int argc, char** argv) {
  const auto [cmd, i] = commandOf(app, argc, argv);
  if (i >= argc || argv[i][0] == '\0' || argv[i][0] == '-') return "";
  const auto subs = cmd->get_subcommands([](CLI::App*) { return true; });
  if (subs.empty()) return "";  // a command's positional argument
  std::string path = "rallies", names;
  for (int k = 1; k < i; ++k) path += std::string(" ") + argv[k];
  for (auto* s : subs) names += (names.empty() ? "" : ", ") + s->get_name();
  return "'" + path + " " + argv[i] + "': no such command (" + path + " has: " + names + ")";
}

/// The option `name` ("--name") of `cmd` or of a command above it (nullptr if none).
const CLI::Option* optionOf(CLI::App* cmd, const std::string& name) {
  for (; cmd != nullptr; cmd = cmd->get_parent())
    if (const CLI::Option* o = cmd->get_option_no_throw(name)) return o;
  return nullptr;
}

/// Whether the option takes numbers.
bool takesNumbers(const CLI::Option* o) {
  if (o == nullptr) return false;
  const std::string type = o->get_type_name();
  return type.rfind("FLOAT", 0) == 0 || type.rfind("INT", 0) == 0 || type.rfind("UINT", 0) == 0 ||
         type.rfind("NUMBER", 0) == 0;
}

/// An empty argument, or the value of a numeric option that reads as a number but not a finite
/// one ("nan", "inf", "1e999"): range checks let NaN through. Returns an error message naming the
/// option the value belongs to ("" if none). A name ("nan" as a camera, a file or a folder) is
/// not a number: an option owns as many of the arguments after it as it takes values (a flag
/// none), the rest are positionals.
std::string badArgumentValue(CLI::App& app, int argc, char** argv) {
  CLI::App* const cmd = commandOf(app, argc, argv).first;
  const auto number = [](const std::string& text, double& v) {
    char* end = nullptr;
    errno = 0;
    v = std::strtod(text.c_str(), &end);
    return end != text.c_str() && *end == '\0';
  };
  // The option the next values belong to ("--opt VALUE [VALUE...]"), and how many it may take.
  const CLI::Option* current = nullptr;
  std::string current_name;
  int left = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    double v = 0;
    const bool numeric = number(arg, v);
    std::string option, value = arg;
    const CLI::Option* owner = nullptr;
    if (arg == "--") {  // everything after it is positional
      break;
    } else if (!arg.empty() && arg[0] == '-' && !numeric) {  // "-1" and "-inf" are values
      const std::size_t eq = arg.find('=');
      current_name = arg.substr(0, eq);
      current = optionOf(cmd, current_name);
      // An unknown option is the parser's to name; a value after it is taken as its own.
      left = current == nullptr ? 1 : current->get_items_expected_max();
      if (eq == std::string::npos) continue;
      option = current_name;  // "--opt=value" carries its (first) value after the '='
      owner = current;
      value = arg.substr(eq + 1);
      --left;
    } else if (left > 0) {
      option = current_name;
      owner = current;
      --left;
    }
    const std::string which =
        "argument " + std::to_string(i) + (option.empty() ? "" : ", the value of " + option);
    // An empty value ('' from a shell variable that was not set) would be taken as "not given"
    // by some options, as a path by others (the current folder): no option takes one.
    if (value.empty()) {
      return "an empty value (" + which + "): options take a value (--help lists the options)";
    }
    if (!takesNumbers(owner)) continue;
    if (!number(value, v) || std::isfinite(v)) continue;  // (a tiny number rounds to 0: fine)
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
  if (const std::string bad = badArgumentValue(app, argc, argv); !bad.empty()) {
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
