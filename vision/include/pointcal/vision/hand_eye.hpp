#pragma once
/// Hand-eye calibration of the wrist camera: T_flange_camera from several
/// views of the fixture at different robot poses. OpenCV's calibrateHandEye
/// (Park's method) on the per-view fixture poses gives the start; a joint
/// Ceres refinement of T_flange_camera and T_base_fixture over every corner
/// of every view gives the answer.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/vision/camera_model.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::vision {

/// One view: the flange pose the caller computed by forward kinematics from
/// the joint readings (mm), and the tags detected in the image taken there.
struct HandEyeView {
  Eigen::Isometry3d T_base_flange = Eigen::Isometry3d::Identity();
  std::vector<TagDetection> detections;
};

struct HandEyeOptions {
  FixturePoseOptions pose;  ///< for the per-view fixture poses
  int max_iterations = 100;
};

struct HandEyeResult {
  bool converged = false;  ///< the refinement converged on at least 3 usable views
  Eigen::Isometry3d T_flange_camera = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_flange_camera_park = Eigen::Isometry3d::Identity();  ///< the closed-form start
  /// Covariance of T_flange_camera's perturbation (w, dt): R = Exp(w) R, t = t + dt,
  /// rad and mm in the flange frame, from the refinement's Jacobian and the
  /// residual-estimated corner noise.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double reprojection_rms_px = 0.0;  ///< over all corners of the views used
  std::vector<int> views_used;       ///< indices into the input views
  std::vector<std::string> messages;
};

/// Throws std::invalid_argument for fewer than 3 views or an invalid camera.
/// Views whose fixture pose is not status ok (ambiguous single tag, no tags)
/// are skipped and named in messages.
HandEyeResult calibrate_hand_eye(const CameraModel& camera, const kinematics::Fixture& fixture,
                                 const std::vector<HandEyeView>& views, const HandEyeOptions& options = {});

}  // namespace pointcal::vision
