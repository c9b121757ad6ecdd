// Solve time of the full model and the paper baseline against the record
// count (8, 32, 128, 1024) on the default cell; the full model uses DENSE_QR
// since every parameter is global (its cost grows linearly with the records).
// BM_WholeKinematicModel: `--model full` (the joint origins' errors too,
// priors 1 mm / 5 mrad, analysed), to be read against BM_FullModel/N/1 of the
// same run.
#include <benchmark/benchmark.h>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/paper_method.hpp"

using namespace pointcal;

namespace {
solver::CalibrationProblem problem_with(int records) {
  const test::TrueWorld world = test::default_world(1);
  const int a = records * 3 / 8, b = records * 3 / 8, p = records - a - b;
  solver::CalibrationProblem problem;
  problem.robot = world.robot;
  problem.laser = test::default_laser();
  problem.fixture = test::dual_psd_fixture();
  problem.records = test::aligned_records(world, test::random_pose_specs(world.fixture, {a, b, p}, 2), {}, 3);
  problem.T_base_fixture_guess = world.T_base_fixture;
  return problem;
}

void BM_FullModel(benchmark::State& state) {
  const solver::CalibrationProblem problem = problem_with(static_cast<int>(state.range(0)));
  solver::SolverOptions options;
  options.analyse = state.range(1) != 0;
  for (auto _ : state) {
    const solver::CalibrationResult r = solver::calibrate(problem, options);
    if (!r.converged) state.SkipWithError(r.status.c_str());
    benchmark::DoNotOptimize(r.offsets_rad.data());
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_FullModel)->ArgsProduct({{8, 32, 128, 1024}, {0, 1}})->Unit(benchmark::kMillisecond)->Complexity();

void BM_WholeKinematicModel(benchmark::State& state) {
  solver::CalibrationProblem problem = problem_with(static_cast<int>(state.range(0)));
  problem.link_tolerance_mm = solver::kDefaultLinkToleranceMm;  // what calibrate --model full assumes
  problem.link_tolerance_rad = solver::kDefaultLinkToleranceRad;
  solver::SolverOptions options;
  options.full_model = true;
  for (auto _ : state) {
    const solver::CalibrationResult r = solver::calibrate(problem, options);
    if (!r.converged) state.SkipWithError(r.status.c_str());
    benchmark::DoNotOptimize(r.offsets_rad.data());
  }
}
BENCHMARK(BM_WholeKinematicModel)->Arg(32)->Arg(128)->Arg(1024)->Unit(benchmark::kMillisecond);

void BM_PaperMethod(benchmark::State& state) {
  const solver::CalibrationProblem problem = problem_with(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    const solver::CalibrationResult r = solver::calibrate_paper(problem);
    benchmark::DoNotOptimize(r.offsets_rad.data());
  }
}
BENCHMARK(BM_PaperMethod)->Arg(8)->Arg(32)->Arg(128)->Arg(1024)->Unit(benchmark::kMillisecond);
}  // namespace

BENCHMARK_MAIN();
