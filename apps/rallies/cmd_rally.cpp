#include "commands.hpp"

namespace rallies::cli {
void addRallyCommand(CLI::App& app) { app.add_subcommand("rally", "Rally generator"); }
}  // namespace rallies::cli
