#include "pointcal/kinematics/robot_model.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace pointcal::kinematics {

bool RobotModel::within_limits(const Eigen::VectorXd& q, double tolerance_rad) const {
  if (q.size() != joint_count()) return false;
  for (int i = 0; i < joint_count(); ++i) {
    if (!std::isfinite(q[i])) return false;
    if (q[i] < joints[i].min_rad - tolerance_rad || q[i] > joints[i].max_rad + tolerance_rad) return false;
  }
  return true;
}

void RobotModel::validate() const {
  if (joints.empty()) throw std::invalid_argument("robot '" + name + "': has no joints");
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const JointDh& j = joints[i];
    const std::string where = "robot '" + name + "': joint " + std::to_string(i + 1) + ": ";
    for (double v : {j.d_mm, j.a_mm, j.alpha_rad, j.theta_offset_rad, j.min_rad, j.max_rad}) {
      if (!std::isfinite(v)) throw std::invalid_argument(where + "non-finite parameter");
    }
    if (j.min_rad > j.max_rad) throw std::invalid_argument(where + "min > max");
  }
  if (!T_base_link0.matrix().allFinite() || !T_linkN_flange.matrix().allFinite()) {
    throw std::invalid_argument("robot '" + name + "': non-finite base or flange transform");
  }
}

RobotModel to_standard_dh(const RobotModel& model) {
  if (model.convention == DhConvention::standard) return model;
  RobotModel out = model;
  out.convention = DhConvention::standard;
  const std::size_t n = model.joints.size();
  if (n == 0) return out;
  // Prefix Rx(alpha_0) Tx(a_0) of the first modified link moves into the base.
  Eigen::Isometry3d prefix = Eigen::Isometry3d::Identity();
  prefix.linear() = Eigen::AngleAxisd(model.joints[0].alpha_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  prefix.translation() = prefix.linear() * Eigen::Vector3d(model.joints[0].a_mm, 0, 0);
  out.T_base_link0 = model.T_base_link0 * prefix;
  for (std::size_t i = 0; i < n; ++i) {
    out.joints[i].a_mm = (i + 1 < n) ? model.joints[i + 1].a_mm : 0.0;
    out.joints[i].alpha_rad = (i + 1 < n) ? model.joints[i + 1].alpha_rad : 0.0;
  }
  return out;
}

}  // namespace pointcal::kinematics
