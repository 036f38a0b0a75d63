#pragma once
// Rally presets: how the players of a kind of play hit the ball (speeds, spins, targets, hit
// points, serves, outcome probabilities). Read from YAML files (configs/presets/*.yaml) with
// validation; every error names the file, line and key.
#include <array>
#include <cstdint>
#include <filesystem>
#include <string>

#include "rallies/core/types.hpp"

namespace rallies::sim {

/// The two ends of the table: A plays from x < 0, B from x > 0.
enum class Side : std::uint8_t { A = 0, B = 1 };
const char* toString(Side side);
inline Side opponent(Side s) {
  return s == Side::A ? Side::B : Side::A;
}
/// -1 for A, +1 for B: the sign of x on that side's half.
inline double sideSign(Side s) {
  return s == Side::A ? -1.0 : 1.0;
}
inline std::size_t indexOf(Side s) {
  return static_cast<std::size_t>(s);
}

enum class PlayerKind : std::uint8_t {
  Human,   ///< serves and returns
  Robot,   ///< serves and returns (with the same shot model, its own preset values)
  Cannon,  ///< a ball launcher: starts every rally with a fixed launch, never returns
};
const char* toString(PlayerKind kind);

enum class SpinKind : std::uint8_t { Topspin, Backspin, Sidespin, Flat };
const char* toString(SpinKind kind);

/// A closed interval to sample uniformly from.
struct Range {
  double min = 0;
  double max = 0;
};

/// Relative weights of the spin kinds (need not sum to one; at least one is positive).
struct SpinMix {
  double topspin = 1;
  double backspin = 0;
  double sidespin = 0;
  double flat = 0;
};

/// Where a shot may aim on the receiver's half, as margins from its edges.
struct TargetMargins {
  double end_m = 0.10;   ///< from the receiver's end line
  double side_m = 0.10;  ///< from the side lines
  double net_m = 0.30;   ///< from the net
};

/// Rally shots (returns). The receiver hits the incoming ball after it has bounced on its half,
/// at the first moment it crosses the hitting plane |x| = 1.37 + behind_end, or falls below
/// min_height after its peak (at the latest GeneratorOptions::max_wait_s after the bounce).
struct ShotParams {
  Range speed_mps{8, 26};  ///< launch speed of topspin, sidespin and flat shots
  /// Spin magnitude of topspin and sidespin shots. Faster topspin shots spin more: the spin's
  /// place in this range is the mean of a uniform draw and the speed's place in speed_mps.
  Range spin_rps{20, 150};
  Range backspin_speed_mps{6, 14};  ///< backspin shots (pushes, chops) are slower
  Range backspin_rps{20, 60};
  double flat_spin_max_rps = 10;  ///< flat shots spin in [0, this]
  SpinMix spin_mix{0.6, 0.2, 0.15, 0.05};
  TargetMargins target;
  Range behind_end_m{0.2, 1.0};    ///< hitting plane distance behind the end line
  Range min_height_m{0.10, 0.30};  ///< lowest ball height (above the table surface) at the hit
  double net_clearance_m = 0.01;   ///< least gap between ball and net top at x = 0
  double max_elevation_deg = 35;   ///< steepest launch (no lobs beyond this)
};

/// Serves: the server tosses the ball from its hand behind its end line and hits it on the way
/// down at the toss height; the ball bounces on the server's half (at first_bounce_m from the
/// server's end line), crosses the net and bounces on the receiver's half (second_bounce_m from
/// the net). The serve speed is solved, within speed_mps, for that second bounce.
struct ServeParams {
  Range speed_mps{3, 10};  ///< allowed serve speeds
  Range spin_rps{20, 90};
  double flat_spin_max_rps = 10;
  SpinMix spin_mix{0.1, 0.45, 0.35, 0.1};
  Range behind_end_m{0.05, 0.40};   ///< hit point behind the server's end line
  Range height_m{0.15, 0.35};       ///< hit height above the table surface
  Range lateral_m{-0.6, 0.6};       ///< hit point y
  Range toss_m{0.16, 0.40};         ///< how far the ball rises above the hand (rules: >= 0.16)
  Range first_bounce_m{0.1, 0.45};  ///< first bounce distance from the server's end line
  Range second_bounce_m{0.3, 1.1};  ///< second bounce distance from the net
  double side_margin_m = 0.15;      ///< first bounce distance from the side lines
  double net_clearance_m = 0.01;
  double max_elevation_deg = 30;  ///< steepest launch
};

/// Probabilities per shot. `miss`: the receiver does not return a good shot (for a serve or a
/// cannon ball, too). `net` and `out` apply to returns: the shot goes into the net, or lands
/// beyond the table. The rest of the returns are good.
struct OutcomeParams {
  double miss = 0.1;
  double net = 0.02;
  double out = 0.02;
};

/// A ball launcher at a fixed place with a fixed launch direction.
struct CannonParams {
  Vec3 position_m{-1.67, 0.0, 0.30};
  Vec3 direction{1.0, 0.0, 0.0};  ///< unit launch direction (normalised when read)
  double speed_mps = 6.5;
  double speed_jitter_mps = 0.0;  ///< launch speed uniform in speed +- jitter
  Vec3 spin_rps = Vec3::Zero();   ///< spin in the world frame, revolutions per second
};

struct RallyPreset {
  std::string name;
  std::string description;
  std::array<PlayerKind, 2> players{PlayerKind::Human, PlayerKind::Human};  ///< [A, B]
  int max_shots = 30;  ///< the last allowed shot is not returned
  /// Whether people and robot arms stand at the table in recordings (false: an empty scene, e.g.
  /// a launcher set; a cannon is drawn either way).
  bool show_players = true;
  /// People walking to and fro in the background, along the cage's side walls: 0, 1 or 2
  /// (sim::makeWalkers).
  int background_people = 0;
  ShotParams shots;
  ServeParams serve;
  OutcomeParams outcomes;
  CannonParams cannon;

  [[nodiscard]] PlayerKind player(Side s) const { return players[indexOf(s)]; }
  /// Whether one side is a ball cannon (it then starts every rally).
  [[nodiscard]] bool hasCannon() const {
    return players[0] == PlayerKind::Cannon || players[1] == PlayerKind::Cannon;
  }
};

/// Reads a preset file. Keys: name, description, players {a, b}, show_players, background_people,
/// max_shots, shots,
/// serve, outcomes, cannon (see configs/presets/elite.yaml). Unknown keys and out-of-range values
/// are errors naming file:line: key.
RallyPreset loadPreset(const std::filesystem::path& file);
RallyPreset parsePreset(const std::string& yaml_text, const std::string& source);
/// Whole-preset checks (throws Error): ranges ordered, probabilities summing to at most 1, at
/// most one cannon, ...
void validate(const RallyPreset& preset);

/// A preset named like "elite" is `config_dir/presets/elite.yaml`; anything that looks like a
/// path (contains '/' or ends in .yaml/.yml) is taken as is. Throws Error if the file is missing,
/// listing the presets that exist.
std::filesystem::path resolvePreset(const std::string& name_or_path,
                                    const std::filesystem::path& config_dir);

}  // namespace rallies::sim
