#pragma once
/// Camera geometry on a CameraModel (CONTRACT.md §1, §3): projection with
/// OpenCV's plumb-bob distortion, undistortion, back-projection of a pixel
/// to a ray and intersection of that ray with a plane.
/// Pixels: (0, 0) is the centre of the top-left pixel, u right, v down.
/// Camera frame: OpenCV's optical frame (z forward, x right, y down), mm.

#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/vision/camera_model.hpp"

namespace pointcal::vision {

/// Throws std::invalid_argument naming the field when the model is unusable
/// (non-positive size or focal length, non-finite value).
void validate_camera(const CameraModel& camera);

/// Applies the plumb-bob distortion (k1, k2, p1, p2, k3) to ideal normalised
/// image coordinates (x/z, y/z). Templated so Ceres can differentiate through it.
template <typename T>
Eigen::Matrix<T, 2, 1> distort_normalized(const CameraModel& camera, const Eigen::Matrix<T, 2, 1>& xy) {
  const auto& d = camera.distortion;
  const T x = xy.x(), y = xy.y();
  const T r2 = x * x + y * y;
  const T radial = T(1) + r2 * (T(d[0]) + r2 * (T(d[1]) + r2 * T(d[4])));
  const T xd = x * radial + T(2 * d[2]) * x * y + T(d[3]) * (r2 + T(2) * x * x);
  const T yd = y * radial + T(d[2]) * (r2 + T(2) * y * y) + T(2 * d[3]) * x * y;
  return {xd, yd};
}

/// Pixel of a point given in the camera frame (mm). Precondition: z > 0
/// (the caller checks; a point behind the camera has no meaningful pixel).
template <typename T>
Eigen::Matrix<T, 2, 1> project_camera_point(const CameraModel& camera, const Eigen::Matrix<T, 3, 1>& p_camera_mm) {
  const Eigen::Matrix<T, 2, 1> xy(p_camera_mm.x() / p_camera_mm.z(), p_camera_mm.y() / p_camera_mm.z());
  const Eigen::Matrix<T, 2, 1> xd = distort_normalized(camera, xy);
  return {T(camera.fx_px) * xd.x() + T(camera.cx_px), T(camera.fy_px) * xd.y() + T(camera.cy_px)};
}

/// Pixel of a fixture-frame point seen from pose T_camera_fixture, or nullopt
/// when the point is not in front of the camera (z <= 0 in the camera frame).
std::optional<Eigen::Vector2d> project_fixture_point(const CameraModel& camera,
                                                     const Eigen::Isometry3d& T_camera_fixture,
                                                     const Eigen::Vector3d& p_fixture_mm);

/// Ideal (undistorted) normalised coordinates (x/z, y/z) of a pixel: inverts
/// distort_normalized by Newton's method. Throws std::runtime_error when it
/// does not converge (a pixel far outside the distortion model's valid range).
Eigen::Vector2d normalized_from_pixel(const CameraModel& camera, const Eigen::Vector2d& pixel);

/// The pixel an ideal pinhole camera with the same fx, fy, cx, cy would see.
Eigen::Vector2d undistort_pixel(const CameraModel& camera, const Eigen::Vector2d& pixel);

/// Unit direction, in the camera frame, of the ray through a pixel (z > 0).
Eigen::Vector3d pixel_ray_camera(const CameraModel& camera, const Eigen::Vector2d& pixel);

/// Where the ray origin + s * direction (s > 0) meets the plane through
/// plane_point with normal plane_normal (all in one frame); nullopt when the
/// ray is parallel to the plane (|cos| < 1e-9) or meets it behind the origin.
std::optional<Eigen::Vector3d> intersect_ray_plane(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                                   const Eigen::Vector3d& plane_point,
                                                   const Eigen::Vector3d& plane_normal);

/// Back-projects a pixel onto the plane z = 0 of frame `plane` (given as
/// T_fixture_plane; identity means the fixture plate itself) and returns the
/// point in the fixture frame, mm; nullopt when the ray misses the plane.
std::optional<Eigen::Vector3d> pixel_on_plane_fixture(const CameraModel& camera,
                                                      const Eigen::Isometry3d& T_camera_fixture,
                                                      const Eigen::Vector2d& pixel,
                                                      const Eigen::Isometry3d& T_fixture_plane =
                                                          Eigen::Isometry3d::Identity());

}  // namespace pointcal::vision
