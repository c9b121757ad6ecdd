// Which poses to take (issue 8): predicted sigma per joint, condition number,
// moves and session time of calibration protocols on the default scenario,
// by the solver's linearised covariance (solver/observability.hpp) with the
// calibration job's model and two stricter ones. Prints a Markdown table
// (docs/PROTOCOLS.md). Not a timing benchmark: every figure is predicted,
// and moves and robot time per pose are bench_servo's measured medians.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/observability_planner.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/solver/observability.hpp"

using namespace pointcal;

namespace {

// bench_servo, default scenario, 5 um tolerance: 7 moves (median) and
// 179 s / 23 aligned poses of robot time per pose.
constexpr double kMovesPerPose = 7.0;
constexpr double kSecondsPerPose = 179.0 / 23.0;

struct Protocol {
  std::string name;
  int a = 0, b = 0, p = 0;
  bool observability = false;
  double cone_max_rad = 0.40;
};

struct Model {
  std::string name;
  solver::SolverOptions options;
};

}  // namespace

int main(int argc, char** argv) {
  const std::string file = argc > 1 ? argv[1] : POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";
  const sim::Scenario scenario = sim::load_scenario(file);
  const servo::CellModel model{scenario.robot, scenario.laser, scenario.camera, scenario.fixture};
  const Eigen::Isometry3d T_base_fixture = scenario.truth.T_base_fixture;  // what vision gives, to ~1 mm
  const Eigen::VectorXd q_reference = scenario.session.view_joints.front();
  const servo::SessionOptions session = app::session_options_from_scenario(scenario);

  std::vector<Model> models;
  models.push_back({"job (mount + PSDs free)", app::default_job_solver_options()});
  solver::SolverOptions mount_exact = app::default_job_solver_options();
  mount_exact.free_laser_mount = false;
  models.push_back({"mount exact, PSDs free", mount_exact});
  models.push_back({"all exact", solver::SolverOptions{}});

  const std::vector<Protocol> protocols = {
      {"original: 2 + 2 on two lines", 2, 2, 0, false},
      {"8 + 8", 8, 8, 0, false},
      {"8 + 8 + 8 P", 8, 8, 8, false},
      {"16 + 16", 16, 16, 0, false},
      {"16 + 16 + 8 P", 16, 16, 8, false},
      {"12 + 12 + 8 P (scenario)", 12, 12, 8, false},
      {"obs 8 + 8", 8, 8, 0, true},
      {"obs 8 + 8 + 8 P", 8, 8, 8, true},
      {"obs 12 + 12 + 8 P", 12, 12, 8, true},
      {"obs 16 + 16 + 8 P", 16, 16, 8, true},
      {"obs 8 + 8 + 16 P", 8, 8, 16, true},
      {"obs 8 + 8 + 16 P, cone 0.6", 8, 8, 16, true, 0.6},
      {"obs 4 + 4 + 24 P, cone 0.6", 4, 4, 24, true, 0.6},
  };

  std::printf("Scenario %s; sigma in urad (1e-6 rad); '-' = gauge (not identifiable).\n\n", file.c_str());
  std::printf("| protocol | planner | model | poses | d2 | d3 | d4 | d5 | d6 | condition | moves | robot time |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const Protocol& protocol : protocols) {
    servo::PosePlanOptions plan = session.plan;
    plan.poses_per_target = {{"A", protocol.a}, {"B", protocol.b}, {"P", protocol.p}};
    plan.cone_max_rad = protocol.cone_max_rad;
    for (const Model& m : models) {
      const auto start = std::chrono::steady_clock::now();
      std::vector<servo::PlannedPose> poses;
      try {
        poses = protocol.observability
                    ? app::plan_poses_by_observability(model, T_base_fixture, q_reference, plan, scenario.noise, m.options).poses
                    : servo::plan_poses(model, T_base_fixture, q_reference, plan).poses;
      } catch (const std::exception& e) {
        std::printf("| %s | | %s | planning failed: %s |\n", protocol.name.c_str(), m.name.c_str(), e.what());
        continue;
      }
      const double plan_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      solver::CalibrationProblem problem;
      problem.robot = scenario.robot;
      problem.laser = scenario.laser;
      problem.fixture = scenario.fixture;
      problem.records = app::aligned_stand_ins(model, poses);
      problem.noise = scenario.noise;
      problem.T_base_fixture_guess = T_base_fixture;
      std::string cells;
      double condition = 0;
      try {
        const solver::PredictedUncertainty u = solver::predict_uncertainty(problem, m.options);
        for (int j = 1; j < 6; ++j) {
          const auto& s = u.offset_sigma_rad[static_cast<std::size_t>(j)];
          char buf[32];
          if (s) std::snprintf(buf, sizeof buf, " %.3g |", *s * 1e6);
          else std::snprintf(buf, sizeof buf, " - |");
          cells += buf;
        }
        condition = u.condition_number;
      } catch (const std::exception& e) {
        cells = " singular | | | | |";
        condition = INFINITY;
      }
      const int n = static_cast<int>(poses.size());
      std::printf("| %s | %s (%.1f s) | %s | %d |%s %.3g | %.0f | %.0f s |\n", protocol.name.c_str(),
                  protocol.observability ? "observability" : "spread", plan_s, m.name.c_str(), n, cells.c_str(),
                  condition, kMovesPerPose * n, kSecondsPerPose * n);
      std::fflush(stdout);
    }
  }
  return 0;
}
