#include "pointcal/kinematics/forward_kinematics.hpp"

#include <stdexcept>
#include <string>

namespace pointcal::kinematics {
namespace {
void require_size(const RobotModel& model, Eigen::Index size, const char* what) {
  if (size != model.joint_count()) {
    throw std::invalid_argument(std::string(what) + " has " + std::to_string(size) + " values, robot '" +
                                model.name + "' has " + std::to_string(model.joint_count()) + " joints");
  }
}
}  // namespace

Eigen::Isometry3d flange_pose(const RobotModel& model, const Eigen::VectorXd& q, const Eigen::VectorXd& delta) {
  require_size(model, q.size(), "joint readings");
  require_size(model, delta.size(), "joint offsets");
  const Eigen::VectorXd joints = q + delta;
  return flange_pose<double>(model, std::span<const double>(joints.data(), joints.size()));
}

Eigen::Isometry3d flange_pose(const RobotModel& model, const Eigen::VectorXd& q) {
  require_size(model, q.size(), "joint readings");
  return flange_pose<double>(model, std::span<const double>(q.data(), q.size()));
}

std::vector<Eigen::Isometry3d> link_frames(const RobotModel& model, const Eigen::VectorXd& joints) {
  std::vector<Eigen::Isometry3d> frames;
  link_frames(model, joints, frames);
  return frames;
}

void link_frames(const RobotModel& model, const Eigen::VectorXd& joints, std::vector<Eigen::Isometry3d>& frames) {
  require_size(model, joints.size(), "joint values");
  frames.resize(model.joints.size() + 1);
  frames[0] = model.T_base_link0;
  for (std::size_t i = 0; i < model.joints.size(); ++i) {
    const JointDh& joint = model.joints[i];
    frames[i + 1] = frames[i] * link_transform<double>(model.convention, joint,
                                                       joints[static_cast<Eigen::Index>(i)] + joint.theta_offset_rad);
  }
}

}  // namespace pointcal::kinematics
