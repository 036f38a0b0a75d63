#pragma once
// Everything the ball can meet: flight constants, table, net and floor with their contact
// constants. Defaults are the calibrated values (docs/physics.md).
#include <filesystem>
#include <string>

#include "rallies/core/table.hpp"
#include "rallies/physics/contact.hpp"

namespace rallies::physics {

struct Environment {
  FlightParams flight;
  TableGeometry table;
  ContactParams table_contact{0.9955, 0.2247};  ///< fitted on real flights (docs/physics.md)
  ContactParams net_face{0.15, 0.3};            ///< the net is soft: most energy is absorbed
  ContactParams net_top{0.45, 0.3};             ///< the taut top band
  ContactParams floor_contact{0.80, 0.4};
  ContactParams racket_contact{0.85, 0.25};
};

/// Reads an environment from a YAML file with optional sections `flight`, `table`, `net`,
/// `floor`, `racket`; missing values keep their defaults. Errors name the file and key.
Environment loadEnvironment(const std::filesystem::path& file);
Environment parseEnvironment(const std::string& yaml_text, const std::string& source);
/// Checks that every constant is physical (positive drag, 0 <= e <= 1, mu >= 0, ...).
void validate(const Environment& env);

}  // namespace rallies::physics
