#include "pointcal/servo/observability_planner.hpp"

#include <map>
#include <string>
#include <vector>

#include "pose_tour.hpp"

namespace pointcal::servo {

std::vector<PlannedPose> candidate_poses(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                         const Eigen::VectorXd& q_reference, const PosePlanOptions& options) {
  // The planner returns every feasible candidate when asked for more poses
  // than it has.
  PosePlanOptions all = options;
  constexpr int kAll = 1 << 20;
  all.default_poses_per_target = options.default_poses_per_target > 0 ? kAll : 0;
  for (auto& [target, count] : all.poses_per_target) count = count > 0 ? kAll : 0;
  return plan_poses(model, T_base_fixture, q_reference, all).poses;
}

std::vector<records::Record> aligned_stand_ins(const CellModel& model, const std::vector<PlannedPose>& poses) {
  std::vector<records::Record> records;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    records::Record r;
    r.id = static_cast<int>(k);
    r.target = poses[k].target;
    r.joints = poses[k].joints;
    for (const auto& id : model.fixture.targets.at(static_cast<std::size_t>(poses[k].target_index)).chain)
      r.psd[id] = records::PsdReading{0.0, 0.0, 1.0};
    records.push_back(r);
  }
  return records;
}

PosePlan plan_poses_by_observability(const CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                                     const Eigen::VectorXd& q_reference, const PosePlanOptions& options,
                                     const records::HardwareNoise& noise, const ObservabilityModel& estimated,
                                     solver::PredictedUncertainty* predicted) {
  const std::vector<PlannedPose> candidates = candidate_poses(model, T_base_fixture, q_reference, options);
  std::map<std::string, int> wanted, available;
  for (const auto& target : model.fixture.targets) {
    const auto found = options.poses_per_target.find(target.id);
    wanted[target.id] = found != options.poses_per_target.end() ? found->second : options.default_poses_per_target;
  }
  for (const auto& pose : candidates) ++available[pose.target];
  PosePlan plan;
  plan.feasible_candidates = available;
  for (const auto& [target, count] : wanted)
    if (count > available[target])
      plan.messages.push_back("target " + target + ": " + std::to_string(available[target]) + " of " +
                              std::to_string(count) + " poses planned (" + std::to_string(available[target]) +
                              " feasible candidates)");
  if (candidates.empty()) return plan;  // nothing to choose from; the messages say so
  solver::CalibrationProblem problem;
  problem.robot = model.robot;
  problem.laser = model.laser;
  problem.fixture = model.fixture;
  problem.records = aligned_stand_ins(model, candidates);
  problem.noise = noise;
  problem.T_base_fixture_guess = T_base_fixture;
  if (estimated.solver.full_model) {  // the calibration's priors of the origin errors
    problem.link_tolerance_mm = estimated.link_tolerance_mm;
    problem.link_tolerance_rad = estimated.link_tolerance_rad;
  }
  const solver::ObservabilitySelection selection = solver::select_by_observability(problem, wanted, estimated.solver);
  if (predicted) *predicted = selection.predicted;

  std::vector<PlannedPose> chosen;
  chosen.reserve(selection.chosen.size());
  for (const int c : selection.chosen) chosen.push_back(candidates[static_cast<std::size_t>(c)]);
  detail::append_nearest_neighbour_tour(chosen, q_reference, plan.poses);
  return plan;
}

}  // namespace pointcal::servo
