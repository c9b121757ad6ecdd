#include "pointcal/servo/coarse_alignment.hpp"

#include <algorithm>
#include <cmath>

#include "pointcal/vision/camera_geometry.hpp"

namespace pointcal::servo {

FineAlignmentOptions coarse_controller_options(const FineAlignmentOptions& fine, const CoarseOptions& coarse,
                                               double max_servo_step_rad) {
  FineAlignmentOptions o = fine;
  o.stage = AlignmentStage::coarse;
  o.adaptive = false;
  o.gain = coarse.gain;
  o.max_joint_step_rad = std::min(coarse.max_joint_step_rad, max_servo_step_rad * (1 - 1e-9));
  o.max_iterations = coarse.max_iterations;
  return o;
}

std::optional<Eigen::Vector2d> spot_reading_on_psd(const vision::CameraModel& camera,
                                                   const Eigen::Isometry3d& T_camera_fixture,
                                                   const kinematics::Psd& psd, const Eigen::Vector2d& spot_px,
                                                   const Eigen::Vector3d& beam_direction_fixture,
                                                   double housing_margin_mm) {
  const auto on_psd = vision::pixel_on_plane_fixture(camera, T_camera_fixture, spot_px, psd.T_fixture_psd);
  const Eigen::Isometry3d T_psd_fixture = psd.T_fixture_psd.inverse();
  if (on_psd) {
    const Eigen::Vector3d local = T_psd_fixture * *on_psd;
    if (std::abs(local.x()) <= 0.5 * psd.active_size_mm.x() + housing_margin_mm &&
        std::abs(local.y()) <= 0.5 * psd.active_size_mm.y() + housing_margin_mm)
      return Eigen::Vector2d(local.x(), local.y());
  }
  const auto on_plate = vision::pixel_on_plane_fixture(camera, T_camera_fixture, spot_px);
  if (!on_plate) return std::nullopt;
  // The beam through the plate point, followed back to the PSD plane.
  const Eigen::Vector3d n = psd.T_fixture_psd.linear().col(2);
  const Eigen::Vector3d u = beam_direction_fixture.normalized();
  const double denom = n.dot(u);
  if (std::abs(denom) < 1e-9) return std::nullopt;
  const double t = n.dot(psd.T_fixture_psd.translation() - *on_plate) / denom;
  const Eigen::Vector3d local = T_psd_fixture * (*on_plate + t * u);
  return Eigen::Vector2d(local.x(), local.y());
}

}  // namespace pointcal::servo
