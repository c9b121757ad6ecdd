#pragma once
/// The session's poses chosen by what they will determine (issue 8): every
/// feasible candidate of the servo's planning space (targets, distances
/// along the beam, rolls, IK branches, cone directions for one-PSD targets,
/// with the planner's limit, clearance and camera checks), then the greedy
/// D-optimal choice of solver::select_by_observability with the calibration
/// job's model (free laser mount and PSD geometry where tolerances are
/// given), then a nearest-neighbour tour from the reference joints.
///
/// Lives in app/ because it needs both servo's planner and the solver.

#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/servo/cell_model.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/servo/record.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/observability.hpp"

namespace pointcal::app {

/// Every pose of the planning space that passes the planner's checks, per
/// target (options.poses_per_target and default_poses_per_target ignored;
/// a target is left out when its count in `options` is 0).
std::vector<servo::PlannedPose> candidate_poses(const servo::CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                                const Eigen::VectorXd& q_reference,
                                                const servo::PosePlanOptions& options);

/// Records standing for aligned poses (readings 0 on the target's chain).
std::vector<servo::Record> aligned_stand_ins(const servo::CellModel& model, const std::vector<servo::PlannedPose>& poses);

/// options.poses_per_target (default_poses_per_target for the rest) poses
/// chosen by observability; `predicted` gets their predicted uncertainty.
/// Plan messages say when a target has fewer candidates than asked.
servo::PosePlan plan_poses_by_observability(const servo::CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                            const Eigen::VectorXd& q_reference, const servo::PosePlanOptions& options,
                                            const servo::HardwareNoise& noise, const solver::SolverOptions& solver,
                                            solver::PredictedUncertainty* predicted = nullptr);

}  // namespace pointcal::app
