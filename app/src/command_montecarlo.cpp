// `pointcal montecarlo --scenario FILE --trials N --out DIR [--jobs J] [--seed S] [--session]`:
// N simulated calibrations, each solved as `calibrate` solves; checks the
// reported sigma against the truth (validation/monte_carlo.hpp).
#include <cstdio>
#include <filesystem>
#include <memory>
#include <optional>

#include <unistd.h>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/app/monte_carlo_job.hpp"
#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/yaml_node.hpp"

namespace pointcal::app {
namespace {

using validation::JointStatistics;
using validation::MonteCarloOptions;
using validation::MonteCarloSummary;
using validation::TrialResult;

struct MonteCarloArgs {
  std::string scenario;
  std::string out;
  int trials = 0;
  int jobs = 1;
  std::uint64_t seed = 1;
  bool session = false;
};

int run_montecarlo(const MonteCarloArgs& args) {
  MonteCarloOptions options;
  options.trials = args.trials;
  options.jobs = args.jobs;
  options.seed = args.seed;
  options.session = args.session;
  if (options.trials < 1) throw std::invalid_argument("--trials: expected at least 1, got " + std::to_string(args.trials));
  if (options.jobs < 1) throw std::invalid_argument("--jobs: expected at least 1, got " + std::to_string(args.jobs));
  const sim::Scenario scenario = sim::load_scenario(args.scenario);
  options.ranges = validation::read_monte_carlo_ranges(datasets::YamlNode::load_file(args.scenario));
  const std::filesystem::path out = args.out;
  std::filesystem::create_directories(out);
  const bool tty = isatty(fileno(stderr));
  const auto progress = [&](const TrialResult& r, int done, int total) {
    if (!r.solved) std::fprintf(stderr, "%smontecarlo: trial %d not solved: %s\n", tty ? "\r\033[K" : "", r.trial + 1,
                                r.failure.c_str());
    if (tty) std::fprintf(stderr, "\r\033[Kmontecarlo: %d of %d trials", done, total);
    else if (done % 50 == 0 || done == total) std::fprintf(stderr, "montecarlo: %d of %d trials\n", done, total);
  };
  const MonteCarloSummary summary = validation::run_monte_carlo(scenario, monte_carlo_setup(scenario), options, progress);
  if (tty) std::fprintf(stderr, "\n");
  datasets::write_file_atomically(out / "montecarlo.yaml", monte_carlo_yaml(summary));
  datasets::write_file_atomically(out / "montecarlo.html", monte_carlo_html(summary));
  std::printf("montecarlo: %d of %zu trials solved (%s)\n", summary.solved, summary.trials.size(),
              options.session ? "closed-loop sessions" : "records aligned on the simulator's truth");
  std::printf("joint  identified  mean e/sigma  std e/sigma  coverage95  rms_error_rad  rms_sigma_rad\n");
  for (const JointStatistics& j : summary.joints) {
    if (j.trials_identified == 0) {
      std::printf("%5d  %10s  not identifiable\n", j.joint, "0");
      continue;
    }
    std::printf("%5d  %4d/%-5d  %12.3f  %11.3f  %9.1f%%  %13.3g  %13.3g\n", j.joint, j.trials_identified,
                summary.solved, j.error_over_sigma_mean, j.error_over_sigma_std, 100 * j.coverage_95, j.rms_error_rad,
                j.rms_sigma_rad);
  }
  std::printf("wrote %s, %s\n", (out / "montecarlo.yaml").string().c_str(), (out / "montecarlo.html").string().c_str());
  return 0;
}

const RegisterCommand registration{"montecarlo", 35, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("montecarlo",
                                 "Check the reported sigma: N simulated calibrations (new noise, offsets, fixture "
                                 "placement each), solved as calibrate solves; writes montecarlo.yaml and .html");
  auto args = std::make_shared<MonteCarloArgs>();
  cmd->add_option("--scenario", args->scenario, "Scenario file (CONTRACT.md §8; optional montecarlo: ranges)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--trials", args->trials, "Number of trials (>= 1)")->required();
  cmd->add_option("--out", args->out, "Output directory")->required();
  cmd->add_option("--jobs", args->jobs, "Threads (the result does not depend on it)")->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the run; trial t uses a seed derived from it and t")
      ->capture_default_str();
  cmd->add_flag("--session", args->session,
                "Run the full closed-loop servo session per trial (slow) instead of aligning on the truth");
  return std::function<int()>([args]() { return run_montecarlo(*args); });
}};

}  // namespace
}  // namespace pointcal::app
