// Kinematics speed: FK, Jacobian and closed-form IK (all solutions) of the
// IRB 120, numeric IK of the UR5, and the same FK and Jacobian through orocos
// KDL in the same run, so the ratios can be quoted. The IRB 120 also as the
// general chain read from data/robots/irb120.urdf (DhConvention::general),
// FK, Jet FK and Jacobian, beside its DH path and KDL's chain of the same
// URDF joints. Each benchmark cycles
// through a fixed set of random joint vectors (seeded: the same every run).
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "test_robots.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"

#if __has_include(<ceres/jet.h>)
#include <ceres/jet.h>
#define POINTCAL_BENCH_JET 1
#endif

#ifdef POINTCAL_HAVE_KDL
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/jntarray.hpp>

#include "kdl_chain.hpp"
#endif

using namespace pointcal::kinematics;

namespace {

constexpr int kSamples = 256;

std::vector<Eigen::VectorXd> random_joint_set(const RobotModel& robot, unsigned seed, double margin_rad = 0.05) {
  std::mt19937 rng(seed);
  std::vector<Eigen::VectorXd> set;
  for (int s = 0; s < kSamples; ++s) {
    Eigen::VectorXd q(robot.joint_count());
    for (int i = 0; i < q.size(); ++i) {
      const JointDh& j = robot.joints[static_cast<std::size_t>(i)];
      const double lo = std::max(j.min_rad, -3.1) + margin_rad, hi = std::min(j.max_rad, 3.1) - margin_rad;
      q[i] = std::uniform_real_distribution<double>(lo, hi)(rng);
    }
    set.push_back(q);
  }
  return set;
}

void BM_FK_Irb120(benchmark::State& state) {
  const RobotModel robot = pointcal::test::irb120();
  const auto qs = random_joint_set(robot, 1);
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(flange_pose(robot, qs[k++ % qs.size()]));
  }
}
BENCHMARK(BM_FK_Irb120);

void BM_Jacobian_Irb120(benchmark::State& state) {
  const RobotModel robot = pointcal::test::irb120();
  const auto qs = random_joint_set(robot, 2);
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(geometric_jacobian(robot, qs[k++ % qs.size()]));
  }
}
BENCHMARK(BM_Jacobian_Irb120);

RobotModel irb120_urdf() {
  return pointcal::datasets::read_urdf_robot(std::string(POINTCAL_SOURCE_DIR) + "/data/robots/irb120.urdf", "base_link",
                                             "tool0");
}

// The same joint vectors as BM_FK_Irb120 / BM_Jacobian_Irb120 (the URDF has the DH table's FK).
void BM_FK_Irb120Urdf(benchmark::State& state) {
  const RobotModel robot = irb120_urdf();
  const auto qs = random_joint_set(robot, 1);
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(flange_pose(robot, qs[k++ % qs.size()]));
  }
}
BENCHMARK(BM_FK_Irb120Urdf);

void BM_Jacobian_Irb120Urdf(benchmark::State& state) {
  const RobotModel robot = irb120_urdf();
  const auto qs = random_joint_set(robot, 2);
  std::size_t k = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(geometric_jacobian(robot, qs[k++ % qs.size()]));
  }
}
BENCHMARK(BM_Jacobian_Irb120Urdf);

#ifdef POINTCAL_BENCH_JET
// FK with the 6 joint derivatives carried along: what one auto-diff residual pays.
void BM_FK_Jet6_Irb120(benchmark::State& state) {
  using Jet = ceres::Jet<double, 6>;
  const RobotModel robot = pointcal::test::irb120();
  const auto qs = random_joint_set(robot, 3);
  std::size_t k = 0;
  std::vector<Jet> joints(6);
  for (auto _ : state) {
    const Eigen::VectorXd& q = qs[k++ % qs.size()];
    for (int i = 0; i < 6; ++i) joints[static_cast<std::size_t>(i)] = Jet(q[i], i);
    benchmark::DoNotOptimize(flange_pose<Jet>(robot, std::span<const Jet>(joints)));
  }
}
BENCHMARK(BM_FK_Jet6_Irb120);

void BM_FK_Jet6_Irb120Urdf(benchmark::State& state) {
  using Jet = ceres::Jet<double, 6>;
  const RobotModel robot = irb120_urdf();
  const auto qs = random_joint_set(robot, 3);
  std::size_t k = 0;
  std::vector<Jet> joints(6);
  for (auto _ : state) {
    const Eigen::VectorXd& q = qs[k++ % qs.size()];
    for (int i = 0; i < 6; ++i) joints[static_cast<std::size_t>(i)] = Jet(q[i], i);
    benchmark::DoNotOptimize(flange_pose<Jet>(robot, std::span<const Jet>(joints)));
  }
}
BENCHMARK(BM_FK_Jet6_Irb120Urdf);
#endif

void BM_ClosedFormIk_Irb120(benchmark::State& state) {
  const RobotModel robot = pointcal::test::irb120();
  const auto qs = random_joint_set(robot, 4);
  std::vector<Eigen::Isometry3d> targets;
  for (const auto& q : qs) targets.push_back(flange_pose(robot, q));
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  std::size_t k = 0, solutions = 0, calls = 0;
  for (auto _ : state) {
    const auto s = inverse_kinematics(robot, targets[k++ % targets.size()], zero, zero);
    solutions += s.size();
    ++calls;
    benchmark::DoNotOptimize(s.data());
  }
  state.counters["solutions_per_pose"] = static_cast<double>(solutions) / static_cast<double>(calls);
}
BENCHMARK(BM_ClosedFormIk_Irb120);

// Numeric IK of the UR5 seeded 0.1 rad per joint from the truth: nearest only
// (restarts = 0) and the full search from 16 more starts (the default).
void BM_NumericIk_Ur5(benchmark::State& state) {
  const RobotModel robot = pointcal::test::ur5();
  const auto qs = random_joint_set(robot, 5);
  std::vector<Eigen::Isometry3d> targets;
  std::vector<Eigen::VectorXd> seeds;
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> near(-0.1, 0.1);
  for (const auto& q : qs) {
    targets.push_back(flange_pose(robot, q));
    Eigen::VectorXd seed = q;
    for (int i = 0; i < seed.size(); ++i) seed[i] += near(rng);
    seeds.push_back(seed);
  }
  IkOptions options;
  options.restarts = static_cast<int>(state.range(0));
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  std::size_t k = 0, solutions = 0, calls = 0, found_truth = 0;
  for (auto _ : state) {
    const std::size_t i = k++ % targets.size();
    const auto s = inverse_kinematics(robot, targets[i], zero, seeds[i], options);
    solutions += s.size();
    ++calls;
    if (!s.empty() && (s.front() - qs[i]).cwiseAbs().maxCoeff() < 1e-9) ++found_truth;
  }
  state.counters["solutions_per_pose"] = static_cast<double>(solutions) / static_cast<double>(calls);
  state.counters["nearest_is_truth"] = static_cast<double>(found_truth) / static_cast<double>(calls);
}
BENCHMARK(BM_NumericIk_Ur5)->Arg(0)->Arg(16)->ArgName("restarts");

#ifdef POINTCAL_HAVE_KDL
// KDL's joint arrays of the same seeded joint vectors the pointcal benchmarks use.
std::vector<KDL::JntArray> kdl_joint_set(const RobotModel& robot, unsigned seed) {
  std::vector<KDL::JntArray> qs;
  for (const auto& q : random_joint_set(robot, seed)) {
    KDL::JntArray a(static_cast<unsigned>(robot.joint_count()));
    a.data = q;
    qs.push_back(a);
  }
  return qs;
}

void kdl_fk(benchmark::State& state, const RobotModel& robot) {
  const KDL::Chain chain = pointcal::test::to_kdl_chain(robot);
  KDL::ChainFkSolverPos_recursive fk(chain);
  const std::vector<KDL::JntArray> qs = kdl_joint_set(robot, 1);
  std::size_t k = 0;
  KDL::Frame F;
  for (auto _ : state) {
    fk.JntToCart(qs[k++ % qs.size()], F);
    benchmark::DoNotOptimize(F);
  }
}

void kdl_jacobian(benchmark::State& state, const RobotModel& robot) {
  const KDL::Chain chain = pointcal::test::to_kdl_chain(robot);
  KDL::ChainJntToJacSolver solver(chain);
  const std::vector<KDL::JntArray> qs = kdl_joint_set(robot, 2);
  std::size_t k = 0;
  KDL::Jacobian J(static_cast<unsigned>(robot.joint_count()));
  for (auto _ : state) {
    solver.JntToJac(qs[k++ % qs.size()], J);
    benchmark::DoNotOptimize(J.data.data());
  }
}

void BM_KDL_FK_Irb120(benchmark::State& state) { kdl_fk(state, pointcal::test::irb120()); }
BENCHMARK(BM_KDL_FK_Irb120);
void BM_KDL_Jacobian_Irb120(benchmark::State& state) { kdl_jacobian(state, pointcal::test::irb120()); }
BENCHMARK(BM_KDL_Jacobian_Irb120);
// KDL's chain of the URDF's joints (as kdl_parser builds them: RotAxis joints, origin frames).
void BM_KDL_FK_Irb120Urdf(benchmark::State& state) { kdl_fk(state, irb120_urdf()); }
BENCHMARK(BM_KDL_FK_Irb120Urdf);
void BM_KDL_Jacobian_Irb120Urdf(benchmark::State& state) { kdl_jacobian(state, irb120_urdf()); }
BENCHMARK(BM_KDL_Jacobian_Irb120Urdf);
#endif

}  // namespace

BENCHMARK_MAIN();
