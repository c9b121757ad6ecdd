// The session end to end on the simulator (default scenario, few poses):
// poses aligned within tolerance as the truth's own noiseless optics say,
// the records make a dataset that reads back and validates; failure modes
// give their own messages; under random device faults no command ever
// leaves the joint limits and no step beyond the servo limit is ever sent
// except the planned transfers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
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
  std::vector<records::Record> records;
  std::vector<double> true_error_mm;  // noiseless largest chain coordinate at each record
  sim::World* world = nullptr;
  const kinematics::Fixture* fixture = nullptr;
  void append(const records::Record& r) override {
    records.push_back(r);
    const auto ideal = world->ideal_psd_readings();
    double worst = 0;
    for (const auto& id : fixture->targets[fixture->target_index(r.target)].chain)
      worst = std::max({worst, std::abs(ideal.at(id)->x_mm), std::abs(ideal.at(id)->y_mm)});
    true_error_mm.push_back(worst);
  }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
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
  o.noise = s.noise;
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
  // Every planned pose aligns, each reading within the tolerance as measured.
  EXPECT_EQ(summary.aligned, summary.planned);
  for (const auto& r : sink.records)
    for (const auto& [id, reading] : r.psd) {
      EXPECT_LE(std::abs(reading.x_mm), session.options().fine.tolerance_mm) << "record " << r.id << " " << id;
      EXPECT_LE(std::abs(reading.y_mm), session.options().fine.tolerance_mm) << "record " << r.id << " " << id;
    }
  EXPECT_EQ(summary.guard_refusals, 0);
  ASSERT_EQ(static_cast<int>(sink.records.size()), summary.aligned);
  // The tolerance on noisy readings; the noiseless truth within PSD noise + repeatability of it.
  for (double e : sink.true_error_mm) EXPECT_LT(e, session.options().fine.tolerance_mm + 0.03);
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

// The colour cell (data/scenarios/irb120-colour.yaml: a colour camera, a
// red laser, lamps and glints in view) in process, one pose of a line target
// and one of the point target: the session finds the fixture and the spot
// on colour frames and aligns both. The light twin of
// ColourSession.EveryPoseAligns... (the whole `pointcal simulate` of that
// cell), which the sanitizer pass skips for its time.
TEST(ServoSession, AlignsOnTheColourFramesOfARedLaser) {
  const auto scenario = sim::load_scenario(POINTCAL_SOURCE_DIR "/data/scenarios/irb120-colour.yaml");
  ASSERT_TRUE(scenario.world.render.colour.has_value());
  ASSERT_TRUE(scenario.laser.wavelength_nm.has_value());
  auto world = sim::make_world(scenario);
  MemorySink sink;
  sink.world = world.get();
  sink.fixture = &scenario.fixture;
  servo::Session session(cell_of(scenario), options_of(scenario, {{"A", 1}, {"B", 0}, {"P", 1}}));
  const auto summary = session.run({world->arm(), world->psds(), world->camera(), world->laser()}, sink);
  ASSERT_TRUE(summary.fixture_found) << summary.fixture_message;
  EXPECT_EQ(summary.planned, 2);
  for (const auto& p : summary.poses) std::printf("  %s %s moves %d %s\n", p.target.c_str(), servo::to_string(p.result), p.moves, p.message.c_str());
  EXPECT_EQ(summary.aligned, summary.planned);
  ASSERT_EQ(static_cast<int>(sink.records.size()), summary.aligned);
  for (double e : sink.true_error_mm) EXPECT_LT(e, session.options().fine.tolerance_mm + 0.03);
  EXPECT_LT((summary.T_base_fixture.translation() - world->truth().T_base_fixture.translation()).norm(), 5.0);
  EXPECT_EQ(world->camera().grab().channels(), 3) << "the session saw colour frames";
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

// A planned pose the arm cannot reach: the session re-plans each pose under
// its current estimate, finds no IK solution, says so for that pose and goes
// on with the next one without moving for the unreachable one.
TEST(ServoSession, IkFailureIsReportedPerPoseAndTheSessionContinues) {
  const auto scenario = sim::load_scenario(kScenario);
  auto world = sim::make_world(scenario);
  auto options = options_of(scenario, {{"A", 1}, {"B", 0}, {"P", 1}});
  options.initial_T_base_fixture = world->truth().T_base_fixture;
  const auto default_planner = [&](const servo::CellModel& m, const Eigen::Isometry3d& T, const Eigen::VectorXd& q) {
    return servo::plan_poses(m, T, q, options.plan);
  };
  const auto reference_plan = default_planner(cell_of(scenario), *options.initial_T_base_fixture,
                                              world->arm().read_joints());
  ASSERT_EQ(reference_plan.poses.size(), 2u);
  // Five metres along the beam is far outside an IRB 120's reach (0.58 m).
  options.planner = [&](const servo::CellModel& m, const Eigen::Isometry3d& T, const Eigen::VectorXd& q) {
    auto plan = default_planner(m, T, q);
    plan.poses.at(0).distance_mm = 5000.0;
    return plan;
  };
  MemorySink sink;
  sink.world = world.get();
  sink.fixture = &scenario.fixture;
  servo::Session session(cell_of(scenario), options);
  const auto summary = session.run({world->arm(), world->psds(), world->camera(), world->laser()}, sink);
  ASSERT_EQ(summary.poses.size(), 2u);
  const auto& unreachable = summary.poses[0];
  EXPECT_EQ(unreachable.result, servo::PoseResult::ik_failure) << unreachable.message;
  EXPECT_NE(unreachable.message.find("no IK solution"), std::string::npos) << unreachable.message;
  EXPECT_NE(unreachable.message.find("5000"), std::string::npos) << "the message names the pose: " << unreachable.message;
  EXPECT_EQ(unreachable.moves, 0);
  EXPECT_EQ(summary.poses[1].result, servo::PoseResult::aligned) << summary.poses[1].message;
  EXPECT_EQ(sink.records.size(), 1u);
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

/// A PSD that fails for good once it has been read lit `lit_reads` times.
struct DyingPsd final : servo::PsdArray {
  servo::PsdArray& inner;
  std::string id;
  int lit_reads;
  DyingPsd(servo::PsdArray& p, std::string psd, int reads) : inner(p), id(std::move(psd)), lit_reads(reads) {}
  std::map<std::string, std::optional<records::PsdReading>> read() override {
    auto r = inner.read();
    if (r.at(id) && lit_reads-- <= 0) r.at(id).reset();
    return r;
  }
};

TEST(ServoSession, PsdLostIsReportedAfterTheBackOffs) {
  const auto scenario = sim::load_scenario(kScenario);
  auto world = sim::make_world(scenario);
  DyingPsd psds(world->psds(), "PSD1", 8);
  MemorySink sink;
  auto options = options_of(scenario, {{"A", 0}, {"B", 0}, {"P", 1}});
  options.max_reacquisitions = 2;
  servo::Session session(cell_of(scenario), options);
  const auto summary = session.run({world->arm(), psds, world->camera(), world->laser()}, sink);
  ASSERT_EQ(summary.poses.size(), 1u);
  const auto& p = summary.poses[0];
  EXPECT_EQ(p.result, servo::PoseResult::psd_lost) << p.message;
  EXPECT_NE(p.message.find("PSD lost"), std::string::npos) << p.message;
  EXPECT_NE(p.message.find("after 2 re-acquisitions"), std::string::npos) << p.message;
  EXPECT_EQ(p.reacquisitions, 2);
  EXPECT_TRUE(p.final_error_mm.has_value());
  EXPECT_TRUE(sink.records.empty());
}

/// A PSD whose readings flip sign once the light is within `radius_mm` of its
/// centre (its axes wired the wrong way round from then on).
struct FlippingPsd final : servo::PsdArray {
  servo::PsdArray& inner;
  std::string id;
  double radius_mm;
  bool flipped = false;
  FlippingPsd(servo::PsdArray& p, std::string psd, double r) : inner(p), id(std::move(psd)), radius_mm(r) {}
  std::map<std::string, std::optional<records::PsdReading>> read() override {
    auto r = inner.read();
    auto& reading = r.at(id);
    if (!reading) return r;
    if (std::hypot(reading->x_mm, reading->y_mm) < radius_mm && std::hypot(reading->x_mm, reading->y_mm) > 0.05)
      flipped = true;
    if (flipped) reading->x_mm = -reading->x_mm, reading->y_mm = -reading->y_mm;
    return r;
  }
};

TEST(ServoSession, DivergenceIsReported) {
  const auto scenario = sim::load_scenario(kScenario);
  auto world = sim::make_world(scenario);
  FlippingPsd psds(world->psds(), "PSD1", 1.0);
  MemorySink sink;
  sink.world = world.get();
  sink.fixture = &scenario.fixture;
  auto options = options_of(scenario, {{"A", 0}, {"B", 0}, {"P", 1}});
  options.fine.broyden = false;        // Broyden would learn the flip and converge anyway
  options.fine.divergence_ratio = 2.0;  // each step doubles the error: stop before it leaves the PSD
  servo::Session session(cell_of(scenario), options);
  const auto summary = session.run({world->arm(), psds, world->camera(), world->laser()}, sink);
  ASSERT_EQ(summary.poses.size(), 1u);
  const auto& p = summary.poses[0];
  ASSERT_TRUE(psds.flipped);
  EXPECT_EQ(p.result, servo::PoseResult::diverged) << p.message;
  EXPECT_NE(p.message.find("diverged: error grew from"), std::string::npos) << p.message;
  // The error log shows the growth: the last error is more than twice the smallest.
  ASSERT_FALSE(p.error_mm.empty());
  EXPECT_GT(p.error_mm.back(), 2.0 * *std::min_element(p.error_mm.begin(), p.error_mm.end()));
}

/// An arm whose joint 1 cannot move at all once the session has started:
/// its range is the single value `q1` (the planned pose's).
struct StuckJointArm final : servo::RobotArm {
  servo::RobotArm& inner;
  double q1;
  StuckJointArm(servo::RobotArm& a, double q) : inner(a), q1(q) {}
  int joint_count() const override { return inner.joint_count(); }
  std::vector<std::pair<double, double>> joint_limits() const override {
    auto l = inner.joint_limits();
    l[0] = {q1, q1};
    return l;
  }
  Eigen::VectorXd read_joints() override { return inner.read_joints(); }
  Eigen::VectorXd move_to(const Eigen::VectorXd& q) override { return inner.move_to(q); }
};

TEST(ServoSession, JointLimitIsReported) {
  const auto scenario = sim::load_scenario(kScenario);
  auto world = sim::make_world(scenario);
  auto options = options_of(scenario, {{"A", 0}, {"B", 0}, {"P", 1}});
  options.initial_T_base_fixture = world->truth().T_base_fixture;
  options.relocalise_each_pose = false;
  // The session plans from the arm's current joints: plan the same pose here.
  const auto plan = servo::plan_poses(cell_of(scenario), *options.initial_T_base_fixture, world->arm().read_joints(),
                                      options.plan);
  ASSERT_EQ(plan.poses.size(), 1u);
  const auto single = servo::plan_single_pose(cell_of(scenario), *options.initial_T_base_fixture, plan.poses[0],
                                              plan.poses[0].joints, options.plan);
  ASSERT_TRUE(single.has_value());
  StuckJointArm arm(world->arm(), single->joints[0]);
  // The view joints are where the arm starts; the guard allows any transfer.
  MemorySink sink;
  servo::Session session(cell_of(scenario), options);
  const auto summary = session.run({arm, world->psds(), world->camera(), world->laser()}, sink);
  ASSERT_EQ(summary.poses.size(), 1u);
  const auto& p = summary.poses[0];
  EXPECT_EQ(p.result, servo::PoseResult::joint_limit) << p.message;
  EXPECT_NE(p.message.find("blocked by a joint limit (joint 1)"), std::string::npos) << p.message;
  EXPECT_EQ(summary.guard_refusals, 0) << "the controller stops before the guard has to refuse";
}

/// PSDs that drop out and jump at random; an arm that records every command.
struct FaultyPsds final : servo::PsdArray {
  servo::PsdArray& inner;
  std::mt19937 rng;
  FaultyPsds(servo::PsdArray& p, unsigned seed) : inner(p), rng(seed) {}
  std::map<std::string, std::optional<records::PsdReading>> read() override {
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
  std::vector<Eigen::VectorXd> before;  // the readings each command started from
  explicit RecordingArm(servo::RobotArm& a) : inner(a), at(a.read_joints()) {}
  Eigen::VectorXd at;
  int joint_count() const override { return inner.joint_count(); }
  std::vector<std::pair<double, double>> joint_limits() const override { return inner.joint_limits(); }
  Eigen::VectorXd read_joints() override { return inner.read_joints(); }
  Eigen::VectorXd move_to(const Eigen::VectorXd& q) override {
    commands.push_back(q);
    before.push_back(at);
    at = inner.move_to(q);
    return at;
  }
};

// Seeded random faults, several at once: PSD dropouts and spikes, a wrong
// model (the real laser mount degrees off the nominal, so the model's
// Jacobian and predictions are wrong; on odd seeds a PSD with its axes
// flipped), a fixture estimate 20 mm and 20 degrees off. Whatever happens to
// the poses, no command leaves the joint limits and only the transfers (views
// and one per planned pose) exceed the servo step limit.
TEST(ServoSession, NoCommandLeavesTheLimitsUnderRandomFaults) {
  const auto base = sim::load_scenario(kScenario);
  for (unsigned seed = 1; seed <= 4; ++seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> n01;
    auto unit = [&] { return Eigen::Vector3d(n01(rng), n01(rng), n01(rng)).normalized(); };
    auto scenario = base;
    scenario.seed = seed;
    kinematics::LaserBeam laser = scenario.truth.laser ? *scenario.truth.laser : scenario.laser;
    laser.direction_flange = Eigen::AngleAxisd((1.0 + seed % 3) * M_PI / 180, unit()).toRotationMatrix() *
                             laser.direction_flange.normalized();
    laser.origin_flange_mm += 1.5 * unit();
    scenario.truth.laser = laser;
    auto world = sim::make_world(scenario);
    FaultyPsds faulty(world->psds(), seed);
    FlippingPsd flipping(faulty, "PSD2", seed % 2 ? 1e9 : 0.0);
    RecordingArm arm(world->arm());
    MemorySink sink;
    sink.world = world.get();
    sink.fixture = &scenario.fixture;
    auto options = options_of(scenario, {{"A", 1}, {"B", 1}, {"P", 1}});
    options.guard.max_servo_step_rad = 0.005 * seed;
    options.fine.max_iterations = 20;  // the test's time, not its point
    options.coarse.max_iterations = 5;
    if (seed % 2 == 0) {
      Eigen::Isometry3d T = world->truth().T_base_fixture;
      T.translation() += 20.0 * unit();
      T.linear() = Eigen::AngleAxisd(20 * M_PI / 180, unit()).toRotationMatrix() * T.linear();
      options.initial_T_base_fixture = T;
    }
    servo::Session session(cell_of(scenario), options);
    const auto summary = session.run({arm, flipping, world->camera(), world->laser()}, sink);
    const auto limits = world->arm().joint_limits();
    int big_steps = 0;
    for (std::size_t k = 0; k < arm.commands.size(); ++k) {
      const Eigen::VectorXd& q = arm.commands[k];
      ASSERT_TRUE(q.allFinite());
      for (int i = 0; i < q.size(); ++i) {
        ASSERT_GE(q[i], limits[i].first) << "seed " << seed << " joint " << i + 1;
        ASSERT_LE(q[i], limits[i].second) << "seed " << seed << " joint " << i + 1;
      }
      big_steps += (q - arm.before[k]).cwiseAbs().maxCoeff() > options.guard.max_servo_step_rad;
    }
    EXPECT_LE(big_steps, summary.views_tried + summary.planned)
        << "seed " << seed << ": " << summary.views_tried << " views, " << summary.planned << " poses";
    EXPECT_LE(summary.largest_servo_step_rad, options.guard.max_servo_step_rad * (1 + 1e-12));
    EXPECT_GT(arm.commands.size(), 3u) << "seed " << seed << ": the session did move";
    for (const auto& p : summary.poses) {
      std::printf("  seed %u %s %s %s\n", seed, p.target.c_str(), servo::to_string(p.result), p.message.c_str());
      if (p.result != servo::PoseResult::aligned) EXPECT_FALSE(p.message.empty());
    }
  }
}

}  // namespace
