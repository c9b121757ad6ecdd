#pragma once
// The calibration problem of generated records (aligned_poses.hpp) against the
// nominal drawings the generator perturbs: what the solver tests start from.

#include <utility>
#include <vector>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"

namespace pointcal::test {

/// Robot of `world`, nominal laser and fixture drawing, `records`, the
/// generator's noise; no fixture guess (callers set one where they need it).
inline solver::CalibrationProblem nominal_problem(const TrueWorld& world, std::vector<servo::Record> records,
                                                  const GeneratorNoise& noise) {
  solver::CalibrationProblem p;
  p.robot = world.robot;
  p.laser = default_laser();
  p.fixture = dual_psd_fixture();
  p.records = std::move(records);
  p.noise = servo::HardwareNoise{noise.joint_rad, noise.psd_mm};
  return p;
}

}  // namespace pointcal::test
