#pragma once
// The lab as geometry for rendering: shaded primitives (spheres, capsules, boxes, discs) for the
// static room (floor, cage walls, table with lines, legs, net) and for moving things (ball,
// players' limbs, rackets). Ray casting against them gives what a camera pixel sees.
#include <cstdint>
#include <random>
#include <vector>

#include "rallies/core/table.hpp"
#include "rallies/core/types.hpp"

namespace rallies::sim {

enum class Texture : std::uint8_t {
  None,
  TableLines,  ///< white border, centre line
  BallDots,    ///< the dotted ball (orientation given per object)
  Floor,       ///< faint tiles
};

struct Primitive {
  enum class Kind : std::uint8_t { Sphere, Capsule, Box, Disc };
  Kind kind = Kind::Sphere;
  Vec3 a = Vec3::Zero();       ///< sphere/disc/box centre, capsule end A
  Vec3 b = Vec3::Zero();       ///< capsule end B; disc normal (unit)
  double radius_m = 0;         ///< sphere, capsule, disc
  Mat3 R = Mat3::Identity();   ///< box: world from box axes
  Vec3 half_m = Vec3::Zero();  ///< box half extents
  Vec3 rgb{0.5, 0.5, 0.5};     ///< albedo, linear 0..1
  Texture texture = Texture::None;
  Mat3 orientation = Mat3::Identity();  ///< ball: world from ball body frame (for the dots)
  int object = -1;                      ///< what it belongs to (ball 0, players 1.., static -1)
};

Primitive sphere(const Vec3& c, double r, const Vec3& rgb, int object = -1);
Primitive capsule(const Vec3& a, const Vec3& b, double r, const Vec3& rgb, int object = -1);
Primitive box(const Vec3& centre, const Vec3& half, const Vec3& rgb,
              const Mat3& R = Mat3::Identity());
Primitive disc(const Vec3& centre, const Vec3& normal, double r, const Vec3& rgb, int object = -1);

struct Hit {
  double t = 0;  ///< ray parameter (metres along a unit direction)
  Vec3 n = Vec3::Zero();
  Vec3 rgb = Vec3::Zero();
  int object = -1;
};

/// Nearest intersection of the ray o + t d (d unit) with t in (1e-6, t_max); updates `hit`.
bool intersect(const Primitive& p, const Vec3& o, const Vec3& d, double t_max, Hit& hit);

/// A primitive with the parts of its ray tests that depend only on the ray origin computed once:
/// every ray of a camera starts at its centre. For renderers: hitDistance finds the nearest
/// primitive along a ray, hitAt shades only the one that wins.
struct RayPrepared {
  const Primitive* p = nullptr;
  Vec3 o = Vec3::Zero();   ///< ray origin
  Vec3 oa = Vec3::Zero();  ///< o - a
  double oa2 = 0;          ///< |o - a|^2 - r^2
  Vec3 ob = Vec3::Zero();  ///< capsule: o - b
  double ob2 = 0;          ///< capsule: |o - b|^2 - r^2
  Vec3 ba = Vec3::Zero();  ///< capsule: b - a
  double baba = 0, baoa = 0, c_cyl = 0;
  Vec3 ol = Vec3::Zero();  ///< box: the origin in the box's frame
};
RayPrepared prepareRays(const Primitive& p, const Vec3& origin);
/// The ray parameter of intersect()'s hit for the ray origin + t d (d unit), t in (1e-6, t_max).
bool hitDistance(const RayPrepared& q, const Vec3& d, double t_max, double& t);
/// hitDistance for the rays d[0, n): where `q` is hit nearer than best_t[k], sets best_t[k] to the
/// hit's distance and winner[k] to `id` (a renderer's inner loop over a row of pixels).
void nearestHits(const RayPrepared& q, const Vec3* d, int n, double* best_t, int* winner, int id);
/// The hit intersect() returns for a ray that meets `q` at `t` (from hitDistance).
void hitAt(const RayPrepared& q, const Vec3& d, double t, Hit& hit);

/// For a sphere `q` and a ray d (unit) from q.o: the hit at the point of the sphere's silhouette
/// nearest to the ray (normal perpendicular to the line from q.o to the centre's closest
/// approach to the ray, t at that approach), shaded as a hit there would be; for blending the
/// ball into a pixel its silhouette only partly covers.
void limbHit(const RayPrepared& q, const Vec3& d, Hit& hit);

/// Bounding sphere of a primitive (centre, radius), for culling.
void boundingSphere(const Primitive& p, Vec3& centre, double& radius);

/// Appearance of a lab: colours and light.
struct LabLook {
  Vec3 floor_rgb{0.30, 0.18, 0.12};
  Vec3 wall_rgb{0.08, 0.08, 0.10};
  Vec3 table_rgb{0.05, 0.12, 0.30};
  Vec3 net_rgb{0.15, 0.15, 0.15};
  Vec3 leg_rgb{0.10, 0.10, 0.10};
  Vec3 ball_rgb{1.0, 0.45, 0.05};  ///< orange
  /// The ball carries the dotted ball's stencil (the labelling's spin cameras read it); false:
  /// a plain ball, as in recordings made without it (e.g. the real event crops' set).
  bool ball_dots = true;
  Vec3 light_dir{0.2, 0.1, 1.0};  ///< towards the main light (normalised on use)
  double ambient = 0.35;
  double light_level = 1.0;    ///< overall brightness scale (lab B is dimmer)
  double cage_half_x_m = 5.0;  ///< cage walls at +-x, +-y
  double cage_half_y_m = 3.5;
  double cage_height_m = 3.0;  ///< above the floor
};
LabLook labLook(char lab);  ///< 'A' or 'B'
/// `look` with its table (blue to green, luminance 0.06 to 0.25), floor (a tinted grey,
/// luminance 0.08 to 0.35) and walls (a tinted grey, luminance 0.03 to 0.2) drawn from `rng`
/// (domain randomisation of training data: rallies simulate --randomise-look).
LabLook randomiseLook(LabLook look, std::mt19937_64& rng);
/// `look` with its main light's direction (elevation 50 to 85 degrees above the horizon, any
/// azimuth) and ambient share (0.4 to 0.7) drawn from `rng`: how dark the ball's lower half is
/// against its lit top (domain randomisation: rallies simulate --randomise-light). Lab A's light
/// is at 77 degrees with an ambient share of 0.6, lab B's at 63 degrees with 0.5.
LabLook randomiseLight(LabLook look, std::mt19937_64& rng);

/// The static room: floor, cage walls, table top with lines, legs, net.
std::vector<Primitive> staticScene(const LabLook& look, const TableGeometry& table = {});

/// Shaded linear RGB of a hit under the lab's light.
Vec3 shade(const Hit& hit, const LabLook& look);
/// The same with the light's direction already normalised (`light_unit`), for per-pixel loops.
Vec3 shade(const Hit& hit, const LabLook& look, const Vec3& light_unit);
/// Luminance of linear RGB (Rec. 709 weights).
inline double luminance(const Vec3& rgb) {
  return 0.2126 * rgb.x() + 0.7152 * rgb.y() + 0.0722 * rgb.z();
}

/// The dotted ball (a SpinDOE-like stencil): kBallDotCount dark round dots of angular radius
/// kBallDotRadiusRad, irregularly placed, no two centres closer than kBallDotMinSeparationRad.
inline constexpr int kBallDotCount = 20;
inline constexpr double kBallDotRadiusRad = 6.0 * kPi / 180.0;
inline constexpr double kBallDotMinSeparationRad = 30.0 * kPi / 180.0;
/// Unit vectors of the dots' centres in the ball's body frame (fixed: the stencil).
const std::vector<Vec3>& ballDots();

}  // namespace rallies::sim
