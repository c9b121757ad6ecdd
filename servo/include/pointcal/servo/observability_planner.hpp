#pragma once
/// The session's poses chosen by what they will determine (issue 8): every
/// feasible candidate of the servo's planning space (targets, distances
/// along the beam, rolls, IK branches, cone directions for one-PSD targets,
/// with the planner's limit, clearance and camera checks), then the greedy
/// D-optimal choice of solver::select_by_observability with the caller's
/// model of the calibration (ObservabilityModel: free laser mount and PSD
/// geometry where tolerances are given, the origin errors for the full
/// model), then a nearest-neighbour tour from the reference joints.
///
/// The servo's planner and the solver's model together: the servo sits
/// above the solver (docs/ARCHITECTURE.md section 3).

#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/records/record.hpp"
#include "pointcal/servo/cell_model.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/observability.hpp"

namespace pointcal::servo {

/// Every pose of the planning space that passes the planner's checks, per
/// target (options.poses_per_target and default_poses_per_target ignored;
/// a target is left out when its count in `options` is 0).
std::vector<PlannedPose> candidate_poses(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                         const Eigen::VectorXd& q_reference, const PosePlanOptions& options);

/// Records standing for aligned poses (readings 0 on the target's chain).
std::vector<records::Record> aligned_stand_ins(const CellModel& model, const std::vector<PlannedPose>& poses);

/// The calibration's model the poses are chosen for: the solver's options
/// (full_model: the origin errors too) and, for the full model, the priors
/// of the origin errors as the calibration will use them.
struct ObservabilityModel {
  solver::SolverOptions solver;
  /// The full model's priors of the origin errors; absent: none, so that
  /// only what the records alone determine counts. Pass the calibration's
  /// (the job's defaults: app::CalibrationJobOptions, 1 mm and 5 mrad) to
  /// plan for the fit calibrate will make.
  std::optional<double> link_tolerance_mm;
  std::optional<double> link_tolerance_rad;
};

/// options.poses_per_target (default_poses_per_target for the rest) poses
/// chosen by observability; `predicted` gets their predicted uncertainty.
/// Plan messages say when a target has fewer candidates than asked.
PosePlan plan_poses_by_observability(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                     const Eigen::VectorXd& q_reference, const PosePlanOptions& options,
                                     const records::HardwareNoise& noise, const ObservabilityModel& estimated,
                                     solver::PredictedUncertainty* predicted = nullptr);

}  // namespace pointcal::servo
