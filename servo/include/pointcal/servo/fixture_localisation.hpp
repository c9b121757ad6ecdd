#pragma once
/// The fixture's pose in the robot base from the wrist camera:
/// T_base_fixture = FK_nominal(q_view) * T_flange_camera_nominal * T_camera_fixture,
/// one estimate per view, fused by their covariances.
///
/// Frames and units as CONTRACT.md §1: mm, rad, T_a_b maps b to a.

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "pointcal/servo/cell_model.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::servo {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

/// One view of the fixture.
struct FixtureView {
  Eigen::VectorXd joints;                 ///< readings at which the frame was taken, rad
  Eigen::Isometry3d T_camera_fixture = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  /// Of the perturbation (w, dt): R = Exp(w) R_est, t = t_est + dt in the
  /// base frame (rad, mm): the camera's covariance rotated into the base
  /// plus the model floor of FixtureFusionOptions.
  Matrix6d covariance_base = Matrix6d::Identity();
  std::vector<int> tags_used;
};

struct FixtureFusionOptions {
  /// 1-sigma the nominal kinematics and hand-eye add to every view; without
  /// it near-identical views would look independent.
  double model_sigma_mm = 0.5;
  double model_sigma_rad = 0.003;
  /// An ambiguous one-tag pose is accepted when its alternative fits this much worse.
  double ambiguity_ratio = 3.0;
};

/// The view's estimate from a vision result, or nullopt (with `why`) when
/// the pose is not usable (no tags, failed, ambiguous).
std::optional<FixtureView> fixture_view(const CellModel& model, const Eigen::VectorXd& q_view,
                                        const vision::FixturePose& pose, const FixtureFusionOptions& options,
                                        std::string* why = nullptr);

/// Detects the tags in `image` (laser off) and makes the view.
std::optional<FixtureView> fixture_view_from_image(const CellModel& model, vision::TagDetector& detector,
                                                   const cv::Mat& image, const Eigen::VectorXd& q_view,
                                                   const FixtureFusionOptions& options, std::string* why = nullptr);

struct FusedFixture {
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  Matrix6d covariance_base = Matrix6d::Zero();  ///< same perturbation as FixtureView
};

/// Covariance-weighted mean of the views on SO(3) x R^3 (Gauss-Newton about
/// the running mean). Throws std::invalid_argument for no views.
FusedFixture fuse_fixture_views(const std::vector<FixtureView>& views);

}  // namespace pointcal::servo
