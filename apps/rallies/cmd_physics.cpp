#include "commands.hpp"

namespace rallies::cli {
void addPhysicsCommand(CLI::App& app) { app.add_subcommand("physics", "Ball physics"); }
}  // namespace rallies::cli
