// `pointcal demo [--out DIR]`: the main job on the embedded default scenario:
// simulated session, calibration, report.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/command_registry.hpp"
#include "pointcal/app/embedded_scenario.hpp"
#include "pointcal/app/progress_printer.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/datasets/yaml_node.hpp"

namespace pointcal::app {
namespace {

int run_demo(const std::filesystem::path& out) {
  const auto start = std::chrono::steady_clock::now();
  const sim::Scenario scenario =
      sim::read_scenario(datasets::YamlNode::from_string(embedded_scenario_yaml(), embedded_scenario_name()));
  std::printf("pointcal demo: %s, %s, %d joints; output in %s\n", embedded_scenario_name(), scenario.robot.name.c_str(),
              scenario.robot.joint_count(), out.string().c_str());

  std::printf("[1/3] simulated session: find the fixture, align every planned pose coarse to fine, record\n");
  SimulationJobOptions sim_options;
  sim_options.overwrite = true;
  auto printer = std::make_shared<ProgressPrinter>(stdout);
  sim_options.progress = [printer](const servo::PoseProgress& p) { (*printer)(p); };
  const SimulationJob session = run_simulation_job(scenario, out / "dataset", sim_options);
  printer->finish_line();
  const auto& s = session.summary;
  std::printf("      fixture found from %d view(s); %d of %d poses aligned; %d moves after first sighting "
              "(%.1f per aligned pose); %.1f s of simulated robot time\n",
              s.views_used, s.aligned, s.planned, s.moves_after_first_sighting,
              s.aligned ? double(s.moves_after_first_sighting) / s.aligned : 0.0, s.seconds);
  for (const auto& pose : s.poses) {
    if (pose.result != servo::PoseResult::aligned)
      std::printf("      pose %d (target %s): %s\n", pose.pose_index + 1, pose.target.c_str(), pose.message.c_str());
  }

  std::printf("[2/3] calibration: Ceres, whitened by PSD and joint noise, identifiability and covariance\n");
  CalibrationJobOptions options;
  const CalibrationJob job = run_calibration_job(out / "dataset", out, options);
  std::printf("%s", job.summary.c_str());

  std::printf("[3/3] report: %s (and %s), result: %s\n", job.report_html_path.string().c_str(),
              job.report_markdown_path.string().c_str(), job.result_path.string().c_str());
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("pointcal demo: done in %.1f s of wall time\n", wall);
  if (!job.accepted()) {
    std::fprintf(stderr, "pointcal demo: the calibration was rejected: %s\n", job.verdict.rejection.c_str());
    return kExitRejected;
  }
  return 0;
}

const RegisterCommand registration{"demo", 0, [](CLI::App& app) {
  auto* cmd = app.add_subcommand("demo",
                                 "The main job on the embedded simulated scenario (IRB 120, dual-PSD fixture): "
                                 "simulated session, calibration, report");
  auto out = std::make_shared<std::string>("pointcal-demo");
  cmd->add_option("--out", *out, "Output directory (dataset/, result.yaml, report.html, report.md)")
      ->capture_default_str();
  return std::function<int()>([out]() { return run_demo(*out); });
}};

}  // namespace
}  // namespace pointcal::app
