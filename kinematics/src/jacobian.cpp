#include "pointcal/kinematics/jacobian.hpp"

#include <stdexcept>
#include <string>

#include "pointcal/kinematics/forward_kinematics.hpp"

namespace pointcal::kinematics {
namespace {
// Axis (unit) and a point of joint i's rotation axis, in the base frame.
// Standard DH turns joint i about z of frame i-1; modified DH about z of
// frame i, whose origin lies after Rx(alpha) Tx(a) but before Rz(theta) Tz(d),
// so the axis point is frame i's origin minus d along z (any axis point will do).
void joint_axis(const RobotModel& model, const std::vector<Eigen::Isometry3d>& frames, std::size_t i,
                Eigen::Vector3d& axis, Eigen::Vector3d& point) {
  if (model.convention == DhConvention::standard) {
    axis = frames[i].linear().col(2);
    point = frames[i].translation();
  } else if (model.convention == DhConvention::general) {
    // Rot(axis, theta) leaves its axis and the joint frame's origin in place.
    axis = frames[i + 1].linear() * model.joints[i].axis;
    point = frames[i + 1].translation();
  } else {
    axis = frames[i + 1].linear().col(2);
    point = frames[i + 1].translation();
  }
}
}  // namespace

Matrix6X geometric_jacobian(const RobotModel& model, const Eigen::VectorXd& joints) {
  Matrix6X J;
  geometric_jacobian(model, link_frames(model, joints), J);
  return J;
}

void geometric_jacobian(const RobotModel& model, const std::vector<Eigen::Isometry3d>& frames, Matrix6X& J) {
  if (frames.size() != model.joints.size() + 1)
    throw std::invalid_argument("geometric Jacobian: " + std::to_string(frames.size()) + " link frames for " +
                                std::to_string(model.joint_count()) + " joints (link_frames gives one more)");
  const Eigen::Vector3d p_flange = (frames.back() * model.T_linkN_flange).translation();
  J.resize(6, model.joint_count());
  for (std::size_t i = 0; i < model.joints.size(); ++i) {
    Eigen::Vector3d z, o;
    joint_axis(model, frames, i, z, o);
    J.block<3, 1>(0, static_cast<Eigen::Index>(i)) = z.cross(p_flange - o);
    J.block<3, 1>(3, static_cast<Eigen::Index>(i)) = z;
  }
}

std::vector<Eigen::Matrix4d> flange_pose_derivatives(const RobotModel& model, const Eigen::VectorXd& joints) {
  const std::vector<Eigen::Isometry3d> frames = link_frames(model, joints);
  const Eigen::Matrix4d T_base_flange = (frames.back() * model.T_linkN_flange).matrix();
  std::vector<Eigen::Matrix4d> derivatives;
  derivatives.reserve(model.joints.size());
  for (std::size_t i = 0; i < model.joints.size(); ++i) {
    Eigen::Vector3d z, o;
    joint_axis(model, frames, i, z, o);
    // Twist of a unit rotation about the axis through o: omega = z, v = o x z.
    Eigen::Matrix4d hat = Eigen::Matrix4d::Zero();
    hat.block<3, 3>(0, 0) << 0, -z.z(), z.y(), z.z(), 0, -z.x(), -z.y(), z.x(), 0;
    hat.block<3, 1>(0, 3) = o.cross(z);
    derivatives.push_back(hat * T_base_flange);
  }
  return derivatives;
}

}  // namespace pointcal::kinematics
