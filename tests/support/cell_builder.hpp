#pragma once
// The default cell built in code, for the tests and the benchmarks (which
// must not depend on the YAML readers): the dual-PSD V fixture of
// data/fixtures/dual-psd.yaml, the default laser, the fixture's pose in front
// of the IRB 120, and the servo tests' cell (those plus a wrist camera tilted
// toward the beam so it sees the spot at working distance). Units mm, rad;
// T_a_b maps frame b to frame a.
#include <cmath>

#include <Eigen/Geometry>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/transform.hpp"
#include "pointcal/servo/cell_model.hpp"
#include "test_robots.hpp"

namespace pointcal::test {

/// data/fixtures/dual-psd.yaml: PSD1 at x = -40 mm tilted +45° about fixture
/// y, PSD2 at +40 mm tilted -45°, both 20 mm up, 10 x 10 mm, reflectance 0.3,
/// drawing tolerance 0.1 mm / 5 mrad; four 24 mm tag36h11 tags (ids 0-3) at
/// (±80, ±50, 0); targets A = [PSD1, PSD2], B = [PSD2, PSD1], P = [PSD1].
inline kinematics::Fixture dual_psd_fixture() {
  kinematics::Fixture f;
  f.name = "dual-PSD V fixture";
  const double tilt = M_PI / 4;
  for (int k = 0; k < 2; ++k) {
    kinematics::Psd p;
    p.id = k == 0 ? "PSD1" : "PSD2";
    p.T_fixture_psd = Eigen::Isometry3d::Identity();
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

/// The default laser: origin (0, 40, 30) mm in the flange, along flange z,
/// mount tolerance 0.5 mm / 5 mrad.
inline kinematics::LaserBeam default_laser() {
  kinematics::LaserBeam laser;
  laser.origin_flange_mm = Eigen::Vector3d(0, 40, 30);
  laser.direction_flange = Eigen::Vector3d::UnitZ();
  laser.tolerance = kinematics::MountTolerance{0.5, 0.005};
  return laser;
}

/// The fixture in front of the IRB 120, z up, slightly yawed and tilted
/// (built through a quaternion, as the aligned-pose generator always did).
inline Eigen::Isometry3d default_T_base_fixture() {
  const Eigen::Quaterniond q = Eigen::AngleAxisd(0.05, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX());
  return kinematics::make_isometry(Eigen::Vector3d(380, 10, 150), q);
}

/// The servo tests' cell: the IRB 120, dual_psd_fixture(), default_laser()
/// and a 1280 x 1024 camera 45 mm beside the laser, tilted 0.45 rad toward it.
inline servo::CellModel servo_cell() {
  servo::CellModel cell;
  cell.robot = irb120();
  cell.laser = default_laser();
  cell.camera.width_px = 1280;
  cell.camera.height_px = 1024;
  cell.camera.fx_px = cell.camera.fy_px = 1100;
  cell.camera.cx_px = 639.5;
  cell.camera.cy_px = 511.5;
  cell.camera.T_flange_camera.translation() = Eigen::Vector3d(0, -45, 20);
  cell.camera.T_flange_camera.linear() = Eigen::AngleAxisd(-0.45, Eigen::Vector3d::UnitX()).toRotationMatrix();
  cell.fixture = dual_psd_fixture();
  return cell;
}

/// default_T_base_fixture()'s pose built from a rotation matrix (the servo
/// tests' numbers: the two differ in the last bit).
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
