#pragma once
// Shared synthetic scenes for the vision tests: a camera like the default
// scenario's, a four-tag plate, and a camera pose looking down at it.
#include <cmath>

#include <Eigen/Geometry>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::test {

inline vision::CameraModel test_camera(bool with_distortion = true) {
  vision::CameraModel c;
  c.width_px = 1280;
  c.height_px = 1024;
  c.fx_px = 1100.0;
  c.fy_px = 1100.0;
  c.cx_px = 639.5;
  c.cy_px = 511.5;
  if (with_distortion) c.distortion = {-0.12, 0.05, 0.0007, -0.0004, -0.01};
  return c;
}

/// Four 24 mm tags at the corners of a 200 x 140 mm plate (ids 0..3), or
/// `raised` lifts tag 2 by 15 mm so the tag corners are not coplanar.
inline kinematics::Fixture four_tag_fixture(bool raised = false) {
  kinematics::Fixture f;
  f.name = "test plate";
  const double xy[4][2] = {{-80, -50}, {80, -50}, {80, 50}, {-80, 50}};
  for (int i = 0; i < 4; ++i) {
    kinematics::FixtureTag t;
    t.id = i;
    t.size_mm = 24.0;
    t.T_fixture_tag.translation() = Eigen::Vector3d(xy[i][0], xy[i][1], raised && i == 2 ? 15.0 : 0.0);
    if (i == 1) t.T_fixture_tag.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    f.tags.push_back(t);
  }
  return f;
}

/// The camera about `distance_mm` above the plate, looking down at it
/// (fixture z toward the camera), tilted so the view is not fronto-parallel.
inline Eigen::Isometry3d looking_down(double distance_mm = 300.0, double tilt_rad = 0.25, double yaw_rad = 0.4) {
  // Camera z (forward) along fixture -z: rotate by pi about x, then tilt and yaw.
  const Eigen::Matrix3d R_fixture_camera = (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                                            Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitY()) *
                                            Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()))
                                               .toRotationMatrix();
  Eigen::Isometry3d T_fixture_camera = Eigen::Isometry3d::Identity();
  T_fixture_camera.linear() = R_fixture_camera;
  // Put the camera on its own optical axis through a point near the plate centre.
  T_fixture_camera.translation() = Eigen::Vector3d(5.0, -3.0, 0.0) - distance_mm * R_fixture_camera.col(2);
  return T_fixture_camera.inverse();
}

}  // namespace pointcal::test
