#pragma once
// The calibration problem of generated records (aligned_poses.hpp) against the
// nominal drawings the generator perturbs: what the solver tests start from.

#include <utility>
#include <vector>

#include <cmath>
#include <optional>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/cross_validation.hpp"

namespace pointcal::test {

/// Robot of `world`, nominal laser and fixture drawing, `records`, the
/// generator's noise; no fixture guess (callers set one where they need it).
inline solver::CalibrationProblem nominal_problem(const TrueWorld& world, std::vector<records::Record> records,
                                                  const GeneratorNoise& noise) {
  solver::CalibrationProblem p;
  p.robot = world.robot;
  p.laser = default_laser();
  p.fixture = dual_psd_fixture();
  p.records = std::move(records);
  p.noise = records::HardwareNoise{noise.joint_rad, noise.psd_mm};
  return p;
}

/// RMS over every coordinate of solver::evaluate_records' residuals (mm);
/// infinity when a record could not be predicted.
inline double residual_rms_mm(const std::vector<std::optional<std::vector<solver::PsdResidual>>>& residuals) {
  double sum2 = 0.0;
  int coordinates = 0;
  for (const auto& record : residuals) {
    if (!record) return INFINITY;
    for (const auto& psd : *record) {
      sum2 += psd.residual_mm.squaredNorm();
      coordinates += 2;
    }
  }
  return coordinates ? std::sqrt(sum2 / coordinates) : INFINITY;
}

}  // namespace pointcal::test
