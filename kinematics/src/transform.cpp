#include "pointcal/kinematics/transform.hpp"

#include <cmath>

namespace pointcal::kinematics {

Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);  // Eigen's conversion is stable near 0 and pi
  return aa.angle() * aa.axis();
}

Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& rotation_vector_rad) {
  const double angle = rotation_vector_rad.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotation_vector_rad / angle).toRotationMatrix();
}

Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy_rad) {
  return (Eigen::AngleAxisd(rpy_rad.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rpy_rad.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy_rad.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

// Yaw first (any value where the x column is vertical), then
// Ry(pitch) Rx(roll) = Rz(-yaw) R read from its best-conditioned entries.
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R) {
  const double yaw = std::hypot(R(0, 0), R(1, 0)) > 1e-12 ? std::atan2(R(1, 0), R(0, 0)) : 0.0;
  const Eigen::Matrix3d M = Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R;
  return {std::atan2(-M(1, 2), M(1, 1)), std::atan2(-M(2, 0), M(0, 0)), yaw};
}

}  // namespace pointcal::kinematics
