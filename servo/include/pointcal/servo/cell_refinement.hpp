#pragma once
/// The cell model refined from the beams already aligned in a session, so
/// later poses start closer. An aligned beam says: at these joint readings
/// the beam crosses the chain's PSDs at these readings (about zero). Under
/// the nominal model those crossings are off by the fixture estimate's error
/// (millimetres: the camera's hand-eye error), the laser mount's, the PSDs'
/// and the joint offsets'. The solver's own model fits them (one estimator:
/// solver::calibrate, its chain residual, deviations and auto-diff
/// Jacobians), each with a prior: the tolerances of the model files for the
/// laser and the PSDs (held exact where none is given), and the options'
/// sigmas for the fixture pose (about the camera's estimate, the only start)
/// and the offsets (about 0). The refined model predicts the next pose's
/// readings to a fraction of a millimetre instead of several.
///
/// This is a servo aid, not the calibration: the beams are weighted by the
/// reading sigma alone (no joint noise), nothing is analysed (no gauges, no
/// covariance), and the offset of joint 1 is held at zero (the fixture pose
/// absorbs it).
///
/// Frames and units as CONTRACT.md §1: mm, rad, T_a_b maps b to a.

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/servo/cell_model.hpp"

namespace pointcal::servo {

/// One aligned pose: the target, the joint readings and the chain's readings (chain order, mm).
struct AlignedBeam {
  int target_index = 0;
  Eigen::VectorXd joints;
  std::vector<Eigen::Vector2d> readings_mm;
};

struct CellRefinementOptions {
  double reading_sigma_mm = 0.01;      ///< 1-sigma of an aligned reading about the model (landing scatter, noise)
  double fixture_sigma_mm = 20.0;      ///< prior 1-sigma of the fixture estimate's translation ...
  double fixture_sigma_rad = 0.05;     ///< ... and rotation
  double joint_offset_sigma_rad = 0.01;  ///< prior 1-sigma of the zero offsets of joints 2..N
  int max_iterations = 8;              ///< of the one solve (everything at once, from the camera's estimate)
};

struct RefinedCell {
  CellModel model;                     ///< the nominal model with the fitted laser, PSDs and joint offsets
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  Eigen::VectorXd joint_offsets_rad;   ///< added to the model's theta_offset (joint 1: 0)
  double rms_mm = 0.0;                 ///< of the beams' residuals at the end
  int iterations = 0;
  int beams = 0;
};

/// Refines `nominal` and the fixture estimate `T_base_fixture` (the prior's
/// mean) from `beams`. No beams, or beams the model cannot trace at the
/// estimate (they miss their PSD planes): the inputs unchanged. Throws
/// std::invalid_argument for a beam of a wrong target index, joint count or
/// reading count, non-finite values, a non-finite `T_base_fixture`, sigmas
/// not positive and finite, and (from solver::calibrate) a cell the solver
/// cannot model: a target whose chain meets one PSD twice.
RefinedCell refine_cell(const CellModel& nominal, const Eigen::Isometry3d& T_base_fixture,
                        const std::vector<AlignedBeam>& beams, const CellRefinementOptions& options = {});

}  // namespace pointcal::servo
