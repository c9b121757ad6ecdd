// `pointcal calibrate DATASET_DIR [--out DIR] [--method full|paper] ...`
// (CONTRACT.md §7): maps a recorded dataset onto the solver's problem, runs
// the full model or the paper baseline, writes DIR/result.yaml (§6) and
// prints a terminal summary. A problem that does not converge is an error.
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/paper_method.hpp"

namespace pointcal::app {
namespace {

struct CalibrateArgs {
  std::string dataset_dir;
  std::string out_dir;
  std::string method = "full";
  std::vector<std::string> free;
  bool robust = false;
  double joint_noise_rad = -1;  // < 0: from the dataset (or the default)
  double psd_noise_mm = -1;
  double bound_rad = 0;         // 0: no bound (full model)
};

datasets::ResultFile to_result_file(const solver::CalibrationResult& r) {
  datasets::ResultFile f;
  f.joint_offsets_rad = r.offsets_rad;
  f.joint_offsets_sigma_rad = r.offsets_sigma_rad;
  f.identifiable = r.identifiable;
  f.T_base_fixture = r.T_base_fixture;
  f.residual_rms_mm = r.residual_rms_mm;
  f.records_used = r.records_used;
  f.method = r.method;
  YAML::Node why;
  for (const auto& s : r.identifiability) why.push_back(s);
  f.extra["identifiability"] = why;
  if (std::isfinite(r.reduced_chi2)) f.extra["reduced_chi2"] = r.reduced_chi2;
  if (std::isfinite(r.condition_number)) f.extra["condition_number"] = r.condition_number;
  YAML::Node warnings(YAML::NodeType::Sequence);
  for (const auto& w : r.warnings) warnings.push_back(w);
  f.extra["warnings"] = warnings;
  YAML::Node down(YAML::NodeType::Sequence);
  for (int id : r.downweighted_records) down.push_back(id);
  f.extra["downweighted_records"] = down;
  YAML::Node correlations(YAML::NodeType::Sequence);
  for (const auto& c : r.strong_correlations) {
    YAML::Node node;
    node["a"] = c.first;
    node["b"] = c.second;
    node["rho"] = c.rho;
    correlations.push_back(node);
  }
  f.extra["strong_correlations"] = correlations;
  return f;
}

void print_summary(const solver::CalibrationResult& r, std::ostream& out) {
  out << "pointcal calibrate: method " << r.method << ", " << r.records_used << " records, " << r.iterations
      << " iterations\n  " << r.status << "\n";
  out << "  joint  offset [mrad]   sigma [mrad]   offset [deg]    status\n";
  for (Eigen::Index i = 0; i < r.offsets_rad.size(); ++i) {
    out << "  " << std::setw(5) << i + 1 << std::fixed << std::setprecision(4) << std::setw(14)
        << r.offsets_rad[i] * 1e3 << "  ";
    if (r.offsets_sigma_rad[i]) out << "+- " << std::setw(10) << *r.offsets_sigma_rad[i] * 1e3;
    else out << std::setw(13) << "-";
    out << std::setw(15) << std::setprecision(5) << r.offsets_rad[i] * 180 / M_PI << "    "
        << (r.identifiable[i] ? "identifiable" : "NOT identifiable") << ": " << r.identifiability[i] << "\n";
  }
  out << std::defaultfloat << std::setprecision(4);
  out << "  residual RMS " << r.residual_rms_mm * 1e3 << " um";
  if (std::isfinite(r.reduced_chi2)) out << ", chi^2 " << r.chi2 << " / " << r.dof << " dof = " << r.reduced_chi2;
  out << ", condition number " << r.condition_number << "\n";
  for (const auto& w : r.warnings) out << "  warning: " << w << "\n";
}

int run(const CalibrateArgs& args) {
  const std::filesystem::path dir(args.dataset_dir);
  const datasets::Dataset dataset = datasets::read_dataset(dir);
  solver::CalibrationProblem problem;
  problem.robot = dataset.robot;
  problem.laser = dataset.laser;
  problem.fixture = dataset.fixture;
  problem.records = dataset.records;
  problem.noise = dataset.noise.value_or(servo::HardwareNoise{});  // documented defaults: 1e-5 rad, 0.002 mm
  if (args.joint_noise_rad >= 0) problem.noise.joint_rad = args.joint_noise_rad;
  if (args.psd_noise_mm >= 0) {
    if (!(args.psd_noise_mm > 0)) throw std::invalid_argument("--psd-noise must be > 0 mm");
    problem.noise.psd_mm = args.psd_noise_mm;
  }
  // No fixture estimate in a dataset (vision runs on its frames elsewhere):
  // the solver's closed-form start from the beam lines is used.

  solver::CalibrationResult result;
  if (args.method == "full") {
    solver::SolverOptions options;
    for (const std::string& what : args.free) {
      if (what == "psd") options.free_psd_geometry = true;
      else if (what == "laser") options.free_laser_mount = true;
      else throw std::invalid_argument("--free: '" + what + "' is not one of psd, laser");
    }
    if (args.robust) options.loss = solver::RobustLoss::cauchy;
    if (args.bound_rad > 0) options.offset_bound_rad = args.bound_rad;
    result = solver::calibrate(problem, options);
  } else if (args.method == "paper") {
    if (!args.free.empty() || args.robust) throw std::invalid_argument("--free and --robust apply to --method full only");
    solver::PaperOptions options;
    if (args.bound_rad > 0) options.bound_rad = args.bound_rad;
    result = solver::calibrate_paper(problem, options);
  } else {
    throw std::invalid_argument("--method: '" + args.method + "' is not one of full, paper");
  }
  print_summary(result, std::cout);
  if (!result.converged)
    throw std::runtime_error(dir.string() + ": calibration did not converge: " + result.status);
  const std::filesystem::path out = args.out_dir.empty() ? dir : std::filesystem::path(args.out_dir);
  std::filesystem::create_directories(out);
  datasets::write_result_file(out / "result.yaml", to_result_file(result));
  std::cout << "  wrote " << (out / "result.yaml").string() << "\n";
  return 0;
}

const RegisterCommand registration{"calibrate", 30, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("calibrate",
                                 "Solve the joint zero offsets from a recorded dataset; writes result.yaml "
                                 "(CONTRACT.md section 6) and prints a summary.");
  auto args = std::make_shared<CalibrateArgs>();
  cmd->add_option("DATASET_DIR", args->dataset_dir, "Directory holding dataset.yaml")->required();
  cmd->add_option("--out", args->out_dir, "Output directory (default: DATASET_DIR)");
  cmd->add_option("--method", args->method, "full (the whole model) or paper (the seed baseline)");
  cmd->add_option("--free", args->free, "Also estimate: psd (PSD centres and tilts), laser (mount), with tolerances as priors")
      ->delimiter(',');
  cmd->add_flag("--robust", args->robust, "Cauchy loss (3 sigma); down-weighted records are listed");
  cmd->add_option("--joint-noise", args->joint_noise_rad, "Joint reading 1-sigma in rad (overrides the dataset's noise)");
  cmd->add_option("--psd-noise", args->psd_noise_mm, "PSD reading 1-sigma in mm (overrides the dataset's noise)");
  cmd->add_option("--bound", args->bound_rad, "Bound |delta_i| <= RAD (paper default 0.0785)");
  return std::function<int()>([args]() { return run(*args); });
}};

}  // namespace
}  // namespace pointcal::app
