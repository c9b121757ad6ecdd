#pragma once
/// The calibration stage shared by `pointcal calibrate` and `pointcal demo`:
/// a recorded dataset in, result.yaml, report.html and report.md out. The
/// online and offline paths call this same function.

#include <filesystem>
#include <optional>
#include <string>

#include "pointcal/app/report.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/paper_method.hpp"
#include "pointcal/solver/verdict.hpp"

namespace pointcal::app {

/// The full model's options for a job: every deviation that a file gives a
/// tolerance for (laser mount, PSD centres and normals) is estimated with
/// that tolerance as its prior (docs/ARCHITECTURE.md §2.5); a tolerance taken as exact
/// biases the offsets by tens of sigma.
solver::SolverOptions default_job_solver_options();

/// The dataset directory as result.yaml's `dataset` key names it (read by
/// `pointcal export`): relative to the output directory where one can be
/// formed (`.` when they are the same), else absolute.
std::string dataset_path_from(const std::filesystem::path& out_dir, const std::filesystem::path& dataset_dir);

/// The exit status of a command whose calibration was rejected (CONTRACT.md
/// §6, 1.1): result.yaml and the report are written, but nothing may apply it.
inline constexpr int kExitRejected = 3;

struct CalibrationJobOptions {
  std::string method = "full";             ///< "full" or "paper"
  solver::SolverOptions solver = default_job_solver_options();  ///< the full model's options
  solver::PaperOptions paper;              ///< the baseline's options
  solver::VerdictOptions verdict;          ///< the levels of the fit and outlier tests
  std::optional<double> joint_noise_rad;   ///< overrides the dataset's noise block
  std::optional<double> psd_noise_mm;      ///< overrides the dataset's noise block
  int folds = 5;                           ///< k-fold validation; 0 turns it off
  bool tool_accuracy = true;               ///< the workspace accuracy section
  bool vision = true;                      ///< re-run vision on the dataset's frames (offline)
  bool hand_eye = false;                   ///< estimate T_flange_camera from the frames first
  /// A fixture pose estimate to start from when the frames give none (the
  /// online session's own vision estimate); absent: the solver's closed form.
  std::optional<Eigen::Isometry3d> T_base_fixture_guess;
  /// `--model full` (solver.full_model): the priors of the joint origin
  /// errors, per translation (mm) and tilt (rad); 0 drops that prior.
  double link_tolerance_mm = solver::kDefaultLinkToleranceMm;
  double link_tolerance_rad = solver::kDefaultLinkToleranceRad;
};

struct CalibrationJob {
  datasets::Dataset dataset;
  solver::CalibrationProblem problem;
  solver::CalibrationResult result;
  solver::Verdict verdict;  ///< accepted or rejected, outliers, diagnosis (for the paper method: the full model's)
  bool accepted() const { return verdict.accepted; }
  std::optional<solver::ToolAccuracy> accuracy;
  std::optional<solver::CrossValidation> validation;
  /// `--model full`: the same folds' held-out RMS of `--model offsets`, which
  /// the full model must not exceed (or it is rejected).
  std::optional<double> offsets_held_out_rms_mm;
  std::optional<VisionSummary> vision;
  std::optional<Eigen::Isometry3d> T_flange_camera_estimate;  ///< with hand_eye
  std::filesystem::path result_path, report_html_path, report_markdown_path;
  std::string summary;  ///< the terminal summary
};

/// Builds the solver's problem from a dataset: the nominal cell, the records,
/// the noise (dataset block, else HardwareNoise's documented defaults, then
/// the overrides). Throws std::invalid_argument for a non-positive noise.
solver::CalibrationProblem problem_from_dataset(const datasets::Dataset& dataset,
                                                const CalibrationJobOptions& options);

/// Offline vision on the dataset's laser-off frames: T_base_fixture from
/// each frame's tags (nominal kinematics and hand-eye), combined over the
/// frames; what was used and what was rejected and why. With
/// `T_flange_camera` given it replaces the dataset's hand-eye. A frame whose
/// image cannot be decoded or differs in size from the dataset's camera is
/// bad input, not a rejection: FileError naming dataset.yaml and the frame.
VisionSummary fixture_from_frames(const datasets::Dataset& dataset, const std::filesystem::path& dataset_dir,
                                  const std::optional<Eigen::Isometry3d>& T_flange_camera = std::nullopt);

/// Reads `dataset_dir`, solves, judges the fit (solver::calibrate_with_verdict:
/// records that do not belong set aside, a fit the noise model cannot
/// explain rejected with a diagnosis), and writes out_dir/result.yaml,
/// report.html and report.md (atomically); a rejected result is written too,
/// with status: rejected, and `job.accepted()` false. Throws with one clear message when the
/// dataset is bad (no records, or records that identify no offset at all),
/// `out_dir` cannot be written, or the solve does not converge; nothing is
/// written then.
CalibrationJob run_calibration_job(const std::filesystem::path& dataset_dir, const std::filesystem::path& out_dir,
                                   const CalibrationJobOptions& options);

}  // namespace pointcal::app
