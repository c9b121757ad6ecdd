#pragma once
// Shared pieces of the sim tests: the default dual-PSD drawing and a wrist
// camera, built in code so the tests do not depend on the YAML readers.
#include <cmath>

#include <Eigen/Geometry>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::test {

/// data/fixtures/dual-psd.yaml: PSD1 at x = -40 tilted +45° about y, PSD2 at +40 tilted -45°, 4 tags.
inline kinematics::Fixture dual_psd_fixture() {
  kinematics::Fixture f;
  f.name = "dual-PSD V fixture";
  const double s = M_PI / 4;
  for (int k = 0; k < 2; ++k) {
    kinematics::Psd p;
    p.id = k == 0 ? "PSD1" : "PSD2";
    p.T_fixture_psd = Eigen::Isometry3d::Identity();
    p.T_fixture_psd.translation() = Eigen::Vector3d(k == 0 ? -40 : 40, 0, 20);
    p.T_fixture_psd.linear() = Eigen::AngleAxisd(k == 0 ? s : -s, Eigen::Vector3d::UnitY()).toRotationMatrix();
    p.active_size_mm = Eigen::Vector2d(10, 10);
    p.reflectance = 0.3;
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
