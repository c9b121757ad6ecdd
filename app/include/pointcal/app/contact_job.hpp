#pragma once
/// The calibration of a contact (ball-in-socket) dataset (CONTRACT.md §5b,
/// 1.1), `pointcal calibrate DIR [--model offsets]` when the dataset has a
/// `contact:` section: result.yaml (§6, with the ball centre and the socket
/// positions in extra keys) and the terminal summary (per-socket scatter,
/// distance errors).

#include <filesystem>
#include <optional>
#include <string>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/solver/contact_calibration.hpp"

namespace pointcal::app {

struct ContactJobOptions {
  std::string model = "offsets";           ///< only "offsets" is built for contact data
  std::optional<double> joint_noise_rad;   ///< overrides noise.joint_rad
  std::optional<double> contact_noise_mm;  ///< overrides noise.contact_mm
  double distance_sigma_mm = 0.05;         ///< 1-sigma of each known socket distance
  solver::ContactOptions solver;
};

struct ContactJob {
  datasets::Dataset dataset;
  solver::ContactProblem problem;
  solver::ContactResult result;
  std::string rejection;  ///< empty when accepted (docs/VERDICT.md: not converged, or chi2 p < 1e-4)
  bool accepted() const { return rejection.empty(); }
  std::filesystem::path result_path;
  std::string summary;  ///< the terminal summary
};

/// Default noise of a contact dataset without a `noise:` block or key.
inline constexpr double kDefaultContactJointNoiseRad = 1.0e-4;
inline constexpr double kDefaultContactNoiseMm = 0.05;

/// True when DIR/dataset.yaml has a top-level `contact:` key (the file is
/// parsed, not validated; an unreadable file gives false and the normal
/// reader reports it).
bool is_contact_dataset(const std::filesystem::path& dataset_dir);

/// The solver's problem from a contact dataset (noise: dataset, defaults, overrides).
solver::ContactProblem contact_problem_from_dataset(const datasets::Dataset& dataset, const ContactJobOptions& options);

/// Reads, solves, writes out_dir/result.yaml. Throws FileError / invalid_argument
/// on bad input; a solve that does not converge writes result.yaml with
/// `status: rejected` (the caller exits 3).
ContactJob run_contact_job(const std::filesystem::path& dataset_dir, const std::filesystem::path& out_dir,
                           const ContactJobOptions& options);

}  // namespace pointcal::app
