#pragma once
/// The kinematic model of a serial revolute arm (CONTRACT.md §2): a constant
/// description that evaluation functions read and never modify.

#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointcal::kinematics {

/// Which Denavit–Hartenberg convention the joint table uses.
enum class DhConvention {
  standard,  ///< "dh":  T_{i-1,i} = Rz(theta) Tz(d) Tx(a) Rx(alpha)
  modified,  ///< "mdh": T_{i-1,i} = Rx(alpha) Tx(a) Rz(theta) Tz(d)   (Craig)
};

/// One revolute joint. Lengths in mm, angles in rad.
struct JointDh {
  double d_mm = 0.0;
  double a_mm = 0.0;
  double alpha_rad = 0.0;
  double theta_offset_rad = 0.0;  ///< constant added to the reading: theta = q + theta_offset + delta
  double min_rad = -3.141592653589793;  ///< lower joint limit, on the reading q
  double max_rad = 3.141592653589793;   ///< upper joint limit, on the reading q
};

/// A serial arm: T_base_flange = T_base_link0 * prod_i T_{i-1,i}(theta_i) * T_linkN_flange.
struct RobotModel {
  std::string name;
  DhConvention convention = DhConvention::standard;
  std::vector<JointDh> joints;
  Eigen::Isometry3d T_base_link0 = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_linkN_flange = Eigen::Isometry3d::Identity();

  int joint_count() const { return static_cast<int>(joints.size()); }

  /// True when every reading lies inside [min, max] widened by `tolerance_rad`.
  bool within_limits(const Eigen::VectorXd& q, double tolerance_rad = 0.0) const;

  /// Throws std::invalid_argument naming the joint when the model is unusable
  /// (no joints, non-finite numbers, min > max).
  void validate() const;
};

/// The same arm re-expressed exactly in standard DH. A modified-DH chain
/// Rx(a_0)Tx(a_0) [Rz Tz Rx(alpha_1) Tx(a_1)] ... regroups into standard links
/// (Rx and Tx commute) with the first joint's Rx(alpha)Tx(a) moved into
/// T_base_link0. FK of the result equals FK of the input for every reading.
RobotModel to_standard_dh(const RobotModel& model);

}  // namespace pointcal::kinematics
