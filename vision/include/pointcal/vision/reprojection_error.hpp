#pragma once
/// Ceres residual of one tag corner: the pixel of a fixture-frame point seen
/// through a pose, minus the detected pixel.

#include <ceres/autodiff_cost_function.h>
#include <ceres/rotation.h>

#include <Eigen/Core>

#include "pointcal/vision/camera_geometry.hpp"

namespace pointcal::vision {

/// Parameters: w (3, rad) and t (3, mm) with p_camera = Exp(w) * R_ref * p + t,
/// where R_ref is a fixed reference rotation (the current estimate), so that at
/// the solution w is a small camera-frame rotation perturbation.
/// Residual: projected minus observed pixel (2, px).
struct CornerReprojectionError {
  CornerReprojectionError(const CameraModel& camera, const Eigen::Vector3d& p_fixture_mm,
                          const Eigen::Vector2d& observed_px, const Eigen::Matrix3d& R_ref)
      : camera(camera), p_ref_mm(R_ref * p_fixture_mm), observed_px(observed_px) {}

  template <typename T> bool operator()(const T* w, const T* t, T* residual) const {
    const T p_ref[3] = {T(p_ref_mm.x()), T(p_ref_mm.y()), T(p_ref_mm.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(w, p_ref, p);
    const Eigen::Matrix<T, 3, 1> p_camera_mm(p[0] + t[0], p[1] + t[1], p[2] + t[2]);
    if (!(p_camera_mm.z() > T(0))) return false;  // behind the camera: no pixel
    const Eigen::Matrix<T, 2, 1> pixel = project_camera_point(camera, p_camera_mm);
    residual[0] = pixel.x() - T(observed_px.x());
    residual[1] = pixel.y() - T(observed_px.y());
    return true;
  }

  static ceres::CostFunction* Create(const CameraModel& camera, const Eigen::Vector3d& p_fixture_mm,
                                     const Eigen::Vector2d& observed_px, const Eigen::Matrix3d& R_ref) {
    return new ceres::AutoDiffCostFunction<CornerReprojectionError, 2, 3, 3>(
        new CornerReprojectionError(camera, p_fixture_mm, observed_px, R_ref));
  }

  CameraModel camera;
  Eigen::Vector3d p_ref_mm;
  Eigen::Vector2d observed_px;
};

}  // namespace pointcal::vision
