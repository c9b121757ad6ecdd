#pragma once
// An independent forward kinematics of the Franka Panda straight from the
// joint origins of MUKCa's panda.urdf (/work/shared/real/mukca/urdf, MIT;
// the numbers below are that file's <origin xyz rpy> and <axis>, metres
// converted to mm), evaluated as URDF defines it: per joint
// T_parent_child = Trans(xyz) * Rz(yaw) Ry(pitch) Rx(roll) * Rot(axis, q).
// It shares nothing with pointcal's DH code: it checks data/robots/panda-mdh.yaml
// and scores the real recordings (README's metric) without the solver's model.
#include <array>
#include <cmath>
#include <vector>

#include <Eigen/Geometry>

namespace pointcal::test {

struct UrdfOrigin {
  Eigen::Vector3d xyz_mm;
  Eigen::Vector3d rpy_rad;
  bool revolute;  // about local z (every Panda joint's axis is 0 0 1)
};

inline const std::vector<UrdfOrigin>& panda_urdf_origins() {
  constexpr double h = 1.5707963267948966;
  static const std::vector<UrdfOrigin> origins{
      {{0, 0, 333.0}, {0, 0, 0}, true},         // panda_joint1
      {{0, 0, 0}, {-h, 0, 0}, true},            // panda_joint2
      {{0, -316.0, 0}, {h, 0, 0}, true},        // panda_joint3
      {{82.5, 0, 0}, {h, 0, 0}, true},          // panda_joint4
      {{-82.5, 384.0, 0}, {-h, 0, 0}, true},    // panda_joint5
      {{0, 0, 0}, {h, 0, 0}, true},             // panda_joint6
      {{88.0, 0, 0}, {h, 0, 0}, true},          // panda_joint7
      {{0, 0, 107.0}, {0, 0, 0}, false},        // panda_joint8 (fixed)
      {{0, 0, 0}, {0, 0, -0.7853981633974483}, false},  // panda_hand_joint
      {{0, 0, 103.4}, {0, 0, 0}, false},        // panda_hand_tcp_joint
      {{0.07773732033005863, -0.04214022515884392, 30.128297908475325}, {0, 0, 0}, false},  // ball_joint
  };
  return origins;
}

/// T_panda_link0_ball_link at joint angles `theta` (7, rad), mm.
inline Eigen::Isometry3d panda_urdf_ball_link(const Eigen::VectorXd& theta) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  int joint = 0;
  for (const UrdfOrigin& o : panda_urdf_origins()) {
    Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
    step.translation() = o.xyz_mm;
    step.linear() = (Eigen::AngleAxisd(o.rpy_rad.z(), Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(o.rpy_rad.y(), Eigen::Vector3d::UnitY()) *
                     Eigen::AngleAxisd(o.rpy_rad.x(), Eigen::Vector3d::UnitX())).toRotationMatrix();
    T = T * step;
    if (o.revolute) T = T * Eigen::AngleAxisd(theta[joint++], Eigen::Vector3d::UnitZ());
  }
  return T;
}

/// The README's score of one placement: per socket the mean distance of the
/// balls from their own mean, posture-weighted over the sockets (mm), and
/// |distance between the first two socket means - nominal| (mm).
struct PlacementScore {
  double consistency_mm = 0.0;
  double distance_error_mm = 0.0;
};

inline PlacementScore score_placement(const std::vector<std::vector<Eigen::Vector3d>>& balls_per_socket,
                                      double nominal_distance_mm) {
  PlacementScore score;
  std::vector<Eigen::Vector3d> means;
  std::size_t total = 0;
  for (const auto& balls : balls_per_socket) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& b : balls) mean += b;
    mean /= static_cast<double>(balls.size());
    means.push_back(mean);
    for (const auto& b : balls) score.consistency_mm += (b - mean).norm();
    total += balls.size();
  }
  score.consistency_mm /= static_cast<double>(total);
  if (means.size() >= 2) score.distance_error_mm = std::abs((means[0] - means[1]).norm() - nominal_distance_mm);
  return score;
}

}  // namespace pointcal::test
