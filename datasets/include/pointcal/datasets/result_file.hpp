#pragma once
/// The calibration result file (CONTRACT.md §6).

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <yaml-cpp/yaml.h>

namespace pointcal::datasets {

/// A record set aside by the verdict (CONTRACT.md §6, 1.1), with why.
struct SetAsideRecord {
  int id = 0;
  std::string reason;
};

struct ResultFile {
  Eigen::VectorXd joint_offsets_rad;                          ///< delta, one per joint; 0 where held fixed
  std::vector<std::optional<double>> joint_offsets_sigma_rad; ///< 1-sigma; nullopt (null) where not estimated
  std::vector<bool> identifiable;                             ///< one per joint
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();  ///< mm
  double residual_rms_mm = 0.0;                               ///< at the PSDs
  int records_used = 0;
  std::string method;                                         ///< the model that produced it, e.g. "full"
  /// Contract 1.1: "accepted" or "rejected". Required when writing; a
  /// version-1 file without the key reads as empty (written before verdicts).
  std::string status;
  std::optional<std::string> rejection;                       ///< why, in words, when rejected; null otherwise
  std::vector<SetAsideRecord> outliers;                       ///< records set aside (may be empty)
  /// Further optional keys (correlations, warnings, ...), written after the
  /// contract's keys in key order; on reading, every top-level key the
  /// contract does not define lands here. A key may not repeat a contract key.
  std::map<std::string, YAML::Node> extra;
};

/// The text of result.yaml (validated first: equal lengths, finite values,
/// sigma >= 0, residual >= 0, records_used >= 0, method non-empty).
std::string result_to_yaml(const ResultFile& result);
/// Writes atomically; throws FileError naming `path`.
void write_result_file(const std::filesystem::path& path, const ResultFile& result);
/// Reads and validates (format pointcal-result, version 1).
ResultFile read_result_file(const std::filesystem::path& path);

}  // namespace pointcal::datasets
