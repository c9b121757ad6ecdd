// The session on the default scenario, measured (not timed tests):
//   BM_DefaultSession: all poses of the scenario (32); counters: aligned,
//     planned, median and max moves per aligned pose, robot seconds.
//   BM_Sweep*: convergence rate (aligned / planned, 6 poses) against the error
//     of the initial fixture estimate (translation mm, rotation deg about z,
//     with and without per-pose re-localisation), the laser-mount and
//     hand-eye errors of the truth, and PSD noise.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>

#include "pointcal/servo/session.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/sim/world.hpp"

namespace {

using namespace pointcal;

struct NullSink final : servo::RecordSink {
  void append(const servo::Record&) override {}
  void append_frame(const cv::Mat&, servo::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return {}; }
};

const sim::Scenario& scenario() {
  static const sim::Scenario s = sim::load_scenario(POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml");
  return s;
}

servo::SessionOptions options_of(const sim::Scenario& s) {
  servo::SessionOptions o;
  o.view_joints = s.session.view_joints;
  for (const auto& [t, n] : s.session.poses_per_target) o.plan.poses_per_target[t] = n;
  o.plan.distance_min_mm = s.session.distance_range_mm[0];
  o.plan.distance_max_mm = s.session.distance_range_mm[1];
  o.plan.roll_min_rad = s.session.roll_range_rad[0];
  o.plan.roll_max_rad = s.session.roll_range_rad[1];
  return o;
}

servo::SessionSummary run(const sim::Scenario& s, const servo::SessionOptions& o) {
  auto world = sim::make_world(s);
  NullSink sink;
  servo::Session session({s.robot, s.laser, s.camera, s.fixture}, o);
  return session.run({world->arm(), world->psds(), world->camera(), world->laser()}, sink);
}

void count(benchmark::State& state, const servo::SessionSummary& summary) {
  std::vector<int> moves;
  for (const auto& p : summary.poses)
    if (p.result == servo::PoseResult::aligned) moves.push_back(p.moves);
  std::sort(moves.begin(), moves.end());
  state.counters["planned"] = summary.planned;
  state.counters["aligned"] = summary.aligned;
  state.counters["rate"] = summary.planned ? double(summary.aligned) / summary.planned : 0.0;
  state.counters["moves_median"] = moves.empty() ? 0 : moves[moves.size() / 2];
  state.counters["moves_max"] = moves.empty() ? 0 : moves.back();
  state.counters["robot_s"] = summary.seconds;
  state.counters["moves_after_sighting"] = summary.moves_after_first_sighting;
}

void BM_DefaultSession(benchmark::State& state) {
  auto o = options_of(scenario());
  o.fine.tolerance_mm = state.range(0) * 1e-3;
  for (auto _ : state) count(state, run(scenario(), o));
}
BENCHMARK(BM_DefaultSession)->Arg(5)->Arg(10)->Iterations(1)->Unit(benchmark::kSecond);

servo::SessionOptions small(const sim::Scenario& s) {
  auto o = options_of(s);
  o.plan.poses_per_target = {{"A", 2}, {"B", 2}, {"P", 2}};
  return o;
}

// Arg 0: translation error (mm, along (1,1,1)/sqrt3); 1: rotation error (deg about fixture z);
// 2: 1 = re-localise at each pose.
void BM_SweepFixtureEstimate(benchmark::State& state) {
  const auto& s = scenario();
  auto o = small(s);
  Eigen::Isometry3d T = s.truth.T_base_fixture;
  T.translation() += state.range(0) * Eigen::Vector3d(1, 1, 1).normalized();
  T.linear() = T.linear() * Eigen::AngleAxisd(state.range(1) * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  o.initial_T_base_fixture = T;
  o.relocalise_each_pose = state.range(2) != 0;
  for (auto _ : state) count(state, run(s, o));
}
BENCHMARK(BM_SweepFixtureEstimate)
    ->ArgsProduct({{0, 5, 20}, {0}, {1}})
    ->ArgsProduct({{0}, {10, 45, 90}, {0, 1}})
    ->Iterations(1)->Unit(benchmark::kSecond);

// Arg 0: laser mount error, 0.1 mm + 0.1 mrad units on top of the truth's; 1: hand-eye error, same units.
void BM_SweepMountAndHandEye(benchmark::State& state) {
  auto s = scenario();
  kinematics::LaserBeam laser = s.truth.laser ? *s.truth.laser : s.laser;
  laser.origin_flange_mm += 0.1 * state.range(0) * Eigen::Vector3d(1, -1, 0);
  laser.direction_flange = (laser.direction_flange + 1e-4 * state.range(0) * Eigen::Vector3d(1, 1, 0)).normalized();
  s.truth.laser = laser;
  Eigen::Isometry3d he = s.truth.T_flange_camera ? *s.truth.T_flange_camera : s.camera.T_flange_camera;
  he.translation() += 0.1 * state.range(1) * Eigen::Vector3d(1, 1, 0);
  he.linear() = he.linear() * Eigen::AngleAxisd(1e-4 * state.range(1), Eigen::Vector3d::UnitX()).toRotationMatrix();
  s.truth.T_flange_camera = he;
  const auto o = small(s);
  for (auto _ : state) count(state, run(s, o));
}
BENCHMARK(BM_SweepMountAndHandEye)
    ->Args({0, 0})->Args({20, 0})->Args({50, 0})->Args({0, 20})->Args({0, 50})
    ->Iterations(1)->Unit(benchmark::kSecond);

// Arg: PSD noise in um.
void BM_SweepPsdNoise(benchmark::State& state) {
  auto s = scenario();
  s.world.psd_noise_mm = state.range(0) * 1e-3;
  const auto o = small(s);
  for (auto _ : state) count(state, run(s, o));
}
BENCHMARK(BM_SweepPsdNoise)->Arg(1)->Arg(2)->Arg(5)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
BENCHMARK_MAIN();
