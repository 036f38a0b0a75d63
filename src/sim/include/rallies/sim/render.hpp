#pragma once
// Ray-cast rendering of the lab for one camera. The static room is rendered once (per-pixel ray,
// depth and shade cached); moving things are rendered only inside the screen rectangles they
// cover, over the cached background, so the cost scales with what moves.
#include <vector>

#include <Eigen/Core>

#include "rallies/core/camera.hpp"
#include "rallies/sim/player.hpp"
#include "rallies/sim/robot.hpp"
#include "rallies/sim/scene.hpp"
#include "rallies/sim/walker.hpp"

namespace rallies::sim {

/// Half-open pixel rectangle [x0, x1) x [y0, y1).
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  [[nodiscard]] bool empty() const { return x1 <= x0 || y1 <= y0; }
  [[nodiscard]] int width() const { return x1 - x0; }
  [[nodiscard]] int height() const { return y1 - y0; }
  [[nodiscard]] long area() const { return empty() ? 0 : long(width()) * height(); }
  [[nodiscard]] PixelRect unite(const PixelRect& o) const;
  [[nodiscard]] PixelRect intersect(const PixelRect& o) const;
};

/// A moving primitive prepared for one camera's rays: its pixel rectangle, the ray-test terms that
/// depend only on the camera centre and, for capsules, a conservative stadium around the
/// projected axis (centre a, axis ab, squared radius r2_px) that bounds its image.
struct PreparedPrimitive {
  const Primitive* p = nullptr;
  RayPrepared q;
  PixelRect rect;        ///< clipped to the image
  bool segment = false;  ///< the stadium is valid
  Vec2 a = Vec2::Zero();
  Vec2 ab = Vec2::Zero();
  double inv_len2 = 0;
  double r2_px = 0;
};

/// The moving primitives of one instant prepared for a camera (CameraRenderer::prepare), so that
/// several rectangles rendered at that instant share the work. Points into the primitives it was
/// prepared from: keep them alive and unchanged while it is used.
struct PreparedScene {
  std::vector<PreparedPrimitive> prims;  ///< those in view
};

class CameraRenderer {
 public:
  CameraRenderer(const CameraModel& cam, std::vector<Primitive> static_scene, LabLook look);

  [[nodiscard]] const CameraModel& camera() const { return cam_; }
  [[nodiscard]] const LabLook& look() const { return look_; }
  [[nodiscard]] const std::vector<Primitive>& staticPrimitives() const { return static_; }
  /// Linear luminance of the static scene, width x height, row-major.
  [[nodiscard]] const std::vector<float>& background() const { return bg_luma_; }
  /// Linear RGB of the static scene, 3 floats per pixel: kept for frame cameras only (renderRgb
  /// and this throw std::logic_error for an event camera's renderer).
  [[nodiscard]] const std::vector<float>& backgroundRgb() const;

  /// Screen rectangle that covers a primitive, clipped to the image; empty if outside. A
  /// primitive reaching the camera's plane is bounded by the cone of rays through its bounding
  /// sphere (coneRect): beside or behind the camera it covers little of the image or none.
  [[nodiscard]] PixelRect rectOf(const Primitive& p) const;
  /// Rectangle holding every pixel whose ray meets the sphere (c, r), clipped to the image; the
  /// whole image when the camera is inside it.
  [[nodiscard]] PixelRect coneRect(const Vec3& c, double r) const;
  /// Luminance of the pixels of `rect` with `dynamic` in front of the static scene, row-major
  /// into `out` (rect.area() floats).
  void renderLuma(const PixelRect& rect, const std::vector<Primitive>& dynamic, float* out) const;
  /// The same as linear RGB (3 floats per pixel).
  void renderRgb(const PixelRect& rect, const std::vector<Primitive>& dynamic, float* out) const;
  /// Prepares `dynamic` for rendering any number of rectangles of the same instant; the overloads
  /// below give the same pixels as those above.
  /// With `within`, only the primitives that can touch that rectangle are kept (enough for
  /// rendering rectangles inside it).
  void prepare(const std::vector<Primitive>& dynamic, PreparedScene& out,
               const PixelRect* within = nullptr) const;
  void renderLuma(const PixelRect& rect, const PreparedScene& scene, float* out) const;
  void renderRgb(const PixelRect& rect, const PreparedScene& scene, float* out) const;

  /// Pixel-area coverage of the ball's silhouette in renderLuma: a pixel the ball's outline
  /// crosses blends the ball and what lies behind it by the share of the pixel inside the
  /// outline (a linear ramp over one pixel of signed distance from the silhouette, measured at
  /// the pixel's centre; behind the ball: the static scene). Other edges, and the inside of the
  /// ball, are sampled at pixel centres. On by default for event cameras (a pixel integrates
  /// its whole area: a sub-pixel move of the outline changes its light), off for frame cameras
  /// and in renderRgb.
  void setBallEdgeCoverage(bool on) { ball_edge_coverage_ = on; }
  [[nodiscard]] bool ballEdgeCoverage() const { return ball_edge_coverage_; }

  /// Ray of pixel (x, y) (through its centre), world frame.
  [[nodiscard]] Vec3 rayDirection(int x, int y) const;
  /// Depth (ray parameter) of the static scene at a pixel.
  [[nodiscard]] float staticDepth(int x, int y) const { return depth_[std::size_t(y) * w_ + x]; }

 private:
  /// Writes the background of each row (background(out_index, pixel_index, count)), then shades
  /// the pixels some moving primitive covers (shade_hit(out_index, hit)). With `edge`, then
  /// calls edge(out_index, pixel_index, coverage, ball_wins, limb) for each pixel the ball's
  /// silhouette partly covers (0 < coverage < 1) where the ball is not hidden: ball_wins when
  /// the pixel's centre sees the ball, otherwise `limb` is the ball's silhouette hit.
  template <typename Background, typename Shade, typename Edge>
  void render(const PixelRect& rect, const PreparedScene& scene, Background&& background,
              Shade&& shade_hit, Edge&& edge, bool with_edge) const;

  CameraModel cam_;
  std::vector<Primitive> static_;
  LabLook look_;
  int w_ = 0, h_ = 0;
  std::vector<Eigen::Vector3f> dirs_;
  std::vector<float> depth_;
  std::vector<float> bg_luma_;
  std::vector<float> bg_rgb_;
  bool ball_edge_coverage_ = false;
};

/// Everything that moves in a rally, at any time: the ball (with its orientation, for the dots)
/// and the players and robots with their rackets.
class DynamicScene {
 public:
  DynamicScene(const Rally& rally, std::vector<PlayerAnimator> players, LabLook look,
               std::vector<RobotAnimator> robots = {}, std::vector<WalkerAnimator> walkers = {});

  /// The ball alone (object 0) at time t; empty when the rally is not under way.
  void ballPrimitives(double t_s, std::vector<Primitive>& out) const;
  /// Players and rackets (objects 1, 2, ...), then robots, then people in the background (the
  /// next numbers).
  void playerPrimitives(double t_s, std::vector<Primitive>& out) const;
  /// Everything.
  void primitives(double t_s, std::vector<Primitive>& out) const;

  /// World from ball body frame at time t (spin integrated from the start of the rally).
  [[nodiscard]] Mat3 ballOrientation(double t_s) const;
  [[nodiscard]] const Rally& rally() const { return *rally_; }
  [[nodiscard]] const std::vector<PlayerAnimator>& players() const { return players_; }
  [[nodiscard]] const std::vector<RobotAnimator>& robots() const { return robots_; }
  [[nodiscard]] const std::vector<WalkerAnimator>& walkers() const { return walkers_; }

 private:
  const Rally* rally_;
  std::vector<PlayerAnimator> players_;
  LabLook look_;
  std::vector<RobotAnimator> robots_;
  std::vector<WalkerAnimator> walkers_;
  std::vector<Mat3> orientation_;  ///< at each trajectory sample
};

}  // namespace rallies::sim
