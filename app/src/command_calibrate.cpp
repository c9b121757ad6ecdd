// `pointcal calibrate DATASET_DIR [--out DIR] [--method full|paper] ...`
// (CONTRACT.md §7): solves the joint offsets of a recorded dataset through
// the calibration job (the same one `demo` runs): result.yaml (§6),
// report.html and report.md, and the terminal summary. A problem that does
// not converge is an error, and then nothing is written.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/command_registry.hpp"
#include "pointcal/app/contact_job.hpp"

namespace pointcal::app {
namespace {

struct CalibrateArgs {
  std::string dataset_dir;
  std::string out_dir;
  std::string method = "full";
  std::vector<std::string> free;
  bool robust = false;
  std::optional<double> joint_noise_rad;
  std::optional<double> psd_noise_mm;
  std::optional<double> bound_rad;
  int folds = 5;
  bool no_vision = false;
  bool hand_eye = false;
  bool trust_drawing = false;
  std::string model = "offsets";  // CONTRACT.md §7 (1.1)
  std::optional<double> contact_noise_mm;
  double distance_sigma_mm = 0.05;
  std::optional<double> link_tolerance_mm;
  std::optional<double> link_tolerance_rad;
};

// A contact (ball-in-socket) dataset (CONTRACT.md §5b): its own job (contact_job.hpp).
int run_contact(const CalibrateArgs& args) {
  ContactJobOptions options;
  options.model = args.model;
  options.joint_noise_rad = args.joint_noise_rad;
  options.contact_noise_mm = args.contact_noise_mm;
  options.distance_sigma_mm = args.distance_sigma_mm;
  if (args.link_tolerance_mm) options.link_tolerance_mm = *args.link_tolerance_mm;
  if (args.link_tolerance_rad) options.link_tolerance_rad = *args.link_tolerance_rad;
  const std::filesystem::path dir = args.dataset_dir;
  const std::filesystem::path out = args.out_dir.empty() ? dir : std::filesystem::path(args.out_dir);
  const ContactJob job = run_contact_job(dir, out, options);
  if (!job.accepted()) std::cout << "REJECTED: do not apply these offsets. " << job.rejection << "\n";
  std::cout << job.summary << "wrote " << job.result_path.string() << "\n";
  if (!job.accepted()) {
    std::cerr << "pointcal calibrate: REJECTED: " << job.rejection << "\n";
    return kExitRejected;
  }
  return 0;
}

// A numeric option that must be finite and above (or at) a bound; NaN and
// inf parse as doubles and would otherwise reach the solver.
void check_option(const std::optional<double>& value, const char* name, double bound, bool inclusive,
                  const char* unit) {
  if (!value) return;
  if (std::isfinite(*value) && (inclusive ? *value >= bound : *value > bound)) return;
  char text[32];
  std::snprintf(text, sizeof text, "%g", *value);
  throw std::invalid_argument(std::string(name) + ": expected a finite number " + (inclusive ? ">= " : "> ") +
                              std::to_string(static_cast<int>(bound)) + " " + unit + ", got " + text);
}

int run(const CalibrateArgs& args) {
  check_option(args.joint_noise_rad, "--joint-noise", 0.0, true, "rad");
  check_option(args.psd_noise_mm, "--psd-noise", 0.0, false, "mm");
  check_option(args.bound_rad, "--bound", 0.0, false, "rad");
  check_option(args.contact_noise_mm, "--contact-noise", 0.0, false, "mm");
  check_option(args.distance_sigma_mm, "--distance-sigma", 0.0, false, "mm");
  check_option(args.link_tolerance_mm, "--link-tolerance-mm", 0.0, true, "mm");
  check_option(args.link_tolerance_rad, "--link-tolerance-rad", 0.0, true, "rad");
  if (args.model != "offsets" && args.model != "full")
    throw std::invalid_argument("--model: expected offsets or full, got '" + args.model + "'");
  if (is_contact_dataset(args.dataset_dir)) return run_contact(args);
  if (args.model == "full" && args.method == "paper")
    throw std::invalid_argument("--model full applies to --method full only (the paper method estimates offsets)");
  if (args.folds < 0 || args.folds == 1)
    throw std::invalid_argument("--folds: expected 0 (none) or a count >= 2, got " + std::to_string(args.folds));
  CalibrationJobOptions options;
  options.method = args.method;
  options.joint_noise_rad = args.joint_noise_rad;
  options.psd_noise_mm = args.psd_noise_mm;
  options.folds = args.folds;
  options.vision = !args.no_vision;
  options.hand_eye = args.hand_eye;
  options.solver.full_model = args.model == "full";
  if (args.link_tolerance_mm) options.link_tolerance_mm = *args.link_tolerance_mm;
  if (args.link_tolerance_rad) options.link_tolerance_rad = *args.link_tolerance_rad;
  if (args.method == "paper" && (!args.free.empty() || args.robust))
    throw std::invalid_argument("--free and --robust apply to --method full only");
  if (args.trust_drawing) {  // to measure what trusting the drawings costs
    options.solver.free_psd_geometry = false;
    options.solver.free_laser_mount = false;
  }
  for (const std::string& what : args.free) {
    if (what == "psd") options.solver.free_psd_geometry = true;
    else if (what == "laser") options.solver.free_laser_mount = true;
    else throw std::invalid_argument("--free: '" + what + "' is not one of psd, laser");
  }
  if (args.robust) options.solver.loss = solver::RobustLoss::cauchy;
  if (args.bound_rad) {
    options.solver.offset_bound_rad = *args.bound_rad;
    options.paper.bound_rad = *args.bound_rad;
  }
  const std::filesystem::path dir = args.dataset_dir;
  const std::filesystem::path out = args.out_dir.empty() ? dir : std::filesystem::path(args.out_dir);
  const CalibrationJob job = run_calibration_job(dir, out, options);
  std::cout << job.summary;
  if (job.vision) {
    std::cout << "vision on the dataset's frames: " << job.vision->used.size() << " used, "
              << job.vision->rejected.size() << " rejected\n";
  }
  std::cout << "wrote " << job.result_path.string() << ", " << job.report_html_path.string() << ", "
            << job.report_markdown_path.string() << "\n";
  if (!job.accepted()) {
    std::cerr << "pointcal calibrate: REJECTED: " << job.verdict.rejection << " (see " << job.report_html_path.string()
              << ")\n";
    return kExitRejected;
  }
  return 0;
}

const RegisterCommand registration{"calibrate", 30, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("calibrate",
                                 "Solve the joint zero offsets from a recorded dataset; writes result.yaml "
                                 "(CONTRACT.md section 6), report.html and report.md, and prints a summary.");
  auto args = std::make_shared<CalibrateArgs>();
  cmd->add_option("DATASET_DIR", args->dataset_dir, "Directory holding dataset.yaml")->required();
  cmd->add_option("--out", args->out_dir, "Output directory (default: DATASET_DIR)");
  cmd->add_option("--method", args->method, "full (the whole model) or paper (the seed system's baseline)")
      ->capture_default_str();
  cmd->add_option("--free", args->free, "Estimate psd (PSD centres and tilts) and/or laser (mount) with their "
                                        "tolerances as priors (the default for both wherever a tolerance is given)")
      ->delimiter(',');
  cmd->add_flag("--trust-drawing", args->trust_drawing,
                "Take the laser mount and PSD drawings as exact (biased when they are not; for comparison)");
  cmd->add_flag("--robust", args->robust, "Cauchy loss (3 sigma); down-weighted records are listed");
  cmd->add_option("--joint-noise", args->joint_noise_rad, "Joint reading 1-sigma in rad (overrides the dataset's noise)");
  cmd->add_option("--psd-noise", args->psd_noise_mm, "PSD reading 1-sigma in mm (overrides the dataset's noise)");
  cmd->add_option("--bound", args->bound_rad, "Bound |delta_i| <= RAD (the paper method's default is 0.0785)");
  cmd->add_option("--folds", args->folds, "k of the k-fold validation in the report (0: none)")->capture_default_str();
  cmd->add_option("--model", args->model, "offsets (joint zero offsets; contact data: plus the ball centre) or full")
      ->capture_default_str();
  cmd->add_option("--link-tolerance-mm", args->link_tolerance_mm,
                  "--model full: 1-sigma prior of each joint origin's translation error, mm (default 1; 0: none)");
  cmd->add_option("--link-tolerance-rad", args->link_tolerance_rad,
                  "--model full: 1-sigma prior of each joint axis's tilt, rad (default 0.005; 0: none)");
  cmd->add_option("--contact-noise", args->contact_noise_mm, "Contact data: ball play 1-sigma in mm (overrides noise.contact_mm)");
  cmd->add_option("--distance-sigma", args->distance_sigma_mm, "Contact data: 1-sigma of the known socket distances, mm")
      ->capture_default_str();
  cmd->add_flag("--no-vision", args->no_vision, "Do not re-run vision on the dataset's frames");
  cmd->add_flag("--hand-eye", args->hand_eye, "Estimate the camera's hand-eye transform from the frames first");
  return std::function<int()>([args]() { return run(*args); });
}};

}  // namespace
}  // namespace pointcal::app
