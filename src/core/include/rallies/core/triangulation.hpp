#pragma once
// Triangulation of one 3D point from its images in several calibrated cameras: linear DLT on
// undistorted normalised coordinates, then Gauss-Newton refinement of the pixel reprojection
// error, with a covariance from the refined Jacobian. Robust mode tolerates wrong observations
// (a false detection, a second ball) and several candidates per camera: hypotheses from pairs of
// observations in different cameras, the one with the most consistent cameras wins, and each
// camera contributes at most its one best observation.
#include <cstddef>
#include <optional>
#include <span>
#include <vector>
#include "rallies/core/camera.hpp"

namespace rallies {

/// One image observation of the point. `camera` indexes the camera list given to triangulate().
struct Observation {
  std::size_t camera = 0;
  Vec2 uv_px{0, 0};
  double sigma_px = 1.0;  ///< standard deviation of each pixel coordinate
};

struct TriangulationOptions {
  bool robust = true;           ///< hypothesise from pairs and reject inconsistent observations
  double inlier_px = 3.0;       ///< reprojection error above which an observation is an outlier
  int min_views = 2;            ///< cameras needed for a result
  int max_iterations = 15;      ///< Gauss-Newton iterations
  std::size_t max_pairs = 400;  ///< robust mode: pair hypotheses tried at most
};

enum class TriangulationStatus {
  Ok,
  TooFewViews,  ///< fewer than min_views consistent cameras
  Degenerate,   ///< rays (nearly) parallel or the point behind a camera
};
const char* toString(TriangulationStatus status);

struct Triangulation {
  TriangulationStatus status = TriangulationStatus::TooFewViews;
  Vec3 p_m{0, 0, 0};
  Mat3 cov_m2 = Mat3::Zero();       ///< from the pixel sigmas through the refined Jacobian
  std::vector<double> residual_px;  ///< reprojection error of every observation (input order)
  std::vector<bool> inlier;         ///< which observations the point uses
  int views = 0;                    ///< cameras used
  double rms_px = 0;                ///< RMS reprojection error over the used observations
  [[nodiscard]] bool ok() const { return status == TriangulationStatus::Ok; }
};

/// Linear triangulation (DLT, SVD) from observations in distinct cameras. No checks beyond
/// needing two observations; returns a point far away for parallel rays.
Vec3 triangulateDlt(std::span<const CameraModel> cameras, std::span<const Observation> obs);

/// Gauss-Newton refinement of the reprojection error from `p0`. Fills p_m, cov_m2, rms_px and the
/// residuals of `obs` (all treated as inliers).
Triangulation refineTriangulation(std::span<const CameraModel> cameras,
                                  std::span<const Observation> obs, const Vec3& p0,
                                  int max_iterations = 15);

/// The full method (see the file comment).
Triangulation triangulate(std::span<const CameraModel> cameras, std::span<const Observation> obs,
                          const TriangulationOptions& options = {});

/// 3D velocity of a point from its image-plane velocities in several cameras: with J_i the
/// projection Jacobian at `p_m`, J_i v = u_i (px/s) for each camera, solved in least squares
/// weighted by `sigma_px_per_s`. Fills `cov_m2ps2` when given. Empty with fewer than two cameras
/// or a degenerate geometry.
struct ImageVelocity {
  std::size_t camera = 0;
  Vec2 uv_px_per_s{0, 0};
  double sigma_px_per_s = 100.0;
};
std::optional<Vec3> triangulateVelocity(std::span<const CameraModel> cameras, const Vec3& p_m,
                                        std::span<const ImageVelocity> velocities,
                                        Mat3* cov_m2ps2 = nullptr);

}  // namespace rallies
