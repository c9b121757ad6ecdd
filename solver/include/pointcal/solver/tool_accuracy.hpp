#pragma once
/// What a calibration buys at the tool: the predicted positioning
/// uncertainty from the offsets' covariance over a sample of the workspace,
/// and, when the truth is known (simulation), the positioning error of the
/// uncalibrated and the calibrated model against the true robot (ISO 9283
/// style: distance between where the model puts the tool point and where the
/// true robot does, at the same joint readings).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/solver/calibration.hpp"

namespace pointcal::solver {

struct ToolAccuracyOptions {
  int samples = 200;                 ///< joint configurations drawn uniformly inside the limits
  unsigned seed = 1;                 ///< the same seed gives the same sample
  double range_fraction = 0.5;       ///< each joint within this central fraction of its range
  Eigen::Vector3d tool_point_flange_mm = Eigen::Vector3d(0.0, 0.0, 100.0);  ///< the tool centre point
};

/// mean, 95th percentile and maximum of a set of distances (mm).
struct DistanceStats {
  double mean_mm = 0.0;
  double p95_mm = 0.0;
  double max_mm = 0.0;
};

DistanceStats distance_stats(std::vector<double> distances_mm);

struct ToolAccuracySample {
  Eigen::VectorXd q;                        ///< joint readings (rad)
  Eigen::Vector3d tool_point_base_mm;       ///< calibrated model
  double predicted_sigma_mm = 0.0;          ///< sqrt(trace(J S J^T)), S the offsets' covariance
  std::optional<double> uncalibrated_error_mm;   ///< |p(q, 0) - p(q, delta_true)|
  std::optional<double> calibrated_error_mm;     ///< |p(q, delta_hat) - p(q, delta_true)|
  std::optional<double> identified_error_mm;     ///< as calibrated, with the offsets the data
                                                 ///< cannot identify taken from the truth
};

struct ToolAccuracy {
  std::vector<ToolAccuracySample> samples;
  DistanceStats predicted_sigma;
  std::optional<DistanceStats> uncalibrated;  ///< only with the truth
  std::optional<DistanceStats> calibrated;
  std::optional<DistanceStats> identified;
  /// As calibrated, after the best rigid registration of the base frame (what
  /// re-teaching the work object absorbs, joint 1's offset among it): the
  /// accuracy the cell gets in its taught user frames. Only with the truth.
  std::optional<DistanceStats> registered;
  std::string unidentified_joints;            ///< e.g. "1": what `identified` took from the truth
};

/// Evaluates the calibration `result` of `robot` over a seeded sample of the
/// workspace; `true_offsets_rad` (simulation only) adds the error statistics.
/// Offsets without a sigma contribute nothing to the predicted sigma (the
/// data says nothing about them; `unidentified_joints` names them).
ToolAccuracy tool_accuracy(const kinematics::RobotModel& robot, const CalibrationResult& result,
                           const std::optional<Eigen::VectorXd>& true_offsets_rad,
                           const ToolAccuracyOptions& options = {});

/// The offsets' covariance (rad^2) from the result's sigma and correlation;
/// rows and columns of offsets without a sigma are zero.
Eigen::MatrixXd offset_covariance(const CalibrationResult& result);

}  // namespace pointcal::solver
