#include "pointcal/app/session_options.hpp"

#include <algorithm>
#include <string>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/servo/observability_planner.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "pointcal/solver/link_errors.hpp"
#include "pointcal/solver/observability.hpp"

namespace pointcal::app {

servo::SessionOptions session_options_from_plan(const datasets::SessionPlan& session, const records::HardwareNoise& noise) {
  servo::SessionOptions options;
  options.view_joints = session.view_joints;
  for (const auto& [target, count] : session.poses_per_target) options.plan.poses_per_target[target] = count;
  options.plan.distance_min_mm = session.distance_range_mm.x();
  options.plan.distance_max_mm = session.distance_range_mm.y();
  options.plan.roll_min_rad = session.roll_range_rad.x();
  options.plan.roll_max_rad = session.roll_range_rad.y();
  options.noise = noise;
  if (session.cone_range_rad) {
    options.plan.cone_min_rad = session.cone_range_rad->x();
    options.plan.cone_max_rad = session.cone_range_rad->y();
  }
  if (session.fine_tolerance_mm) options.fine.tolerance_mm = *session.fine_tolerance_mm;
  const std::string planner = session.planner.empty() ? kDefaultPlanner : session.planner;
  if (planner == "observability") {
    const servo::PosePlanOptions plan = options.plan;
    servo::ObservabilityModel estimated;
    estimated.solver = default_job_solver_options();
    estimated.solver.full_model = session.model == "full";  // poses for the origin errors too
    if (estimated.solver.full_model) {  // with the calibration job's priors of the origin errors
      estimated.link_tolerance_mm = solver::kDefaultLinkToleranceMm;
      estimated.link_tolerance_rad = solver::kDefaultLinkToleranceRad;
    }
    options.planner = [plan, noise, estimated](const servo::CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                            const Eigen::VectorXd& q) {
      // Candidates that cannot identify the offsets together (a singular
      // information) leave nothing to rank: spread them and say so; the
      // calibration then reports what the records can identify.
      try {
        return servo::plan_poses_by_observability(model, T_base_fixture, q, plan, noise, estimated);
      } catch (const solver::SingularInformation& e) {
        servo::PosePlan spread = servo::plan_poses(model, T_base_fixture, q, plan);
        spread.messages.insert(spread.messages.begin(),
                               std::string("observability planner: ") + e.what() + "; poses spread in joint space instead");
        return spread;
      }
    };
  }
  // Two reads of one pose agree to ~3 sigma of their difference; a fault is far beyond.
  options.psd_agreement_mm = std::max(options.psd_agreement_mm, 10.0 * noise.psd_mm);
  return options;
}

}  // namespace pointcal::app
