// rallies: event-camera ball-state estimation for robotic table tennis.
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "rallies/core/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{"rallies: simulate, label, detect and track table-tennis balls with event cameras"};
  app.set_version_flag("--version", std::string("rallies ") + RALLIES_VERSION);
  app.require_subcommand(1);
  app.fallthrough(false);
  rallies::cli::addRigCommand(app);
  rallies::cli::addPhysicsCommand(app);
  rallies::cli::addRallyCommand(app);
  rallies::cli::addConvertCommand(app);
  rallies::cli::addSimulateCommand(app);
  rallies::cli::addStatsCommand(app);
  rallies::cli::addRenderCommand(app);
  rallies::cli::addBenchCommand(app);
  rallies::cli::addEvalCommand(app);
  rallies::cli::addLabelCommand(app);
  rallies::cli::addTrackCommand(app);
  rallies::cli::addDetectorCommands(app, argc, argv);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const rallies::Error& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
