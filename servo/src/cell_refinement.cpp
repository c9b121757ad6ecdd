#include "pointcal/servo/cell_refinement.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "pointcal/records/record.hpp"
#include "pointcal/solver/calibration.hpp"

namespace pointcal::servo {
namespace {

// Checks the beams and the options (the solver would name a record, not a beam).
void check_beams(const CellModel& nominal, const Eigen::Isometry3d& T_base_fixture, const std::vector<AlignedBeam>& beams,
                 const CellRefinementOptions& o) {
  if (!T_base_fixture.matrix().allFinite()) throw std::invalid_argument("refine_cell: the fixture estimate is not finite");
  const int n_joints = nominal.robot.joint_count();
  for (std::size_t b = 0; b < beams.size(); ++b) {
    const auto& beam = beams[b];
    const std::string where = "refine_cell: beam " + std::to_string(b);
    if (beam.target_index < 0 || beam.target_index >= static_cast<int>(nominal.fixture.targets.size()))
      throw std::invalid_argument(where + ": target index " + std::to_string(beam.target_index) + " out of range");
    if (beam.joints.size() != n_joints || !beam.joints.allFinite())
      throw std::invalid_argument(where + ": needs " + std::to_string(n_joints) + " finite joints");
    const auto& chain = nominal.fixture.targets[static_cast<std::size_t>(beam.target_index)].chain;
    if (beam.readings_mm.size() != chain.size())
      throw std::invalid_argument(where + ": " + std::to_string(beam.readings_mm.size()) + " readings for a chain of " +
                                  std::to_string(chain.size()));
    for (const auto& r : beam.readings_mm)
      if (!r.allFinite()) throw std::invalid_argument(where + ": non-finite reading");
  }
  const auto positive = [](double x) { return x > 0 && std::isfinite(x); };
  if (!positive(o.reading_sigma_mm) || !positive(o.fixture_sigma_mm) || !positive(o.fixture_sigma_rad) ||
      !positive(o.joint_offset_sigma_rad) || o.max_iterations < 1)
    throw std::invalid_argument("refine_cell: sigmas must be positive and finite, max_iterations at least 1");
}

// The beams as the solver's problem: each beam a record whose chain PSDs all
// read (one read each, sigma the landing scatter); the camera's fixture
// estimate and zero offsets as priors.
solver::CalibrationProblem refinement_problem(const CellModel& nominal, const Eigen::Isometry3d& T_base_fixture,
                                              const std::vector<AlignedBeam>& beams, const CellRefinementOptions& o) {
  solver::CalibrationProblem problem;
  problem.robot = nominal.robot;
  problem.laser = nominal.laser;
  problem.fixture = nominal.fixture;
  problem.noise.joint_rad = 0.0;
  problem.noise.psd_mm = o.reading_sigma_mm;
  problem.T_base_fixture_guess = T_base_fixture;
  problem.fixture_prior = solver::FixturePosePrior{o.fixture_sigma_mm, o.fixture_sigma_rad};
  problem.offset_prior_rad = o.joint_offset_sigma_rad;
  for (std::size_t b = 0; b < beams.size(); ++b) {
    const auto& target = nominal.fixture.targets[static_cast<std::size_t>(beams[b].target_index)];
    records::Record record;
    record.id = static_cast<int>(b);
    record.target = target.id;
    record.joints = beams[b].joints;
    for (std::size_t k = 0; k < target.chain.size(); ++k)
      record.psd[target.chain[k]] = records::PsdReading{beams[b].readings_mm[k].x(), beams[b].readings_mm[k].y(), 1.0, 1};
    problem.records.push_back(std::move(record));
  }
  return problem;
}

}  // namespace

RefinedCell refine_cell(const CellModel& nominal, const Eigen::Isometry3d& T_base_fixture,
                        const std::vector<AlignedBeam>& beams, const CellRefinementOptions& o) {
  check_beams(nominal, T_base_fixture, beams, o);
  RefinedCell out;
  out.model = nominal;
  out.T_base_fixture = T_base_fixture;
  out.joint_offsets_rad = Eigen::VectorXd::Zero(nominal.robot.joint_count());
  out.beams = static_cast<int>(beams.size());
  if (beams.empty()) return out;

  solver::SolverOptions so;
  so.free_psd_geometry = true;  // where the drawing gives a tolerance (the prior)
  so.free_laser_mount = true;   // likewise
  so.fixed_joints = {0};        // the fixture pose's rotation about the base axis absorbs joint 1's
  so.joint_noise_in_weights = false;
  so.weight_updates = 1;
  so.analyse = false;           // an aid for aiming, not the calibration: no gauges, no covariance
  so.max_starts = 1;
  so.max_iterations = o.max_iterations;
  const solver::CalibrationResult r = solver::calibrate(refinement_problem(nominal, T_base_fixture, beams, o), so);
  out.iterations = r.iterations;
  // No solution (the beams miss the PSD planes at the estimate): the inputs, unchanged.
  if (r.records.empty() || !r.offsets_rad.allFinite() || !r.T_base_fixture.matrix().allFinite()) return out;
  out.model.laser = solver::calibrated_laser(nominal.laser, r);
  out.model.fixture = solver::calibrated_fixture(nominal.fixture, r);
  for (int i = 0; i < nominal.robot.joint_count(); ++i)
    out.model.robot.joints[static_cast<std::size_t>(i)].theta_offset_rad += r.offsets_rad[i];
  out.T_base_fixture = r.T_base_fixture;
  out.joint_offsets_rad = r.offsets_rad;
  out.rms_mm = r.residual_rms_mm;
  return out;
}

}  // namespace pointcal::servo
