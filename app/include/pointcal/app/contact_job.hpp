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
#include "pointcal/solver/contact_verdict.hpp"
#include "pointcal/solver/link_errors.hpp"
#include "pointcal/solver/verdict.hpp"

namespace pointcal::app {

struct ContactJobOptions {
  std::string model = "offsets";           ///< "offsets" or "full" (every joint origin's error as well)
  /// `--model full`: 1-sigma priors of each joint origin's error (translation
  /// per axis, tilt of the axis); 0 drops that prior.
  double link_tolerance_mm = solver::kDefaultLinkToleranceMm;
  double link_tolerance_rad = solver::kDefaultLinkToleranceRad;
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
  std::vector<solver::SetAside> outliers;  ///< postures set aside (solver/contact_verdict.hpp)
  /// `--model full`, accepted by the fit's verdict: full against offsets held out (worse rejects).
  std::optional<solver::ContactHeldOut> held_out;
  bool accepted() const { return rejection.empty(); }
  std::filesystem::path result_path;
  std::filesystem::path calibrated_urdf_path;  ///< empty when not written (rejected)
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

/// Reads, solves, writes out_dir/result.yaml and, when accepted,
/// out_dir/calibrated.urdf (the input URDF with the offsets, the origin
/// errors and the ball centre folded in; for a DH/MDH robot a generated URDF
/// of the calibrated chain). Throws FileError / invalid_argument on bad
/// input; a rejected fit writes result.yaml with `status: rejected` (the
/// caller exits 3) and no calibrated.urdf.
ContactJob run_contact_job(const std::filesystem::path& dataset_dir, const std::filesystem::path& out_dir,
                           const ContactJobOptions& options);

}  // namespace pointcal::app
