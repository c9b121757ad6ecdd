#include "pointcal/vision/camera_geometry.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <ceres/jet.h>

namespace pointcal::vision {

void validate_camera(const CameraModel& camera) {
  auto fail = [](const std::string& what) { throw std::invalid_argument("camera model: " + what); };
  if (camera.width_px <= 0 || camera.height_px <= 0)
    fail("width and height must be positive, got " + std::to_string(camera.width_px) + " x " +
         std::to_string(camera.height_px));
  if (!(std::isfinite(camera.fx_px) && camera.fx_px > 0)) fail("fx must be finite and positive");
  if (!(std::isfinite(camera.fy_px) && camera.fy_px > 0)) fail("fy must be finite and positive");
  if (!std::isfinite(camera.cx_px) || !std::isfinite(camera.cy_px)) fail("cx, cy must be finite");
  for (std::size_t i = 0; i < camera.distortion.size(); ++i)
    if (!std::isfinite(camera.distortion[i])) fail("distortion[" + std::to_string(i) + "] is not finite");
}

std::optional<Eigen::Vector2d> project_fixture_point(const CameraModel& camera,
                                                     const Eigen::Isometry3d& T_camera_fixture,
                                                     const Eigen::Vector3d& p_fixture_mm) {
  const Eigen::Vector3d p_camera_mm = T_camera_fixture * p_fixture_mm;
  if (!(p_camera_mm.z() > 0)) return std::nullopt;
  return project_camera_point(camera, p_camera_mm);
}

Eigen::Vector2d normalized_from_pixel(const CameraModel& camera, const Eigen::Vector2d& pixel) {
  using Jet = ceres::Jet<double, 2>;
  const Eigen::Vector2d target((pixel.x() - camera.cx_px) / camera.fx_px, (pixel.y() - camera.cy_px) / camera.fy_px);
  Eigen::Vector2d xy = target;  // the distortion is a perturbation of the identity
  for (int iteration = 0; iteration < 50; ++iteration) {
    const Eigen::Matrix<Jet, 2, 1> xy_jet(Jet(xy.x(), 0), Jet(xy.y(), 1));
    const Eigen::Matrix<Jet, 2, 1> d = distort_normalized(camera, xy_jet);
    const Eigen::Vector2d residual(d.x().a - target.x(), d.y().a - target.y());
    if (residual.norm() < 1e-14) return xy;
    Eigen::Matrix2d J;
    J.row(0) = d.x().v.transpose();
    J.row(1) = d.y().v.transpose();
    if (std::abs(J.determinant()) < 1e-12) break;
    xy -= J.inverse() * residual;
    if (!xy.allFinite()) break;
  }
  throw std::runtime_error("undistortion did not converge for pixel (" + std::to_string(pixel.x()) + ", " +
                           std::to_string(pixel.y()) + "): outside the distortion model's valid range");
}

Eigen::Vector2d undistort_pixel(const CameraModel& camera, const Eigen::Vector2d& pixel) {
  const Eigen::Vector2d xy = normalized_from_pixel(camera, pixel);
  return {camera.fx_px * xy.x() + camera.cx_px, camera.fy_px * xy.y() + camera.cy_px};
}

Eigen::Vector3d pixel_ray_camera(const CameraModel& camera, const Eigen::Vector2d& pixel) {
  const Eigen::Vector2d xy = normalized_from_pixel(camera, pixel);
  return Eigen::Vector3d(xy.x(), xy.y(), 1.0).normalized();
}

std::optional<Eigen::Vector3d> intersect_ray_plane(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction,
                                                   const Eigen::Vector3d& plane_point,
                                                   const Eigen::Vector3d& plane_normal) {
  const Eigen::Vector3d n = plane_normal.normalized();
  const Eigen::Vector3d u = direction.normalized();
  const double cos_incidence = u.dot(n);
  if (std::abs(cos_incidence) < 1e-9) return std::nullopt;
  const double s = (plane_point - origin).dot(n) / cos_incidence;
  if (!(s > 0)) return std::nullopt;
  return origin + s * u;
}

std::optional<Eigen::Vector3d> pixel_on_plane_fixture(const CameraModel& camera,
                                                      const Eigen::Isometry3d& T_camera_fixture,
                                                      const Eigen::Vector2d& pixel,
                                                      const Eigen::Isometry3d& T_fixture_plane) {
  // Work in the fixture frame: the camera centre and the ray, then the plane.
  const Eigen::Isometry3d T_fixture_camera = T_camera_fixture.inverse();
  const Eigen::Vector3d origin = T_fixture_camera.translation();
  const Eigen::Vector3d direction = T_fixture_camera.linear() * pixel_ray_camera(camera, pixel);
  return intersect_ray_plane(origin, direction, T_fixture_plane.translation(), T_fixture_plane.linear().col(2));
}

}  // namespace pointcal::vision
