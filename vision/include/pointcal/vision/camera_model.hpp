#pragma once
/// The wrist camera (CONTRACT.md §3): pinhole intrinsics with OpenCV's
/// plumb-bob distortion, and the hand-eye transform T_flange_camera.
/// Camera frame: OpenCV's optical frame (z forward, x right, y down); pixel
/// (0, 0) is the centre of the top-left pixel.

#include <array>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointcal::vision {

struct CameraModel {
  int width_px = 0;
  int height_px = 0;
  double fx_px = 0.0;
  double fy_px = 0.0;
  double cx_px = 0.0;
  double cy_px = 0.0;
  std::array<double, 5> distortion{};  ///< k1, k2, p1, p2, k3
  Eigen::Isometry3d T_flange_camera = Eigen::Isometry3d::Identity();
};

}  // namespace pointcal::vision
