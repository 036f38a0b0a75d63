#include "commands.hpp"

namespace rallies::cli {
void addRigCommand(CLI::App& app) { app.add_subcommand("rig", "Camera rigs"); }
}  // namespace rallies::cli
