#pragma once
/// Perspective-n-point with lens distortion: OpenCV's closed-form solvers for
/// the start (IPPE for a planar object, keeping both of its solutions; SQPnP
/// otherwise), then a Ceres refinement of the pixel reprojection error.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/vision/camera_model.hpp"

namespace pointcal::vision {

/// Object points (mm, in the object frame) and their detected pixels.
struct PointCorrespondences {
  std::vector<Eigen::Vector3d> points_mm;
  std::vector<Eigen::Vector2d> pixels_px;
};

struct PnpSolution {
  Eigen::Isometry3d T_camera_object = Eigen::Isometry3d::Identity();
  double rms_px = 0.0;     ///< pixel reprojection RMS (over the points, 2D distance)
  bool converged = false;  ///< Ceres reported convergence
};

/// Candidate poses, refined, lowest RMS first; a planar object gives up to two
/// (IPPE's two solutions; with more than 4 points the second is kept only when
/// its closed-form RMS is within 4x + 0.5 px of the first), a non-planar one one. Empty when no candidate puts
/// every point in front of the camera. Throws std::invalid_argument for fewer
/// than 4 points, mismatched sizes or non-finite values.
std::vector<PnpSolution> solve_pnp_refined(const CameraModel& camera, const PointCorrespondences& correspondences,
                                           int max_iterations = 50);

/// The closed-form candidates alone (no refinement), lowest RMS first: cheap,
/// for consistency checks.
std::vector<PnpSolution> solve_pnp_closed_form(const CameraModel& camera, const PointCorrespondences& correspondences);

/// Refines a pose by Levenberg-Marquardt on the reprojection error.
PnpSolution refine_pose(const CameraModel& camera, const PointCorrespondences& correspondences,
                        const Eigen::Isometry3d& T_camera_object_initial, int max_iterations = 50);

/// J^T J of the pixel residuals with respect to the perturbation (w, dt),
/// R = Exp(w) R, t = t + dt (rad, mm, camera frame), at the given pose.
/// Times sigma_px^2 and inverted, it is the pose covariance.
Eigen::Matrix<double, 6, 6> pose_information(const CameraModel& camera, const PointCorrespondences& correspondences,
                                             const Eigen::Isometry3d& T_camera_object);

}  // namespace pointcal::vision
