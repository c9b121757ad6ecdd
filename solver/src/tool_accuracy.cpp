#include "pointcal/solver/tool_accuracy.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>

#include <Eigen/SVD>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"

namespace pointcal::solver {
namespace {

// The errors left after the best rigid transform (Kabsch) takes the
// calibrated model's tool points onto the true ones: what re-teaching the
// work object (the base frame) absorbs, joint 1's offset among it.
std::vector<double> registered_errors(const std::vector<ToolAccuracySample>& samples,
                                      const std::vector<Eigen::Vector3d>& true_points) {
  Eigen::Vector3d mean_cal = Eigen::Vector3d::Zero(), mean_true = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < samples.size(); ++k) {
    mean_cal += samples[k].tool_point_base_mm;
    mean_true += true_points[k];
  }
  mean_cal /= static_cast<double>(samples.size());
  mean_true /= static_cast<double>(samples.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < samples.size(); ++k)
    H += (samples[k].tool_point_base_mm - mean_cal) * (true_points[k] - mean_true).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() > 0 ? 1.0 : -1.0;
  const Eigen::Matrix3d R = svd.matrixV() * D * svd.matrixU().transpose();
  std::vector<double> errors;
  for (std::size_t k = 0; k < samples.size(); ++k)
    errors.push_back((R * (samples[k].tool_point_base_mm - mean_cal) + mean_true - true_points[k]).norm());
  return errors;
}

}  // namespace

DistanceStats distance_stats(std::vector<double> distances_mm) {
  DistanceStats stats;
  if (distances_mm.empty()) return stats;
  std::sort(distances_mm.begin(), distances_mm.end());
  double sum = 0.0;
  for (double d : distances_mm) sum += d;
  stats.mean_mm = sum / static_cast<double>(distances_mm.size());
  // Nearest-rank percentile: the smallest value with at least 95 % at or below it.
  const auto rank = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(distances_mm.size())));
  stats.p95_mm = distances_mm[std::max<std::size_t>(rank, 1) - 1];
  stats.max_mm = distances_mm.back();
  return stats;
}

Eigen::MatrixXd offset_covariance(const CalibrationResult& result) {
  const Eigen::Index n = result.offsets_rad.size();
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(n, n);
  for (Eigen::Index i = 0; i < n; ++i) {
    const auto& si = result.offsets_sigma_rad[static_cast<std::size_t>(i)];
    if (!si) continue;
    for (Eigen::Index j = 0; j < n; ++j) {
      const auto& sj = result.offsets_sigma_rad[static_cast<std::size_t>(j)];
      if (!sj) continue;
      double rho = (i == j) ? 1.0 : 0.0;
      if (i != j && result.offset_correlation.rows() == n && std::isfinite(result.offset_correlation(i, j))) {
        rho = result.offset_correlation(i, j);
      }
      S(i, j) = rho * *si * *sj;
    }
  }
  return S;
}

ToolAccuracy tool_accuracy(const kinematics::RobotModel& robot, const CalibrationResult& result,
                           const std::optional<Eigen::VectorXd>& true_offsets_rad,
                           const ToolAccuracyOptions& options) {
  const int n = robot.joint_count();
  if (result.offsets_rad.size() != n || static_cast<int>(result.offsets_sigma_rad.size()) != n) {
    throw std::invalid_argument("tool accuracy: the result has " + std::to_string(result.offsets_rad.size()) +
                                " offsets, the robot " + std::to_string(n) + " joints");
  }
  if (true_offsets_rad && true_offsets_rad->size() != n) {
    throw std::invalid_argument("tool accuracy: the true offsets have " + std::to_string(true_offsets_rad->size()) +
                                " values, the robot " + std::to_string(n) + " joints");
  }
  if (options.samples < 1) throw std::invalid_argument("tool accuracy: samples must be >= 1");

  const Eigen::MatrixXd S = offset_covariance(result);
  Eigen::VectorXd identified_offsets = result.offsets_rad;
  ToolAccuracy out;
  for (int i = 0; i < n; ++i) {
    if (result.offsets_sigma_rad[static_cast<std::size_t>(i)]) continue;
    if (!out.unidentified_joints.empty()) out.unidentified_joints += ", ";
    out.unidentified_joints += std::to_string(i + 1);
    if (true_offsets_rad) identified_offsets[i] = (*true_offsets_rad)[i];
  }

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> unit(-0.5, 0.5);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(n);
  std::vector<double> sigma, uncal, cal, ident;
  std::vector<Eigen::Vector3d> true_points;
  auto tool_point = [&](const Eigen::VectorXd& q, const Eigen::VectorXd& delta) {
    return Eigen::Vector3d(kinematics::flange_pose(robot, q, delta) * options.tool_point_flange_mm);
  };
  for (int s = 0; s < options.samples; ++s) {
    ToolAccuracySample sample;
    sample.q.resize(n);
    for (int i = 0; i < n; ++i) {
      const auto& j = robot.joints[static_cast<std::size_t>(i)];
      const double mid = 0.5 * (j.min_rad + j.max_rad), span = std::min(j.max_rad - j.min_rad, 2 * M_PI);
      sample.q[i] = mid + options.range_fraction * span * unit(rng);
    }
    const Eigen::VectorXd joints = sample.q + result.offsets_rad;
    sample.tool_point_base_mm = tool_point(sample.q, result.offsets_rad);
    // Velocity of the tool point: v_flange + w x (p_tool - p_flange).
    const kinematics::Matrix6X J = kinematics::geometric_jacobian(robot, joints);
    const Eigen::Vector3d lever = sample.tool_point_base_mm - kinematics::flange_pose(robot, joints).translation();
    Eigen::MatrixXd Jp(3, n);
    for (int i = 0; i < n; ++i) {
      Jp.col(i) = J.block<3, 1>(0, i) + J.block<3, 1>(3, i).cross(lever);
    }
    sample.predicted_sigma_mm = std::sqrt(std::max(0.0, (Jp * S * Jp.transpose()).trace()));
    sigma.push_back(sample.predicted_sigma_mm);
    if (true_offsets_rad) {
      const Eigen::Vector3d p_true = tool_point(sample.q, *true_offsets_rad);
      sample.uncalibrated_error_mm = (tool_point(sample.q, zero) - p_true).norm();
      sample.calibrated_error_mm = (sample.tool_point_base_mm - p_true).norm();
      sample.identified_error_mm = (tool_point(sample.q, identified_offsets) - p_true).norm();
      uncal.push_back(*sample.uncalibrated_error_mm);
      cal.push_back(*sample.calibrated_error_mm);
      ident.push_back(*sample.identified_error_mm);
      true_points.push_back(p_true);
    }
    out.samples.push_back(std::move(sample));
  }
  out.predicted_sigma = distance_stats(sigma);
  if (true_offsets_rad) {
    out.uncalibrated = distance_stats(uncal);
    out.calibrated = distance_stats(cal);
    out.identified = distance_stats(ident);
    out.registered = distance_stats(registered_errors(out.samples, true_points));
  }
  return out;
}

}  // namespace pointcal::solver
