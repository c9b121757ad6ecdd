#pragma once
// The three reference arms, built in code so kinematics tests do not depend
// on the YAML reader (the same tables as data/robots/*.yaml).
#include <cmath>

#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::test {

inline kinematics::RobotModel irb120() {
  using kinematics::JointDh;
  kinematics::RobotModel r;
  r.name = "ABB IRB 120";
  const double h = M_PI / 2, deg = M_PI / 180;
  r.joints = {JointDh{290, 0, -h, 0, -165 * deg, 165 * deg},   JointDh{0, 270, 0, -h, -110 * deg, 110 * deg},
              JointDh{0, 70, -h, 0, -90 * deg, 70 * deg},      JointDh{302, 0, h, 0, -160 * deg, 160 * deg},
              JointDh{0, 0, -h, 0, -120 * deg, 120 * deg},     JointDh{72, 0, 0, 0, -400 * deg, 400 * deg}};
  r.T_linkN_flange.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return r;
}

inline kinematics::RobotModel ur5() {
  using kinematics::JointDh;
  kinematics::RobotModel r;
  r.name = "UR5";
  const double h = M_PI / 2, l = 2 * M_PI;
  r.joints = {JointDh{89.159, 0, h, 0, -l, l}, JointDh{0, -425, 0, 0, -l, l}, JointDh{0, -392.25, 0, 0, -l, l},
              JointDh{109.15, 0, h, 0, -l, l}, JointDh{94.65, 0, -h, 0, -l, l}, JointDh{82.3, 0, 0, 0, -l, l}};
  return r;
}

inline kinematics::RobotModel puma560_mdh() {
  using kinematics::JointDh;
  kinematics::RobotModel r;
  r.name = "PUMA 560 (mdh)";
  r.convention = kinematics::DhConvention::modified;
  const double h = M_PI / 2, deg = M_PI / 180;
  r.joints = {JointDh{0, 0, 0, 0, -160 * deg, 160 * deg},          JointDh{243.5, 0, -h, 0, -225 * deg, 45 * deg},
              JointDh{-93.4, 431.8, 0, 0, -45 * deg, 225 * deg},    JointDh{433.1, -20.3, h, 0, -110 * deg, 170 * deg},
              JointDh{0, 0, -h, 0, -100 * deg, 100 * deg},          JointDh{0, 0, h, 0, -266 * deg, 266 * deg}};
  return r;
}

}  // namespace pointcal::test
