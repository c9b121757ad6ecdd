// `pointcal simulate --scenario FILE --out DIR [--seed N] [--save-images]`:
// the closed-loop session against the simulator, recorded as a dataset.
// `--resume DIR` instead of `--out DIR` continues an interrupted one.
#include <cstdio>
#include <filesystem>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/app/progress_printer.hpp"
#include "pointcal/app/simulation_job.hpp"

namespace pointcal::app {
namespace {

struct SimulateArgs {
  std::string scenario;
  std::string out;
  std::string resume;
  std::optional<std::int64_t> seed;  // signed: CLI11 would wrap -3 into a huge unsigned
  bool save_images = false;
  bool overwrite = false;
};

int run_simulate(const SimulateArgs& args) {
  sim::Scenario scenario = sim::load_scenario(args.scenario);
  if (args.seed) {
    if (*args.seed < 0) throw std::invalid_argument("--seed: expected an integer >= 0, got " + std::to_string(*args.seed));
    scenario.seed = static_cast<std::uint64_t>(*args.seed);
  }
  if (args.out.empty() == args.resume.empty())
    throw std::invalid_argument("simulate: give exactly one of --out DIR (a new session) and --resume DIR");
  SimulationJobOptions options;
  options.save_images = args.save_images;
  options.overwrite = args.overwrite;
  options.resume = !args.resume.empty();
  const std::string dir = options.resume ? args.resume : args.out;
  auto printer = std::make_shared<ProgressPrinter>(stderr);
  options.progress = [printer](const servo::PoseProgress& p) { (*printer)(p); };
  const SimulationJob job = run_simulation_job(scenario, dir, options);
  printer->finish_line();
  const auto& s = job.summary;
  if (options.resume)
    std::fprintf(stderr, "simulate: resumed with %d records; %d planned poses already recorded were skipped\n",
                 job.records_before, s.skipped);
  for (const auto& m : s.plan_messages) std::fprintf(stderr, "simulate: plan: %s\n", m.c_str());
  std::fprintf(stderr, "simulate: %d of %d poses aligned, %d records in %s; %d moves after first sighting, %.1f s of robot time\n",
               s.aligned, s.planned, job.records, (job.dataset_dir / "dataset.yaml").string().c_str(),
               s.moves_after_first_sighting, s.seconds);
  for (const auto& pose : s.poses) {
    if (pose.result != servo::PoseResult::aligned)
      std::fprintf(stderr, "simulate: pose %d (target %s): %s\n", pose.pose_index + 1, pose.target.c_str(),
                   pose.message.c_str());
  }
  if (!s.faults.empty()) {
    std::string counts;
    for (const auto& [kind, n] : records::count_faults(s.faults)) counts += (counts.empty() ? "" : ", ") + kind + " " + std::to_string(n);
    std::fprintf(stderr, "simulate: faults met: %s\n", counts.c_str());
  }
  return job.records > 0 ? 0 : 1;
}

const RegisterCommand registration{"simulate", 10, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("simulate",
                                 "Run the closed-loop alignment session against the simulator and record a dataset");
  auto args = std::make_shared<SimulateArgs>();
  cmd->add_option("--scenario", args->scenario, "Scenario file (CONTRACT.md §8)")->required()->check(CLI::ExistingFile);
  auto* out = cmd->add_option("--out", args->out, "Output dataset directory");
  cmd->add_option("--resume", args->resume,
                  "Continue the interrupted session in this dataset directory (same scenario and --seed): the\n"
                  "planned poses it recorded are skipped, the rest run and are appended")
      ->excludes(out);
  cmd->add_option("--seed", args->seed, "Seed (overrides the scenario's)");
  cmd->add_flag("--save-images", args->save_images, "Keep the camera frames in the dataset (contract frames:)");
  cmd->add_flag("--overwrite", args->overwrite, "Replace an existing dataset in --out");
  return std::function<int()>([args]() { return run_simulate(*args); });
}};

}  // namespace
}  // namespace pointcal::app
