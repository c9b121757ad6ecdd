#pragma once
// Shared pieces of the sim tests: a wrist camera and its view of the
// fixture, built in code so the tests do not depend on the YAML readers (the
// fixture itself: support/cell_builder.hpp).
#include <cmath>

#include <Eigen/Geometry>

#include "cell_builder.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::test {

/// A 1280 x 1024 camera with noticeable plumb-bob distortion.
inline vision::CameraModel wrist_camera() {
  vision::CameraModel c;
  c.width_px = 1280;
  c.height_px = 1024;
  c.fx_px = 1100;
  c.fy_px = 1105;
  c.cx_px = 641.3;
  c.cy_px = 509.8;
  c.distortion = {-0.12, 0.09, 0.0007, -0.0004, -0.02};
  return c;
}

/// The camera `height_mm` from the fixture looking down, turned by
/// `yaw_rad` about its axis and tipped by `tilt_rad`, so no tag is axis-aligned.
inline Eigen::Isometry3d camera_above_fixture(double height_mm, double yaw_rad, double tilt_rad,
                                              const Eigen::Vector2d& offset_mm = Eigen::Vector2d(12, -7)) {
  Eigen::Isometry3d T_fixture_camera = Eigen::Isometry3d::Identity();
  T_fixture_camera.linear() = (Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) *
                               Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                               Eigen::AngleAxisd(tilt_rad, Eigen::Vector3d::UnitX()))
                                  .toRotationMatrix();
  // Aim the optical axis at `offset_mm` on the plate from `height_mm` away.
  T_fixture_camera.translation() =
      Eigen::Vector3d(offset_mm.x(), offset_mm.y(), 0) - height_mm * T_fixture_camera.linear().col(2);
  return T_fixture_camera.inverse();
}

}  // namespace pointcal::test
