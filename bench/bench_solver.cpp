// Solve time of the full model and the paper baseline against the record
// count (8, 32, 128, 1024) on the default cell; the full model uses DENSE_QR
// since every parameter is global (its cost grows linearly with the records).
// BM_WholeKinematicModel: `--model full` (the joint origins' errors too,
// priors 1 mm / 5 mrad, analysed), to be read against BM_FullModel/N/1 of the
// same run.
#include <benchmark/benchmark.h>

#include "aligned_poses.hpp"
#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/chain_residual.hpp"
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
  int iterations = 0;
  for (auto _ : state) {
    const solver::CalibrationResult r = solver::calibrate(problem, options);
    if (!r.converged) state.SkipWithError(r.status.c_str());
    benchmark::DoNotOptimize(r.offsets_rad.data());
    iterations = r.iterations;
  }
  state.counters["solver_iterations"] = iterations;  // Ceres iterations of one calibrate, every stage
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
// One evaluation of every record's residual and Jacobian (what one solver
// iteration costs), 1024 records of the default cell at the true values:
// the solver's cost function (ChainResidual::Create, the chain rule through
// small Jets) against Ceres' dynamic auto-diff of the whole path
// (CreateAutoDiff), the baseline, in the same run. Arg: 0 auto-diff, 1 the solver's.
void BM_ResidualJacobian(benchmark::State& state) {
  const solver::CalibrationProblem problem = problem_with(1024);
  const auto robot = std::make_shared<const kinematics::RobotModel>(problem.robot);
  std::vector<std::unique_ptr<ceres::CostFunction>> costs;
  for (const records::Record& record : problem.records) {
    const kinematics::Target& target =
        problem.fixture.targets[static_cast<std::size_t>(problem.fixture.target_index(record.target))];
    std::vector<Eigen::Isometry3d> drawn;
    std::vector<Eigen::Vector2d> readings;
    for (const std::string& id : target.chain) {
      drawn.push_back(problem.fixture.psds[static_cast<std::size_t>(problem.fixture.psd_index(id))].T_fixture_psd);
      readings.emplace_back(record.psd.at(id).x_mm, record.psd.at(id).y_mm);
    }
    const int rows = 2 * static_cast<int>(readings.size());
    const solver::ChainResidual residual(robot, problem.laser, drawn, std::vector<bool>(drawn.size(), true),
                                         record.joints, readings, Eigen::MatrixXd::Identity(rows, rows));
    costs.emplace_back(state.range(0) ? solver::ChainResidual::Create(residual)
                                      : solver::ChainResidual::CreateAutoDiff(residual));
  }
  std::vector<double> offsets(6, 0.0), laser(4, 0.0);
  std::vector<std::vector<double>> psd(problem.fixture.psds.size(), std::vector<double>(4, 0.0));
  const Eigen::Quaterniond q(problem.T_base_fixture_guess->linear());
  std::vector<double> rotation{q.x(), q.y(), q.z(), q.w()};
  const Eigen::Vector3d t = problem.T_base_fixture_guess->translation();
  std::vector<double> translation{t.x(), t.y(), t.z()};
  std::vector<double> residuals(8), jacobian(8 * 64);
  int pass = 0;
  for (auto _ : state) {
    ++pass;
    for (std::size_t r = 0; r < costs.size(); ++r) {
      const ceres::CostFunction& cost = *costs[r];
      std::vector<double*> blocks, jacobians;
      for (double& d : offsets) blocks.push_back(&d);
      blocks.push_back(rotation.data());
      blocks.push_back(translation.data());
      for (std::size_t k = 0; k + 6 + 3 < cost.parameter_block_sizes().size(); ++k) blocks.push_back(psd[k].data());
      blocks.push_back(laser.data());
      int column = 0;
      for (int size : cost.parameter_block_sizes()) {
        jacobians.push_back(jacobian.data() + column);
        column += cost.num_residuals() * size;
      }
      offsets[0] = 1e-9 * static_cast<double>(pass % 2);  // a new arm each pass, as in a solve's iterations
      benchmark::DoNotOptimize(cost.Evaluate(blocks.data(), residuals.data(), jacobians.data()));
    }
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(costs.size()));
}
BENCHMARK(BM_ResidualJacobian)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);
}  // namespace

BENCHMARK_MAIN();
