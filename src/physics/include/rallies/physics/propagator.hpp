#pragma once
// Integrates a ball through flight and contacts. Contacts with the table, the net and the floor
// are located inside the integration step by root finding on the guard function (distance of the
// ball's surface to the obstacle), not at step boundaries, so bounce points do not depend on the
// step length. The hot path does not allocate unless the caller asks for the list of events.
#include <cstdint>
#include <vector>

#include "rallies/physics/environment.hpp"

namespace rallies::physics {

enum class ContactType : std::uint8_t {
  Table,   ///< bounce on the playing surface
  Net,     ///< net face or its top band
  Floor,   ///< the floor below the table
  Racket,  ///< a hit, applied by the caller (racketRebound) and recorded in the rally
};
const char* toString(ContactType type);

/// Bit mask of contact types.
using ContactMask = std::uint8_t;
constexpr ContactMask maskOf(ContactType t) {
  return ContactMask(1u << unsigned(t));
}
inline constexpr ContactMask kStaticContacts =
    maskOf(ContactType::Table) | maskOf(ContactType::Net) | maskOf(ContactType::Floor);

struct ContactEvent {
  ContactType type = ContactType::Table;
  double t_s = 0;
  BallState before;
  BallState after;
  bool rolling = false;  ///< the contact point stopped slipping
};

struct PropagatorOptions {
  double max_step_s = 1e-3;                ///< RK4 step in free flight
  double time_tol_s = 1e-10;               ///< contact time tolerance of the root finder
  ContactMask contacts = kStaticContacts;  ///< obstacles that exist (others pass through)
  double rest_speed_mps = 0.05;  ///< below this normal speed after a bounce the ball comes to rest
};

/// Why propagation stopped.
enum class Stop : std::uint8_t {
  ReachedTime,  ///< got to the requested end time
  Contact,      ///< met a contact of a type asked to stop at
  Rest,         ///< the ball stopped bouncing (rolling or lying on a surface)
};

struct PropagationResult {
  BallState state;
  double t_s = 0;
  Stop stop = Stop::ReachedTime;
  ContactEvent contact;  ///< the stopping contact when stop == Contact
};

class Propagator {
 public:
  explicit Propagator(Environment env, PropagatorOptions options = {});

  /// From `s` at `t0_s` to `t1_s`, bouncing through every enabled contact; appends each contact
  /// to `events` when given. Stops early only at rest.
  PropagationResult propagate(const BallState& s, double t0_s, double t1_s,
                              std::vector<ContactEvent>* events = nullptr) const;

  /// From `s` at `t0_s` until the first contact whose type is in `stop_on` (returned with the
  /// state just after it) or `t_max_s`. Other enabled contacts on the way are resolved and
  /// appended to `events`.
  PropagationResult untilContact(const BallState& s, double t0_s, double t_max_s,
                                 ContactMask stop_on,
                                 std::vector<ContactEvent>* events = nullptr) const;

  [[nodiscard]] const Environment& environment() const { return env_; }
  [[nodiscard]] const PropagatorOptions& options() const { return opt_; }

 private:
  PropagationResult run(const BallState& s, double t0_s, double t1_s, ContactMask stop_on,
                        std::vector<ContactEvent>* events) const;

  Environment env_;
  PropagatorOptions opt_;
};

}  // namespace rallies::physics
