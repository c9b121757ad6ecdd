#pragma once
/// The kinematic model of a serial revolute arm (CONTRACT.md §2): a constant
/// description that evaluation functions read and never modify.

#include <cmath>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointcal::kinematics {

/// How the joint table describes each link: one of the two Denavit–Hartenberg
/// conventions, or a general serial chain (what a URDF describes).
enum class DhConvention {
  standard,  ///< "dh":  T_{i-1,i} = Rz(theta) Tz(d) Tx(a) Rx(alpha)
  modified,  ///< "mdh": T_{i-1,i} = Rx(alpha) Tx(a) Rz(theta) Tz(d)   (Craig)
  general,   ///< per joint an origin and a unit axis: T_{i-1,i} = T_origin * Rot(axis, theta)
};

/// One revolute joint. Lengths in mm, angles in rad.
///
/// DH and MDH read d, a, alpha; the general convention reads instead the
/// joint's origin (`T_origin`, the pose of the joint frame in the previous
/// link's frame, fixed transforms between the two already folded in) and
/// `axis` (unit vector in the joint frame, about which theta turns the next
/// link). theta_offset, min and max mean the same in every convention.
struct JointDh {
  double d_mm = 0.0;
  double a_mm = 0.0;
  double alpha_rad = 0.0;
  double theta_offset_rad = 0.0;  ///< constant added to the reading: theta = q + theta_offset + delta
  double min_rad = -3.141592653589793;  ///< lower joint limit, on the reading q
  double max_rad = 3.141592653589793;   ///< upper joint limit, on the reading q
  // General convention only (DhConvention::general):
  Eigen::Matrix3d origin_rotation = Eigen::Matrix3d::Identity();  ///< R_{prev link, joint frame}
  Eigen::Vector3d origin_translation_mm = Eigen::Vector3d::Zero();  ///< joint frame origin in the previous link's frame
  Eigen::Vector3d axis = Eigen::Vector3d::UnitZ();  ///< unit, in the joint frame
  std::string name;  ///< the joint's name in its source (URDF); may be empty
};

/// Where a model read from a URDF came from (CONTRACT.md §2b), so that it can
/// be written back as the same `robot:` section and its calibrated URDF made.
struct UrdfSource {
  std::string file;       ///< absolute path of the URDF
  std::string base_link;  ///< the chain's first link (the frame `base`)
  std::string tip_link;   ///< its last link (the frame `flange`)
};

/// A serial arm: T_base_flange = T_base_link0 * prod_i T_{i-1,i}(theta_i) * T_linkN_flange.
struct RobotModel {
  std::string name;
  DhConvention convention = DhConvention::standard;
  std::vector<JointDh> joints;
  Eigen::Isometry3d T_base_link0 = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_linkN_flange = Eigen::Isometry3d::Identity();
  std::optional<UrdfSource> urdf;  ///< set when read from a URDF (general convention)

  int joint_count() const { return static_cast<int>(joints.size()); }

  /// True when every reading lies inside [min, max] widened by `tolerance_rad`.
  bool within_limits(const Eigen::VectorXd& q, double tolerance_rad = 0.0) const;

  /// Throws std::invalid_argument naming the joint when the model is unusable
  /// (no joints, non-finite numbers, min > max; general convention: an axis
  /// not of unit length or an origin rotation not orthonormal, within 1e-9).
  void validate() const;
};

/// The same arm re-expressed in standard DH. A modified-DH chain
/// Rx(a_0)Tx(a_0) [Rz Tz Rx(alpha_1) Tx(a_1)] ... regroups into standard links
/// (Rx and Tx commute) with the first joint's Rx(alpha)Tx(a) moved into
/// T_base_link0 (exact). A general chain gets its DH frames from the joint
/// axes at q = 0 (frame i-1's z along axis i, x along the common normal; the
/// zero configuration goes into theta_offset, whatever is left into
/// T_base_link0 and T_linkN_flange): FK equal up to rounding (1e-12
/// relative) for every reading, with each theta turning the same way.
RobotModel to_standard_dh(const RobotModel& model);

/// A general chain with the FK of `model` (any convention) for every reading,
/// one joint per joint: each DH link's Rz(theta) becomes a turn about z after
/// the origin that holds the previous link's constant part. Exact.
RobotModel to_general_chain(const RobotModel& model);

/// The arm with zero offsets `offsets_rad` folded in, as a chain of joints
/// that each turn about their own z axis: the form of a generated URDF and of
/// controllers' kinematics files (Universal Robots' calibration):
///   T_base_flange(q) = O_1 Rz(q_1) O_2 Rz(q_2) ... O_N Rz(q_N) T_last_flange
/// for readings q, equal to flange_pose(model, q, offsets_rad). In the
/// standard-DH links of to_standard_dh(model),
///   O_1 = T_base_link0 Tz(d_1) Rz(theta_offset_1 + delta_1),
///   O_i = Tx(a_{i-1}) Rx(alpha_{i-1}) Tz(d_i) Rz(theta_offset_i + delta_i),
///   T_last_flange = Tx(a_N) Rx(alpha_N) T_linkN_flange,
/// so joint i's frame sits on its axis at the foot of the common normal to
/// the next axis (Tz and Rz commute). Exact for DH and MDH; a general chain
/// as to_standard_dh (1e-12 relative).
struct ZAxisChain {
  std::vector<Eigen::Isometry3d> joint_origins;  ///< O_i, mm
  Eigen::Isometry3d T_last_flange = Eigen::Isometry3d::Identity();
};
/// Throws std::invalid_argument when offsets_rad has not one entry per joint or is not finite.
ZAxisChain z_axis_chain(const RobotModel& model, const Eigen::VectorXd& offsets_rad);

/// The arm as a general chain (to_general_chain) with joint i's origin
/// corrected on the right: T_origin_i' = T_origin_i * corrections[i], i.e. a
/// small rigid error of joint i's frame expressed in that frame (before the
/// joint turns about its axis). The form of a whole-model calibration
/// (`--model full`): per joint the translation and the two tilts of the axis,
/// the turn about the axis being the joint offset. Throws
/// std::invalid_argument when there is not one correction per joint.
RobotModel with_origin_corrections(const RobotModel& model, const std::vector<Eigen::Isometry3d>& corrections);

/// Two unit vectors u, v with (u, v, axis) a right-handed orthonormal frame:
/// the directions about which a joint axis tilts. For axis = +-z, u = x.
std::pair<Eigen::Vector3d, Eigen::Vector3d> axis_perpendiculars(const Eigen::Vector3d& axis);

/// Rotation by `angle_rad` about the unit vector `axis` (Rodrigues).
template <typename T>
Eigen::Matrix<T, 3, 3> axis_rotation(const Eigen::Vector3d& axis, const T& angle_rad) {
  using std::cos;
  using std::sin;
  const T c = cos(angle_rad), s = sin(angle_rad), v = T(1) - c;
  const double x = axis.x(), y = axis.y(), z = axis.z();
  Eigen::Matrix<T, 3, 3> R;
  R << c + v * (x * x), v * (x * y) - s * z, v * (x * z) + s * y,  //
      v * (x * y) + s * z, c + v * (y * y), v * (y * z) - s * x,  //
      v * (x * z) - s * y, v * (y * z) + s * x, c + v * (z * z);
  return R;
}

}  // namespace pointcal::kinematics
