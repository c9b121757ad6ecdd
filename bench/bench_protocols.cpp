// Which poses to take (issue 8): predicted sigma per joint, condition number,
// moves and session time of calibration protocols on the default scenario,
// by the solver's linearised covariance (solver/observability.hpp) with the
// calibration job's model and two stricter ones. Prints a Markdown table
// (docs/PROTOCOLS.md). Not a timing benchmark: every figure is predicted,
// and moves and robot time per pose are from bench_servo's measured default session.
// --levers: the job model's sigma over the planning space's levers (cone,
// stand-off distance, counts, direction grid, IK branches, cone axis).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/servo/observability_planner.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/solver/observability.hpp"

using namespace pointcal;

namespace {

// bench_servo, default session at the 50 um fine tolerance (docs/PERFORMANCE.md):
// 62 moves after the first sighting and 59.9 s of robot time for 48 aligned poses.
constexpr double kMovesPerPose = 62.0 / 48.0;
constexpr double kSecondsPerPose = 59.9 / 48.0;

struct Protocol {
  std::string name;
  int a = 0, b = 0, p = 0;
  bool observability = false;
  double cone_max_rad = 0.40;
};

// One setting of the planning space's levers (--levers): what the P poses
// may use and how many poses of each target are taken.
struct Levers {
  std::string name;
  int a = 4, b = 4, p = 24;
  double cone_max_rad = 0.6;
  double distance_min_mm = 100.0, distance_max_mm = 250.0;
  int cone_rings = 2, cone_azimuths = 6, ik_branches = 2, distance_steps = 4;
  bool cone_axis_normal = false;  // cone about the PSD's normal instead of fixture -z
};

struct Model {
  std::string name;
  solver::SolverOptions options;
};

}  // namespace

// Predicted sigma (job model) of observability plans over the levers.
void print_levers(const sim::Scenario& scenario, const servo::CellModel& model, const Eigen::Isometry3d& T_base_fixture,
                  const Eigen::VectorXd& q_reference, const servo::SessionOptions& session) {
  // Name: A + B + P counts, cone max (rad, about fixture -z unless "normal"),
  // distance range (mm); "3 x 12" rings x azimuths of the cone (else 2 x 6).
  const std::vector<Levers> levers = {
      {"4 + 4 + 24 P, cone 0.6, 100-250 (reference)"},
      {"4 + 4 + 24 P, cone 0.4, 100-250", 4, 4, 24, 0.4},
      {"4 + 4 + 24 P, cone 0.8, 100-250", 4, 4, 24, 0.8},
      {"4 + 4 + 24 P, cone 1.0, 100-250", 4, 4, 24, 1.0},
      {"4 + 4 + 24 P, cone 0.8, 100-250, 3 x 12", 4, 4, 24, 0.8, 100, 250, 3, 12},
      {"4 + 4 + 24 P, cone 0.8, 100-250, 3 x 12, 4 IK branches", 4, 4, 24, 0.8, 100, 250, 3, 12, 4},
      {"4 + 4 + 24 P, cone 0.8 about the PSD normal, 100-250, 3 x 12", 4, 4, 24, 0.8, 100, 250, 3, 12, 2, 4, true},
      {"4 + 4 + 24 P, cone 0.6, 100-300", 4, 4, 24, 0.6, 100, 300},
      {"4 + 4 + 24 P, cone 0.6, 100-350", 4, 4, 24, 0.6, 100, 350},
      {"4 + 4 + 24 P, cone 0.6, 100-400", 4, 4, 24, 0.6, 100, 400},
      {"4 + 4 + 24 P, cone 0.6, 100-400, 3 x 12, 7 distances", 4, 4, 24, 0.6, 100, 400, 3, 12, 2, 7},
      {"4 + 4 + 24 P, cone 0.6, 100-450, 3 x 12, 8 distances", 4, 4, 24, 0.6, 100, 450, 3, 12, 2, 8},
      {"4 + 4 + 24 P, cone 0.7, 100-350", 4, 4, 24, 0.7, 100, 350},
      {"2 + 2 + 28 P, cone 0.6, 100-400", 2, 2, 28, 0.6, 100, 400},
      {"6 + 6 + 28 P, cone 0.6, 100-400", 6, 6, 28, 0.6, 100, 400},
      {"4 + 4 + 32 P, cone 0.6, 100-400", 4, 4, 32, 0.6, 100, 400},
      {"4 + 4 + 40 P, cone 0.6, 100-400", 4, 4, 40, 0.6, 100, 400},
      {"4 + 4 + 56 P, cone 0.8, 100-250, 3 x 12", 4, 4, 56, 0.8, 100, 250, 3, 12},
      {"4 + 4 + 88 P, cone 0.8, 100-400, 3 x 12, 7 distances", 4, 4, 88, 0.8, 100, 400, 3, 12, 2, 7},
  };
  const solver::SolverOptions job = app::default_job_solver_options();
  std::printf("\n| levers (observability, job model) | poses | candidates P | d2 | d3 | d4 | d5 | condition |\n");
  std::printf("|---|---|---|---|---|---|---|---|\n");
  for (const Levers& l : levers) {
    servo::PosePlanOptions plan = session.plan;
    plan.poses_per_target = {{"A", l.a}, {"B", l.b}, {"P", l.p}};
    plan.cone_max_rad = l.cone_max_rad;
    plan.distance_min_mm = l.distance_min_mm;
    plan.distance_max_mm = l.distance_max_mm;
    plan.distance_steps = l.distance_steps;
    plan.cone_rings = l.cone_rings;
    plan.cone_azimuths = l.cone_azimuths;
    plan.ik_branches = l.ik_branches;
    if (l.cone_axis_normal) {
      const auto& target = model.fixture.targets.back();
      const auto& psd = model.fixture.psds[static_cast<std::size_t>(model.fixture.psd_index(target.chain[0]))];
      plan.cone_axis_fixture = -psd.T_fixture_psd.linear().col(2);
    }
    try {
      solver::PredictedUncertainty u;
      const servo::PosePlan chosen =
          servo::plan_poses_by_observability(model, T_base_fixture, q_reference, plan, scenario.noise, {job}, &u);
      if (chosen.poses.empty()) throw std::runtime_error("no feasible candidate in this planning space");
      std::string cells;
      for (int j = 1; j < 5; ++j) {
        const auto& s = u.offset_sigma_rad[static_cast<std::size_t>(j)];
        char buf[32];
        std::snprintf(buf, sizeof buf, s ? " %.3g |" : " - |", s ? *s * 1e6 : 0.0);
        cells += buf;
      }
      const auto found = chosen.feasible_candidates.find("P");
      std::printf("| %s | %zu | %d |%s %.3g |\n", l.name.c_str(), chosen.poses.size(),
                  found != chosen.feasible_candidates.end() ? found->second : 0, cells.c_str(), u.condition_number);
    } catch (const std::exception& e) {
      std::printf("| %s | planning failed: %s |\n", l.name.c_str(), e.what());
    }
    std::fflush(stdout);
  }
}

int main(int argc, char** argv) {
  bool levers = false;
  std::string file = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--levers") levers = true;
    else file = argv[i];
  }
  const sim::Scenario scenario = sim::load_scenario(file);
  const servo::CellModel model{scenario.robot, scenario.laser, scenario.camera, scenario.fixture};
  const Eigen::Isometry3d T_base_fixture = scenario.truth.T_base_fixture;  // what vision gives, to ~1 mm
  const Eigen::VectorXd q_reference = scenario.session.view_joints.front();
  const servo::SessionOptions session = app::session_options_from_scenario(scenario);
  if (levers) {
    print_levers(scenario, model, T_base_fixture, q_reference, session);
    return 0;
  }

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
      {"12 + 12 + 8 P (first default)", 12, 12, 8, false},
      {"obs 8 + 8", 8, 8, 0, true},
      {"obs 8 + 8 + 8 P", 8, 8, 8, true},
      {"obs 12 + 12 + 8 P", 12, 12, 8, true},
      {"obs 16 + 16 + 8 P", 16, 16, 8, true},
      {"obs 8 + 8 + 16 P", 8, 8, 16, true},
      {"obs 8 + 8 + 16 P, cone 0.6", 8, 8, 16, true, 0.6},
      {"obs 4 + 4 + 24 P, cone 0.6", 4, 4, 24, true, 0.6},
      {"obs 4 + 4 + 32 P, cone 0.6", 4, 4, 32, true, 0.6},
      {"obs 4 + 4 + 40 P, cone 0.6 (default)", 4, 4, 40, true, 0.6},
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
                    ? servo::plan_poses_by_observability(model, T_base_fixture, q_reference, plan, scenario.noise, {m.options}).poses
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
      problem.records = servo::aligned_stand_ins(model, poses);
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
