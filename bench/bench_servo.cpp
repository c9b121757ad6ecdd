// The session on the simulator, measured (not timed tests):
//   BM_DefaultSession/<tolerance um>/<noise model>: every planned pose of the
//     default scenario, planned as `pointcal simulate` plans them (50 um is
//     the shipped fine tolerance, 5 um the former one); counters: aligned,
//     planned, median and max moves per aligned pose (transfer included),
//     robot seconds. Noise model 0 is the
//     baseline of the same run: no known noise (no landing filter, no
//     read gating) and no refinement from aligned beams.
//   BM_Sweep*: convergence rate (aligned / planned) over `kTrials` worlds
//     (seeds 1..kTrials: manufacturing errors, scatter and noise draws), 3
//     poses each (one per target, the first of each target: the ones that
//     cannot lean on earlier beams), against the error of the initial
//     fixture estimate (translation along a per-trial random direction;
//     rotation about fixture x, y or z, sign alternating per trial), the
//     laser-mount and hand-eye errors of the truth, and the PSD noise.
// Reproduce: build/bench/bench_servo (the table in docs/PERFORMANCE.md);
// one filter: --benchmark_filter=DefaultSession.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "pointcal/app/simulation_job.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/sim/world.hpp"

namespace {

using namespace pointcal;

constexpr int kTrials = 8;

struct NullSink final : servo::RecordSink {
  void append(const records::Record&) override {}
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return {}; }
};

const sim::Scenario& scenario() {
  static const sim::Scenario s = sim::load_scenario(POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml");
  return s;
}

// The session exactly as `pointcal simulate` runs it (observability planner,
// the scenario's protocol and tolerances).
servo::SessionOptions options_of(const sim::Scenario& s) { return app::session_options_from_scenario(s); }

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
  state.counters["moves_median"] = moves.empty() ? 0 : moves[moves.size() / 2];
  state.counters["moves_max"] = moves.empty() ? 0 : moves.back();
  state.counters["robot_s"] = summary.seconds;
  state.counters["moves_after_sighting"] = summary.moves_after_first_sighting;
}

// Arg 0: tolerance (um); 1: 1 = the session as shipped, 0 = baseline (no noise model, no refinement).
void BM_DefaultSession(benchmark::State& state) {
  auto o = options_of(scenario());
  o.fine.tolerance_mm = state.range(0) * 1e-3;
  if (state.range(1) == 0) {
    o.noise.reset();
    o.refine_from_aligned = false;
  }
  for (auto _ : state) count(state, run(scenario(), o));
}
BENCHMARK(BM_DefaultSession)->ArgsProduct({{5, 50}, {1, 0}})->Iterations(1)->Unit(benchmark::kSecond);

// Runs kTrials worlds (seed 1..kTrials) with `setup(trial, scenario, options)`; rate = aligned / planned.
template <class Setup>
void sweep(benchmark::State& state, Setup setup) {
  for (auto _ : state) {
    int planned = 0, aligned = 0, fixture_lost = 0;
    std::vector<int> moves;
    for (int trial = 1; trial <= kTrials; ++trial) {
      auto s = scenario();
      s.seed = static_cast<std::uint64_t>(trial);
      auto o = options_of(s);
      o.plan.poses_per_target = {{"A", 1}, {"B", 1}, {"P", 1}};
      o.planner = {};  // three poses: the servo's spread planner (too few to rank by observability)
      setup(trial, s, o);
      const auto summary = run(s, o);
      fixture_lost += !summary.fixture_found;
      planned += summary.planned;
      aligned += summary.aligned;
      for (const auto& p : summary.poses)
        if (p.result == servo::PoseResult::aligned) moves.push_back(p.moves);
    }
    std::sort(moves.begin(), moves.end());
    state.counters["trials"] = kTrials;
    state.counters["planned"] = planned;
    state.counters["rate"] = planned ? double(aligned) / planned : 0.0;
    state.counters["moves_median"] = moves.empty() ? 0 : moves[moves.size() / 2];
    state.counters["no_fixture"] = fixture_lost;
  }
}

// Arg 0: translation error (mm); 1: rotation error (deg); 2: rotation axis (0 x, 1 y, 2 z of the fixture).
void BM_SweepFixtureEstimate(benchmark::State& state) {
  sweep(state, [&](int trial, sim::Scenario& s, servo::SessionOptions& o) {
    std::mt19937 rng(static_cast<unsigned>(trial));
    std::normal_distribution<double> n01;
    const Eigen::Vector3d direction = Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized();
    const double sign = trial % 2 ? 1.0 : -1.0;
    Eigen::Isometry3d T = s.truth.T_base_fixture;
    T.translation() += static_cast<double>(state.range(0)) * direction;
    T.linear() = T.linear() * Eigen::AngleAxisd(sign * static_cast<double>(state.range(1)) * M_PI / 180,
                                                Eigen::Vector3d::Unit(static_cast<int>(state.range(2))))
                                  .toRotationMatrix();
    o.initial_T_base_fixture = T;
  });
}
BENCHMARK(BM_SweepFixtureEstimate)
    ->ArgsProduct({{0, 5, 10, 20}, {0}, {2}})
    ->ArgsProduct({{0}, {10, 30, 60, 90}, {0, 1, 2}})
    ->Iterations(1)->Unit(benchmark::kSecond);

// Arg 0: laser mount error on top of the truth's, in units of 0.5 mm + 0.5 deg
// (random directions per trial); 1: hand-eye error, same units.
void BM_SweepMountAndHandEye(benchmark::State& state) {
  sweep(state, [&](int trial, sim::Scenario& s, servo::SessionOptions&) {
    std::mt19937 rng(static_cast<unsigned>(100 + trial));
    std::normal_distribution<double> n01;
    auto unit = [&] { return Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized(); };
    const double k_mount = 0.5 * static_cast<double>(state.range(0)), k_eye = 0.5 * static_cast<double>(state.range(1));
    kinematics::LaserBeam laser = s.truth.laser ? *s.truth.laser : s.laser;
    Eigen::Vector3d shift = unit();
    shift -= shift.dot(laser.direction_flange.normalized()) * laser.direction_flange.normalized();
    laser.origin_flange_mm += k_mount * shift.normalized();
    laser.direction_flange =
        Eigen::AngleAxisd(k_mount * M_PI / 180, unit()).toRotationMatrix() * laser.direction_flange.normalized();
    s.truth.laser = laser;
    Eigen::Isometry3d he = s.truth.T_flange_camera ? *s.truth.T_flange_camera : s.camera.T_flange_camera;
    he.translation() += k_eye * unit();
    he.linear() = he.linear() * Eigen::AngleAxisd(k_eye * M_PI / 180, unit()).toRotationMatrix();
    s.truth.T_flange_camera = he;
  });
}
BENCHMARK(BM_SweepMountAndHandEye)
    ->Args({0, 0})->Args({1, 0})->Args({2, 0})->Args({4, 0})->Args({0, 1})->Args({0, 2})->Args({0, 4})
    ->Iterations(1)->Unit(benchmark::kSecond);

// Arg: PSD noise in um (the session is told it, as the scenario's noise: block would).
void BM_SweepPsdNoise(benchmark::State& state) {
  sweep(state, [&](int, sim::Scenario& s, servo::SessionOptions& o) {
    s.world.psd_noise_mm = static_cast<double>(state.range(0)) * 1e-3;
    s.noise.psd_mm = s.world.psd_noise_mm;
    o.noise = s.noise;
  });
}
BENCHMARK(BM_SweepPsdNoise)->Arg(1)->Arg(2)->Arg(5)->Arg(10)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
BENCHMARK_MAIN();
