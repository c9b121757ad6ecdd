#pragma once
/// The fixture's pose in the camera frame from its AprilTags: every corner of
/// every accepted tag in one PnP against the fixture frame (corners from the
/// fixture drawing, kinematics::FixtureTag::corners_fixture_mm), with the
/// lens distortion, refined by nonlinear least squares (Ceres).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/vision/camera_model.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::vision {

struct FixturePoseOptions {
  /// 1-sigma of one corner coordinate (px) for the covariance; absent: estimated
  /// from the residuals (sum of squares / (2 * corners - 6)).
  std::optional<double> corner_sigma_px;
  /// Outliers, in two steps. A tag alone: its four corners fit a square of its
  /// size to better than outlier_min_px. Then, with 3 or more tags and one
  /// beyond outlier_min_px in the joint fit: the tag whose removal fits the
  /// others best is rejected when its RMS under their pose exceeds
  /// max(outlier_min_px, outlier_factor * their RMS); repeated.
  double outlier_min_px = 1.0;
  double outlier_factor = 5.0;
  int max_iterations = 50;
};

enum class PoseStatus {
  ok,         ///< T_camera_fixture is the pose
  ambiguous,  ///< one tag only: two planar solutions fit; both are given, best first
  inconsistent,  ///< a tag beyond max(outlier_min_px, outlier_factor * median tag RMS) that no
                 ///< single rejection explains (e.g. two tags only): the pose is the joint fit
  no_tags,    ///< no detection of a fixture tag survived
  failed,     ///< PnP or the refinement failed (message says why)
};

const char* to_string(PoseStatus status);

/// A tag refused by the pose estimate, and why.
struct PoseTagRejection {
  int id = 0;
  std::string reason;
  double rms_px = 0.0;
};

struct FixturePose {
  PoseStatus status = PoseStatus::no_tags;
  Eigen::Isometry3d T_camera_fixture = Eigen::Isometry3d::Identity();
  /// Covariance of the perturbation (w, dt) with R = Exp(w) R_est, t = t_est + dt:
  /// w in rad, dt in mm, both in the camera frame. Order w_x, w_y, w_z, dt_x, dt_y, dt_z.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  std::vector<int> tags_used;                     ///< ids, ascending
  std::vector<double> tag_rms_px;                 ///< corner RMS per tag of tags_used
  std::vector<PoseTagRejection> tags_rejected;
  double reprojection_rms_px = 0.0;               ///< over all corners used
  /// With one tag (status ambiguous): the other planar solution and its RMS.
  std::optional<Eigen::Isometry3d> T_camera_fixture_alternative;
  double alternative_rms_px = 0.0;
  std::vector<std::string> messages;
};

/// Estimates T_camera_fixture from detections (e.g. TagDetector::detect).
/// Detections whose id the fixture lacks are rejected (and listed).
/// Throws std::invalid_argument for an invalid camera model.
FixturePose estimate_fixture_pose(const CameraModel& camera, const kinematics::Fixture& fixture,
                                  const std::vector<TagDetection>& detections,
                                  const FixturePoseOptions& options = {});

}  // namespace pointcal::vision
