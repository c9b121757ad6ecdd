#pragma once
/// Coarse alignment: image-based servoing on the laser spot until the first
/// PSD of the chain is lit. The spot comes from a laser on/off pair
/// (vision::find_laser_spot); it is back-projected onto the first PSD's
/// plane (or, off the PSD's housing, onto the plate) using T_camera_fixture
/// from the tags of the same frame, and carried along the model's beam
/// direction to the PSD plane. That gives a reading in the PSD's own frame,
/// in mm, measured by the camera alone (no hand-eye, no kinematics in it),
/// which the 2-row controller of fine_alignment.hpp drives to the centre.
///
/// Frames and units as CONTRACT.md §1: mm, rad, pixels.

#include <optional>
#include <string>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/servo/fine_alignment.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::servo {

struct CoarseOptions {
  int max_iterations = 8;          ///< servo steps before giving up
  double max_joint_step_rad = 0.05;
  double gain = 0.9;
  double housing_margin_mm = 3.0;  ///< the PSD's package around its active area (a spot there lies in its plane)
};

/// The controller of the coarse stage (AlignmentStage::coarse): `fine`'s
/// model settings (damping, rank tolerance, Broyden updates, null-space task,
/// joint-limit margin) with the coarse options' fixed gain, step limit and
/// iteration budget. The step stays strictly inside `max_servo_step_rad`, the
/// arm guard's limit on one servo move.
FineAlignmentOptions coarse_controller_options(const FineAlignmentOptions& fine, const CoarseOptions& coarse,
                                               double max_servo_step_rad);

/// Where the beam would cross `psd`'s plane, in the PSD frame (mm), from the
/// spot pixel: the pixel's ray meets the PSD plane (when within the housing)
/// or else the plate z = 0; from that point the line along
/// `beam_direction_fixture` is carried to the PSD plane. nullopt when the
/// rays miss. `T_camera_fixture` from the same frame's tags.
std::optional<Eigen::Vector2d> spot_reading_on_psd(const vision::CameraModel& camera,
                                                   const Eigen::Isometry3d& T_camera_fixture,
                                                   const kinematics::Psd& psd, const Eigen::Vector2d& spot_px,
                                                   const Eigen::Vector3d& beam_direction_fixture,
                                                   double housing_margin_mm = 3.0);

}  // namespace pointcal::servo
