// Solve time of the contact (ball-in-socket) fit, `--model offsets` against
// `--model full`, and of the full model's held-out comparison, against the
// number of placements (1, 3, 9; two sockets of 30 postures each) on a
// simulated Panda (tests/support/contact_simulation.hpp). Read the full
// model as a ratio to the offsets model of the same size in the same run.
#include <benchmark/benchmark.h>

#include "contact_simulation.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/solver/contact_verdict.hpp"

using namespace pointcal;

namespace {

solver::ContactProblem problem_with(int placements) {
  const kinematics::RobotModel robot = datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml");
  std::vector<Eigen::VectorXd> postures(3, Eigen::VectorXd(7));
  postures[0] << 0.2, -0.3, 0.1, -2.3, 0.1, 1.8, 0.4;
  postures[1] << -0.6, 0.2, -0.3, -1.9, 0.3, 2.2, -0.5;
  postures[2] << 0.9, 0.4, 0.2, -1.5, -0.2, 1.6, 1.0;
  auto sim = test::simulate_contacts(robot, Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, postures, 5,
                                     {placements, 30, 50.0, 0.3, 2e-3, 2.0});
  sim.problem.tool_tolerance_mm = 5.0;
  sim.problem.link_tolerance_mm = solver::kDefaultLinkToleranceMm;  // what calibrate --model full assumes
  sim.problem.link_tolerance_rad = solver::kDefaultLinkToleranceRad;
  return sim.problem;
}

void BM_Contact(benchmark::State& state) {
  const solver::ContactProblem problem = problem_with(static_cast<int>(state.range(0)));
  solver::ContactOptions options;
  options.full_model = state.range(1) != 0;
  for (auto _ : state) {
    const solver::ContactResult r = solver::calibrate_contacts(problem, options);
    if (!r.converged) state.SkipWithError(r.status.c_str());
    benchmark::DoNotOptimize(r.offsets_rad.data());
  }
  state.counters["records"] = static_cast<double>(problem.records.size());
}
// Args: placements, model (0 offsets, 1 full).
BENCHMARK(BM_Contact)->ArgsProduct({{1, 3, 9}, {0, 1}})->Unit(benchmark::kMillisecond);

void BM_ContactHeldOutComparison(benchmark::State& state) {
  const solver::ContactProblem problem = problem_with(static_cast<int>(state.range(0)));
  solver::ContactOptions options;
  options.full_model = true;
  for (auto _ : state) benchmark::DoNotOptimize(solver::compare_held_out(problem, options).full_mm);
}
BENCHMARK(BM_ContactHeldOutComparison)->Arg(1)->Arg(3)->Arg(9)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
