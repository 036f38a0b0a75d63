#pragma once
// Picture of a rally's ball trajectory over the table: top view (x-y) and side view (x-z), with
// the table, the net and the contacts marked by type.
#include <filesystem>

#include "rallies/physics/environment.hpp"
#include "rallies/sim/rally.hpp"

namespace rallies::cli {

void plotRally(const sim::Rally& rally, const physics::Environment& env,
               const std::filesystem::path& png);

}  // namespace rallies::cli
