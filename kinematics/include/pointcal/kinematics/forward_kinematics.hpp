#pragma once
/// Forward kinematics templated on the scalar: the same function runs with
/// double and with ceres::Jet, so auto-diff goes through it.
///
/// Joint variables: theta_i = q_i + theta_offset_i + delta_i, where q are the
/// controller's readings and delta the zero offsets pointcal calibrates
/// (CONTRACT.md §1). Functions here take `joints` = q + delta (rad, one per
/// joint) and add theta_offset themselves.

#include <cassert>
#include <cmath>
#include <span>
#include <vector>

#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/kinematics/transform.hpp"

namespace pointcal::kinematics {

/// T_{i-1,i} of one joint at joint angle `theta_rad` (theta_offset already added).
template <typename T>
Isometry3<T> link_transform(DhConvention convention, const JointDh& joint, const T& theta_rad) {
  using std::cos;
  using std::sin;
  if (convention == DhConvention::general) {  // T_origin Rot(axis, theta): the origin stays double
    Isometry3<T> link = Isometry3<T>::Identity();
    link.linear() = joint.origin_rotation.cast<T>() * axis_rotation<T>(joint.axis, theta_rad);
    link.translation() = joint.origin_translation_mm.cast<T>();
    return link;
  }
  // The products written out: alpha is a constant of the model, so its
  // cosine and sine stay double (no trigonometry on Jets that carry no derivative).
  const T ct = cos(theta_rad), st = sin(theta_rad);
  const double ca = std::cos(joint.alpha_rad), sa = std::sin(joint.alpha_rad);
  Isometry3<T> link = Isometry3<T>::Identity();
  if (convention == DhConvention::standard) {  // Rz(theta) Tz(d) Tx(a) Rx(alpha)
    link.linear() << ct, -st * ca, st * sa, st, ct * ca, -ct * sa, T(0), T(sa), T(ca);
    link.translation() << T(joint.a_mm) * ct, T(joint.a_mm) * st, T(joint.d_mm);
  } else {  // Rx(alpha) Tx(a) Rz(theta) Tz(d)
    link.linear() << ct, -st, T(0), st * ca, ct * ca, T(-sa), st * sa, ct * sa, T(ca);
    link.translation() << T(joint.a_mm), T(-sa * joint.d_mm), T(ca * joint.d_mm);
  }
  return link;
}

/// T_base_flange at `joints` = q + delta (rad). `joints.size()` must equal the joint count.
template <typename T>
Isometry3<T> flange_pose(const RobotModel& model, std::span<const T> joints) {
  assert(static_cast<int>(joints.size()) == model.joint_count());
  Isometry3<T> T_base_link = cast_isometry<T>(model.T_base_link0);
  for (std::size_t i = 0; i < model.joints.size(); ++i) {
    const JointDh& joint = model.joints[i];
    T_base_link = T_base_link * link_transform<T>(model.convention, joint, joints[i] + T(joint.theta_offset_rad));
  }
  return T_base_link * cast_isometry<T>(model.T_linkN_flange);
}

/// T_base_flange at readings `q` with zero offsets `delta` (both rad).
Eigen::Isometry3d flange_pose(const RobotModel& model, const Eigen::VectorXd& q,
                              const Eigen::VectorXd& delta);

/// T_base_flange at readings `q` with no offsets: what the controller believes.
Eigen::Isometry3d flange_pose(const RobotModel& model, const Eigen::VectorXd& q);

/// The frames T_base_link_i for i = 0..N (N+1 frames, link 0 = T_base_link0)
/// at `joints` = q + delta; the flange is T_base_link_N * T_linkN_flange.
std::vector<Eigen::Isometry3d> link_frames(const RobotModel& model, const Eigen::VectorXd& joints);

/// The same into `frames` (resized to N+1), whose storage a caller that
/// evaluates many times keeps from call to call.
void link_frames(const RobotModel& model, const Eigen::VectorXd& joints, std::vector<Eigen::Isometry3d>& frames);

}  // namespace pointcal::kinematics
