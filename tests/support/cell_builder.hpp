#pragma once
// The servo tests' cell, built in code: the IRB 120, the dual-PSD V fixture
// with its four tags, the default laser and a wrist camera beside it tilted
// toward the beam so it sees the spot at working distance.
#include <cmath>

#include <Eigen/Geometry>

#include "pointcal/servo/cell_model.hpp"
#include "test_robots.hpp"

namespace pointcal::test {

inline kinematics::Fixture servo_dual_psd_fixture() {
  kinematics::Fixture f;
  f.name = "dual-PSD V fixture";
  const double tilt = M_PI / 4;
  for (int k = 0; k < 2; ++k) {
    kinematics::Psd p;
    p.id = k == 0 ? "PSD1" : "PSD2";
    p.T_fixture_psd.translation() = Eigen::Vector3d(k == 0 ? -40 : 40, 0, 20);
    p.T_fixture_psd.linear() = Eigen::AngleAxisd(k == 0 ? tilt : -tilt, Eigen::Vector3d::UnitY()).toRotationMatrix();
    p.active_size_mm = Eigen::Vector2d(10, 10);
    p.reflectance = 0.3;
    p.tolerance = kinematics::MountTolerance{0.1, 0.005};
    f.psds.push_back(p);
  }
  const double xy[4][2] = {{-80, -50}, {80, -50}, {80, 50}, {-80, 50}};
  for (int id = 0; id < 4; ++id) {
    kinematics::FixtureTag t;
    t.id = id;
    t.size_mm = 24;
    t.T_fixture_tag.translation() = Eigen::Vector3d(xy[id][0], xy[id][1], 0);
    f.tags.push_back(t);
  }
  f.targets = {{"A", {"PSD1", "PSD2"}}, {"B", {"PSD2", "PSD1"}}, {"P", {"PSD1"}}};
  return f;
}

inline servo::CellModel servo_cell() {
  servo::CellModel cell;
  cell.robot = irb120();
  cell.laser.origin_flange_mm = Eigen::Vector3d(0, 40, 30);
  cell.laser.direction_flange = Eigen::Vector3d::UnitZ();
  cell.laser.tolerance = kinematics::MountTolerance{0.5, 0.005};
  cell.camera.width_px = 1280;
  cell.camera.height_px = 1024;
  cell.camera.fx_px = cell.camera.fy_px = 1100;
  cell.camera.cx_px = 639.5;
  cell.camera.cy_px = 511.5;
  cell.camera.T_flange_camera.translation() = Eigen::Vector3d(0, -45, 20);
  cell.camera.T_flange_camera.linear() = Eigen::AngleAxisd(-0.45, Eigen::Vector3d::UnitX()).toRotationMatrix();
  cell.fixture = servo_dual_psd_fixture();
  return cell;
}

/// The fixture in front of the IRB 120, z up, slightly yawed and tilted.
inline Eigen::Isometry3d servo_T_base_fixture() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(380, 10, 150);
  return T;
}

/// Joints from which the camera looks down at the plate from about 300 mm.
inline Eigen::VectorXd servo_view_joints() {
  Eigen::VectorXd q(6);
  q << 0.03, 0.05, 0.10, 0.0, 1.30, 0.0;
  return q;
}

}  // namespace pointcal::test
