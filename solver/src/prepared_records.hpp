#pragma once
// Records checked against the cell and reduced to what a residual needs
// (shared by the full model and the paper baseline).
#include <string>
#include <vector>

#include <Eigen/Cholesky>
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

  /// Covariance of the raw residual, errors in variables linearised at the
  /// estimate: psd_covariance plus joint_variance J_q J_q^T, J_q the
  /// residual's Jacobian with respect to the joint readings (= the offsets'),
  /// joint_variance the joint noise squared (0: the PSD noise alone, J_q unused).
  Eigen::MatrixXd residual_covariance(double psd_mm, double joint_variance, const Eigen::MatrixXd& J_q) const {
    if (!(joint_variance > 0)) return psd_covariance(psd_mm);
    return psd_covariance(psd_mm) + joint_variance * J_q * J_q.transpose();
  }
};

/// The whitening of a residual with covariance C: W = chol(C^-1)^T, so that
/// W^T W = C^-1 (the solve, the observability prediction).
inline Eigen::MatrixXd whitening(const Eigen::MatrixXd& covariance) {
  const Eigen::MatrixXd information = covariance.inverse();
  return Eigen::LLT<Eigen::MatrixXd>(information).matrixL().transpose();
}

/// Validates and prepares; throws std::invalid_argument naming the record.
/// Records with no lit chain PSD are skipped with a warning.
std::vector<PreparedRecord> prepare_records(const CalibrationProblem& problem, std::vector<std::string>& warnings);

/// The beam line in the base frame at readings q + delta (nominal mount).
void beam_line_base(const kinematics::RobotModel& robot, const kinematics::LaserBeam& laser,
                    const Eigen::VectorXd& joints_rad, Eigen::Vector3d& origin, Eigen::Vector3d& direction);

/// About `target` of the items in `groups` (each a list of item indices),
/// spread evenly over each group: every item when they are `target` or
/// fewer; else each group its share, and at least min(its size, 8). In the
/// groups' order. The fixture start's subsets (fit_fixture's records, the
/// beams compared in pairs) are drawn by it.
std::vector<std::size_t> spread_over_groups(const std::vector<std::vector<std::size_t>>& groups, std::size_t target);

}  // namespace pointcal::solver::detail
