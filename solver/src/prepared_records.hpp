#pragma once
// Records checked against the cell and reduced to what a residual needs
// (shared by the full model and the paper baseline).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pointcal/solver/calibration.hpp"

namespace pointcal::solver::detail {

struct PreparedRecord {
  int record_id = 0;
  std::string target;
  int target_index = 0;
  std::vector<int> chain_psd;   ///< fixture PSD indices of the chain up to the last lit one
  std::vector<bool> lit;        ///< per chain_psd entry
  std::vector<Eigen::Vector2d> readings_mm;  ///< lit ones, chain order
  std::vector<int> reads;                    ///< per reading: device reads averaged into it (>= 1)
  Eigen::VectorXd joints_q_rad;

  /// Covariance of the readings (2 per lit PSD, chain order) from the PSD
  /// noise alone: a mean of N reads has sigma psd_mm / sqrt(N) in x and y.
  Eigen::MatrixXd psd_covariance(double psd_mm) const {
    const Eigen::Index rows = 2 * static_cast<Eigen::Index>(readings_mm.size());
    Eigen::VectorXd variance(rows);
    for (Eigen::Index k = 0; k < rows; ++k)
      variance[k] = psd_mm * psd_mm / static_cast<double>(reads[static_cast<std::size_t>(k / 2)]);
    return variance.asDiagonal();
  }
};

/// Validates and prepares; throws std::invalid_argument naming the record.
/// Records with no lit chain PSD are skipped with a warning.
std::vector<PreparedRecord> prepare_records(const CalibrationProblem& problem, std::vector<std::string>& warnings);

/// The beam line in the base frame at readings q + delta (nominal mount).
void beam_line_base(const kinematics::RobotModel& robot, const kinematics::LaserBeam& laser,
                    const Eigen::VectorXd& joints_rad, Eigen::Vector3d& origin, Eigen::Vector3d& direction);

}  // namespace pointcal::solver::detail
