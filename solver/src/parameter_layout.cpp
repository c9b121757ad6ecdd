#include "parameter_layout.hpp"

#include <algorithm>

namespace pointcal::solver::detail {
namespace {

void add(ParameterLayout& layout, ParameterId id, bool free, std::optional<double> prior_sigma = std::nullopt) {
  layout.columns.push_back({id, free, free ? prior_sigma : std::nullopt});
}

// A 4-dof deviation block: two lengths then two tilts, free with its tolerance as prior.
void add_deviation(ParameterLayout& layout, ParameterKind kind, int index, bool free,
                   const std::optional<kinematics::MountTolerance>& tolerance) {
  for (int c = 0; c < 4; ++c)
    add(layout, {kind, index, c}, free,
        tolerance ? std::optional<double>(c < 2 ? tolerance->position_mm : tolerance->angle_rad) : std::nullopt);
}

void add_fixture_pose(ParameterLayout& layout, const CalibrationProblem& problem, bool second) {
  // The prior is the first pose's: the second is a fixture knocked during the session.
  const bool prior = problem.fixture_prior.has_value() && !second;
  for (int a = 0; a < 3; ++a)
    add(layout, {second ? ParameterKind::fixture_2_rotation : ParameterKind::fixture_rotation, 0, a}, true,
        prior ? std::optional<double>(problem.fixture_prior->rotation_rad) : std::nullopt);
  for (int a = 0; a < 3; ++a)
    add(layout, {second ? ParameterKind::fixture_2_translation : ParameterKind::fixture_translation, 0, a}, true,
        prior ? std::optional<double>(problem.fixture_prior->translation_mm) : std::nullopt);
}

}  // namespace

bool usable_tolerance(const std::optional<kinematics::MountTolerance>& tolerance) {
  return tolerance && tolerance->position_mm > 0 && tolerance->angle_rad > 0;
}

Deviation ParameterLayout::deviation_sigma(int first_column) const {
  Deviation sigma{0.0, 0.0, 0.0, 0.0};
  for (int c = 0; c < 4; ++c) sigma[static_cast<std::size_t>(c)] = columns[static_cast<std::size_t>(first_column + c)].prior_sigma.value();
  return sigma;
}

ParameterLayout parameter_layout(const CalibrationProblem& problem, const SolverOptions& options,
                                 const std::vector<PreparedRecord>& records) {
  const kinematics::Fixture& fixture = problem.fixture;
  ParameterLayout layout;
  layout.joints = problem.robot.joint_count();
  layout.psds = static_cast<int>(fixture.psds.size());
  layout.links = options.full_model ? kLinkComponents * layout.joints : 0;
  layout.second_fixture = !options.second_fixture_records.empty();

  for (int i = 0; i < layout.joints; ++i) {
    const bool fixed = std::find(options.fixed_joints.begin(), options.fixed_joints.end(), i) != options.fixed_joints.end();
    add(layout, {ParameterKind::joint_offset, i, 0}, !fixed, problem.offset_prior_rad);
  }
  add_fixture_pose(layout, problem, false);
  if (layout.second_fixture) add_fixture_pose(layout, problem, true);

  std::vector<bool> used(fixture.psds.size(), false);
  for (const PreparedRecord& r : records)
    for (int k : r.chain_psd) used[static_cast<std::size_t>(k)] = true;
  for (int k = 0; k < layout.psds; ++k) {
    const kinematics::Psd& psd = fixture.psds[static_cast<std::size_t>(k)];
    const bool free = options.free_psd_geometry && used[static_cast<std::size_t>(k)] && usable_tolerance(psd.tolerance);
    add_deviation(layout, ParameterKind::psd_deviation, k, free, psd.tolerance);
  }
  const bool laser_free = options.free_laser_mount && usable_tolerance(problem.laser.tolerance);
  add_deviation(layout, ParameterKind::laser_deviation, 0, laser_free, problem.laser.tolerance);

  for (int c = 0; c < layout.links; ++c) {
    const std::optional<double>& tolerance = c % kLinkComponents < 3 ? problem.link_tolerance_mm : problem.link_tolerance_rad;
    add(layout, {ParameterKind::origin_error, c / kLinkComponents, c % kLinkComponents}, true,
        tolerance && *tolerance > 0 ? tolerance : std::nullopt);
  }
  return layout;
}

}  // namespace pointcal::solver::detail
