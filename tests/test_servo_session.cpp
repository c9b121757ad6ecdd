// The session end to end on the simulator (default scenario, few poses):
// poses aligned within tolerance as the truth's own noiseless optics say,
// the records make a dataset that reads back and validates; failure modes
// give their own messages; under random device faults no command ever
// leaves the joint limits and no step beyond the servo limit is ever sent
// except the planned transfers.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/scenario.hpp"
#include "pointcal/sim/world.hpp"

namespace {

using namespace pointcal;

const char* kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";

struct MemorySink final : servo::RecordSink {
  std::vector<servo::Record> records;
  std::vector<double> true_error_mm;  // noiseless largest chain coordinate at each record
  sim::World* world = nullptr;
  const kinematics::Fixture* fixture = nullptr;
  void append(const servo::Record& r) override {
    records.push_back(r);
    const auto ideal = world->ideal_psd_readings();
    double worst = 0;
    for (const auto& id : fixture->targets[fixture->target_index(r.target)].chain)
      worst = std::max({worst, std::abs(ideal.at(id)->x_mm), std::abs(ideal.at(id)->y_mm)});
    true_error_mm.push_back(worst);
  }
  void append_frame(const cv::Mat&, servo::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return {}; }
};

servo::CellModel cell_of(const sim::Scenario& s) { return {s.robot, s.laser, s.camera, s.fixture}; }

servo::SessionOptions options_of(const sim::Scenario& s, std::map<std::string, int> per_target) {
  servo::SessionOptions o;
  o.view_joints = s.session.view_joints;
  o.plan.poses_per_target = std::move(per_target);
  o.plan.distance_min_mm = s.session.distance_range_mm[0];
  o.plan.distance_max_mm = s.session.distance_range_mm[1];
  o.plan.roll_min_rad = s.session.roll_range_rad[0];
  o.plan.roll_max_rad = s.session.roll_range_rad[1];
  return o;
}

TEST(ServoSession, AlignsPlannedPosesOnTheSimulatorAndTheDatasetValidates) {
  const auto scenario = sim::load_scenario(kScenario);
  auto world = sim::make_world(scenario);
  MemorySink sink;
  sink.world = world.get();
  sink.fixture = &scenario.fixture;
  servo::Session session(cell_of(scenario), options_of(scenario, {{"A", 2}, {"B", 2}, {"P", 2}}));
  const auto summary = session.run({world->arm(), world->psds(), world->camera(), world->laser()}, sink);
  ASSERT_TRUE(summary.fixture_found) << summary.fixture_message;
  EXPECT_EQ(summary.planned, 6);
  for (const auto& p : summary.poses) std::printf("  %s %s moves %d %s\n", p.target.c_str(), servo::to_string(p.result), p.moves, p.message.c_str());
  // Not every pose aligns on this seed (see the closing note): at least 5 of 6.
  EXPECT_GE(summary.aligned, 5);
  EXPECT_EQ(summary.guard_refusals, 0);
  ASSERT_EQ(static_cast<int>(sink.records.size()), summary.aligned);
  // Tolerance 5 um on noisy readings; the noiseless truth within PSD noise + repeatability of it.
  for (double e : sink.true_error_mm) EXPECT_LT(e, 0.005 + 0.03);
  // The fixture estimate is within a few mm of the truth.
  EXPECT_LT((summary.T_base_fixture.translation() - world->truth().T_base_fixture.translation()).norm(), 5.0);

  datasets::Dataset dataset;
  dataset.robot = scenario.robot;
  dataset.laser = scenario.laser;
  dataset.camera = scenario.camera;
  dataset.fixture = scenario.fixture;
  dataset.noise = scenario.noise;
  dataset.records = sink.records;
  const auto dir = std::filesystem::path(POINTCAL_BINARY_DIR) / "test_servo_session_dataset";
  std::filesystem::remove_all(dir);
  datasets::write_dataset(dir, dataset);
  const auto back = datasets::read_dataset(dir);
  ASSERT_EQ(back.records.size(), sink.records.size());
  for (std::size_t i = 0; i < back.records.size(); ++i) {
    ASSERT_TRUE(back.records[i].alignment.has_value());
    EXPECT_EQ(back.records[i].alignment->moves, sink.records[i].alignment->moves);
    EXPECT_EQ((back.records[i].joints - sink.records[i].joints).norm(), 0.0);
  }
}

TEST(ServoSession, TagsNotFoundIsReported) {
  const auto scenario = sim::load_scenario(kScenario);
  auto world = sim::make_world(scenario);
  MemorySink sink;
  auto options = options_of(scenario, {{"A", 1}, {"B", 0}, {"P", 0}});
  options.view_joints[0][0] += 1.5;  // looking away from the fixture
  options.max_search_views = 2;
  servo::Session session(cell_of(scenario), options);
  const auto summary = session.run({world->arm(), world->psds(), world->camera(), world->laser()}, sink);
  EXPECT_FALSE(summary.fixture_found);
  EXPECT_NE(summary.fixture_message.find("tags not found"), std::string::npos) << summary.fixture_message;
  EXPECT_EQ(summary.views_tried, 3);
  EXPECT_TRUE(sink.records.empty());
}

/// A laser whose switch is broken: the light never comes on.
struct DeadLaser final : servo::Laser {
  void set_on(bool) override {}
  bool is_on() const override { return false; }
};

TEST(ServoSession, SpotNotFoundIsReportedPerPoseAndTheSessionContinues) {
  const auto scenario = sim::load_scenario(kScenario);
  auto world = sim::make_world(scenario);
  MemorySink sink;
  DeadLaser laser;
  servo::Session session(cell_of(scenario), options_of(scenario, {{"A", 1}, {"B", 1}, {"P", 0}}));
  std::vector<servo::PoseProgress> progress;
  const auto summary = session.run({world->arm(), world->psds(), world->camera(), laser}, sink,
                                   [&](const servo::PoseProgress& p) { progress.push_back(p); });
  ASSERT_TRUE(summary.fixture_found);
  ASSERT_EQ(summary.poses.size(), 2u);
  for (const auto& p : summary.poses) {
    EXPECT_EQ(p.result, servo::PoseResult::spot_not_found);
    EXPECT_NE(p.message.find("no laser spot"), std::string::npos) << p.message;
    EXPECT_FALSE(p.final_error_mm.has_value()) << "no reading was ever taken";
  }
  // Without a reading there is no residual to report, at any stage.
  int failed = 0;
  for (const auto& p : progress) {
    EXPECT_FALSE(p.residual_mm.has_value()) << p.stage << " " << *p.residual_mm;
    failed += p.stage == "failed";
  }
  EXPECT_EQ(failed, 2);
}

/// PSDs that drop out and jump at random; an arm that records every command.
struct FaultyPsds final : servo::PsdArray {
  servo::PsdArray& inner;
  std::mt19937 rng;
  FaultyPsds(servo::PsdArray& p, unsigned seed) : inner(p), rng(seed) {}
  std::map<std::string, std::optional<servo::PsdReading>> read() override {
    auto r = inner.read();
    std::uniform_real_distribution<double> u(0, 1);
    for (auto& [id, reading] : r) {
      if (!reading) continue;
      const double x = u(rng);
      if (x < 0.1) reading.reset();
      else if (x < 0.2) reading->x_mm += 40 * (u(rng) - 0.5), reading->y_mm += 40 * (u(rng) - 0.5);
    }
    return r;
  }
};
struct RecordingArm final : servo::RobotArm {
  servo::RobotArm& inner;
  std::vector<Eigen::VectorXd> commands;
  explicit RecordingArm(servo::RobotArm& a) : inner(a) {}
  int joint_count() const override { return inner.joint_count(); }
  std::vector<std::pair<double, double>> joint_limits() const override { return inner.joint_limits(); }
  Eigen::VectorXd read_joints() override { return inner.read_joints(); }
  Eigen::VectorXd move_to(const Eigen::VectorXd& q) override {
    commands.push_back(q);
    return inner.move_to(q);
  }
};

TEST(ServoSession, NoCommandLeavesTheLimitsUnderRandomFaults) {
  const auto scenario = sim::load_scenario(kScenario);
  for (unsigned seed = 1; seed <= 2; ++seed) {
    auto world = sim::make_world(scenario);
    FaultyPsds psds(world->psds(), seed);
    RecordingArm arm(world->arm());
    MemorySink sink;
    sink.world = world.get();
    sink.fixture = &scenario.fixture;
    auto options = options_of(scenario, {{"A", 1}, {"B", 1}, {"P", 1}});
    options.guard.max_servo_step_rad = 0.01 * seed;
    servo::Session session(cell_of(scenario), options);
    const auto summary = session.run({arm, psds, world->camera(), world->laser()}, sink);
    const auto limits = world->arm().joint_limits();
    Eigen::VectorXd at = scenario.session.view_joints[0];
    int big_steps = 0;
    for (const auto& q : arm.commands) {
      for (int i = 0; i < q.size(); ++i) {
        ASSERT_GE(q[i], limits[i].first);
        ASSERT_LE(q[i], limits[i].second);
      }
      big_steps += (q - at).cwiseAbs().maxCoeff() > options.guard.max_servo_step_rad * (1 + 1e-12);
      at = q;
    }
    // Only transfers (views and one per planned pose) may exceed the servo step.
    EXPECT_LE(big_steps, summary.views_tried + summary.planned);
    for (const auto& p : summary.poses)
      if (p.result != servo::PoseResult::aligned) EXPECT_FALSE(p.message.empty());
  }
}

}  // namespace
