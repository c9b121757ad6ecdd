#pragma once
/// The whole kinematic model (`--model full`, issue 19), shared by the
/// contact and the PSD solvers: per joint i an error E_i of its origin frame,
/// T_origin_i' = T_origin_i * E_i (kinematics::with_origin_corrections),
/// with five components in joint i's origin frame: translation x, y, z (mm)
/// and the tilts of the axis about u and v (rad), u, v =
/// kinematics::axis_perpendiculars(axis_i). The turn about the axis itself
/// is the joint offset delta_i. Which of them a data set determines is found
/// by select_base_parameters.

#include <array>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::solver {

constexpr int kLinkComponents = 5;  ///< x, y, z (mm), tilt_u, tilt_v (rad)

/// The priors of the origin errors that `--model full` takes unless told
/// (`--link-tolerance-mm`, `--link-tolerance-rad`; both constraints): 1 mm per
/// translation, 5 mrad per tilt, the size of a real arm's link errors.
constexpr double kDefaultLinkToleranceMm = 1.0;
constexpr double kDefaultLinkToleranceRad = 0.005;

/// One error of a joint's origin frame.
struct LinkParameter {
  std::string name;   ///< origin_<i>.x|y|z|tilt_u|tilt_v (i from 1)
  int joint = 0;      ///< 0-based
  int component = 0;  ///< 0..2 translation x, y, z (mm); 3, 4 tilt about u, v (rad)
  double value = 0.0;
  std::optional<double> sigma;  ///< nullopt where held (or where the covariance failed)
  bool held = false;            ///< held at 0: the data cannot tell it from the others
  bool identifiable = false;
  std::string identifiability;  ///< in words: identified, weak, or why it is held
};

/// "origin_<joint + 1>.<x|y|z|tilt_u|tilt_v>".
std::string link_parameter_name(int joint, int component);

/// The 5 n link parameters of an n-joint arm, in joint then component order, all 0.
std::vector<LinkParameter> link_parameter_list(int joints);

/// Per joint the tilt directions u, v of its axis in the general chain.
std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> link_tilt_axes(const kinematics::RobotModel& robot);

/// E = Trans(x, y, z) * Rot(tilt_u u + tilt_v v) (rotation vector) of one
/// joint's five values: the PSD solver's parametrisation, exact at any size.
Eigen::Isometry3d origin_correction(const double* values, const std::pair<Eigen::Vector3d, Eigen::Vector3d>& axes);

/// Every joint's E_i from the 5 n values (joint then component order) of an
/// n-joint arm, tilts on link_tilt_axes(robot). Throws std::invalid_argument
/// when there are not 5 n values.
std::vector<Eigen::Isometry3d> origin_corrections_of(const kinematics::RobotModel& robot,
                                                     const std::vector<double>& values);

/// The right Jacobian of SO(3) at the rotation vector r: Exp(r + dr) =
/// Exp(r) Exp(J_r(r) dr) to first order.
Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& r);

/// "Which parameters the data determine": the columns of `J` (the data
/// Jacobian, whitened) are normalised and taken in `order`; a column is kept
/// when it lies farther than `tolerance` from the span of the columns kept
/// before it (an ordered QR, so that earlier parameters are preferred to
/// later ones that could stand in for them). Each held column comes with
/// its null direction: the unit vector over all columns (1 on the held one,
/// minus its expression in the kept ones) that the data cannot see.
struct BaseParameterSelection {
  std::vector<int> kept;
  std::vector<int> held;
  std::vector<Eigen::VectorXd> null_directions;  ///< one per held column, over all columns
};
BaseParameterSelection select_base_parameters(const Eigen::MatrixXd& J, const std::vector<int>& order, double tolerance);

}  // namespace pointcal::solver
