#pragma once
/// What the online session is told about the cell: the nominal robot, laser
/// mount, camera (intrinsics and hand-eye) and fixture drawing. The truth
/// differs from all of these; the session corrects for it by feedback.
///
/// Frames and units as CONTRACT.md §1: mm, rad, T_a_b maps b to a.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::servo {

struct CellModel {
  kinematics::RobotModel robot;    ///< nominal kinematics (no zero offsets)
  kinematics::LaserBeam laser;     ///< nominal mount, flange frame
  vision::CameraModel camera;      ///< nominal intrinsics and T_flange_camera
  kinematics::Fixture fixture;     ///< the drawing

  /// Throws std::invalid_argument naming the part when the model is unusable
  /// (robot invalid, laser direction zero or not finite, camera invalid,
  /// fixture without PSDs, a target naming an unknown PSD).
  void validate() const;
};

/// The nominal laser beam in the base frame at joint readings `q` (rad).
kinematics::Ray<double> laser_ray_base(const CellModel& model, const Eigen::VectorXd& q);

/// The nominal camera pose T_base_camera at joint readings `q` (rad).
Eigen::Isometry3d camera_pose_base(const CellModel& model, const Eigen::VectorXd& q);

/// The frames T_base_psd of `target`'s chain for a fixture estimate
/// T_base_fixture. Throws std::invalid_argument for an unknown PSD id.
std::vector<Eigen::Isometry3d> chain_psd_frames_base(const CellModel& model, const kinematics::Target& target,
                                                     const Eigen::Isometry3d& T_base_fixture);

/// The plate rectangle [x_min, x_max, y_min, y_max] (mm, fixture z = 0): the
/// bounding box of the tags and PSD centres, which clearance checks use.
Eigen::Vector4d fixture_footprint_mm(const kinematics::Fixture& fixture);

}  // namespace pointcal::servo
