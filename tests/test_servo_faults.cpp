// Faults during a session. The arm guard against a scripted arm: a refused
// or short move is re-commanded under the same checks and noted, and given
// up after its retries. The session on the simulator with injected faults:
// nothing it records carries a fault (recorded PSD readings against the
// simulator's noiseless truth at that moment), every fault the world injects
// where the session must see it (a refusal, a lost frame) is reported, in
// the pose's record and in the summary, and an independent monitor around
// the arm sees no command outside the limits or beyond the servo step.
// Without faults nothing is reported.
#include <gtest/gtest.h>

#include <algorithm>
#include <deque>

#include "pointcal/servo/arm_guard.hpp"
#include "pointcal/servo/session.hpp"
#include "pointcal/sim/safety_monitor.hpp"
#include "pointcal/sim/scenario.hpp"

namespace {

using namespace pointcal;

// Two joints in [-1, 1]; each call to move_to takes the next behaviour.
struct ScriptedArm final : servo::RobotArm {
  enum class Do { move, refuse, half_way };
  std::deque<Do> script;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(2);
  std::vector<Eigen::VectorXd> commands, positions_at_command;
  int joint_count() const override { return 2; }
  std::vector<std::pair<double, double>> joint_limits() const override { return {{-1, 1}, {-1, 1}}; }
  Eigen::VectorXd read_joints() override { return q; }
  Eigen::VectorXd move_to(const Eigen::VectorXd& target) override {
    commands.push_back(target);
    positions_at_command.push_back(q);
    const Do what = script.empty() ? Do::move : script.front();
    if (!script.empty()) script.pop_front();
    if (what == Do::refuse) throw servo::DeviceRefusal("scripted refusal");
    q = what == Do::half_way ? Eigen::VectorXd(q + 0.5 * (target - q)) : target;
    return q;
  }
};

TEST(ArmGuardFaults, RefusedAndShortMovesAreRecommandedWithinTheStepLimitAndNoted) {
  ScriptedArm arm;
  arm.script = {ScriptedArm::Do::refuse, ScriptedArm::Do::half_way, ScriptedArm::Do::move};
  servo::FaultLog log;
  servo::ArmGuardOptions o;
  o.max_servo_step_rad = 0.05;
  servo::ArmGuard guard(arm, o, &log);
  const Eigen::Vector2d target(0.04, -0.03);
  const auto result = guard.move(target, servo::MoveKind::servo);
  ASSERT_TRUE(result.has_value()) << guard.last_refusal();
  EXPECT_EQ(*result, Eigen::VectorXd(target));
  ASSERT_EQ(log.events().size(), 2u);
  EXPECT_EQ(log.events()[0].kind, records::fault_kind::move_refused);
  EXPECT_EQ(log.events()[1].kind, records::fault_kind::move_stopped_short);
  ASSERT_EQ(arm.commands.size(), 3u);
  for (std::size_t i = 0; i < arm.commands.size(); ++i) {
    EXPECT_EQ(arm.commands[i], Eigen::VectorXd(target));
    EXPECT_LE((arm.commands[i] - arm.positions_at_command[i]).cwiseAbs().maxCoeff(), 0.05);
  }
  EXPECT_EQ(guard.moves(), 2);  // the refused command did not move the arm
}

TEST(ArmGuardFaults, AnArmThatKeepsRefusingIsGivenUpWithoutMoving) {
  ScriptedArm arm;
  arm.script.assign(10, ScriptedArm::Do::refuse);
  servo::FaultLog log;
  servo::ArmGuardOptions o;
  o.max_move_retries = 2;
  servo::ArmGuard guard(arm, o, &log);
  EXPECT_FALSE(guard.move(Eigen::Vector2d(0.01, 0.0), servo::MoveKind::servo).has_value());
  EXPECT_NE(guard.last_refusal().find("refused"), std::string::npos) << guard.last_refusal();
  EXPECT_EQ(log.events().size(), 3u);  // the first command and two re-commands
  EXPECT_EQ(arm.q, Eigen::VectorXd::Zero(2));
  EXPECT_EQ(guard.refused(), 1);
}

TEST(ArmGuardFaults, AShortStopBeyondTheLimitOfTheRecommandIsStillChecked) {
  // The re-command starts where the arm stopped: a target now outside the step limit is refused, not sent.
  ScriptedArm arm;
  arm.script = {ScriptedArm::Do::half_way};
  servo::FaultLog log;
  servo::ArmGuardOptions o;
  o.max_servo_step_rad = 0.05;
  servo::ArmGuard guard(arm, o, &log);
  ASSERT_TRUE(guard.move(Eigen::Vector2d(0.04, 0.0), servo::MoveKind::servo).has_value());
  EXPECT_EQ(arm.commands.size(), 2u);
  for (std::size_t i = 0; i < arm.commands.size(); ++i)
    EXPECT_LE((arm.commands[i] - arm.positions_at_command[i]).cwiseAbs().maxCoeff(), 0.05);
}

const char* kScenario = POINTCAL_SOURCE_DIR "/data/scenarios/irb120-dual-psd.yaml";

struct TruthSink final : servo::RecordSink {
  sim::World* world = nullptr;
  const kinematics::Fixture* fixture = nullptr;
  std::vector<records::Record> records;
  std::vector<double> worst_vs_truth_mm;  // recorded chain reading minus the noiseless one, worst coordinate
  void append(const records::Record& r) override {
    records.push_back(r);
    const auto ideal = world->ideal_psd_readings();
    double worst = 0;
    for (const auto& id : fixture->targets[fixture->target_index(r.target)].chain) {
      if (!ideal.at(id) || !r.psd.count(id)) {
        worst = 1e9;
        continue;
      }
      worst = std::max({worst, std::abs(ideal.at(id)->x_mm - r.psd.at(id).x_mm),
                        std::abs(ideal.at(id)->y_mm - r.psd.at(id).y_mm)});
    }
    worst_vs_truth_mm.push_back(worst);
  }
  void append_frame(const cv::Mat&, records::CameraFrame) override {}
  std::string save_record_image(const cv::Mat&, int) override { return {}; }
};

servo::SessionOptions short_session(const sim::Scenario& s) {
  servo::SessionOptions o;
  o.view_joints = s.session.view_joints;
  o.plan.poses_per_target = {{"A", 1}, {"B", 1}, {"P", 2}};
  o.plan.distance_min_mm = s.session.distance_range_mm[0];
  o.plan.distance_max_mm = s.session.distance_range_mm[1];
  return o;
}

struct Faulted {
  servo::SessionSummary summary;
  std::map<std::string, int> injected;
  TruthSink sink;
  int unsafe = 0, commands = 0;
};

void run_faulted(const sim::FaultRates& rates, std::uint64_t seed, Faulted& out) {
  sim::Scenario scenario = sim::load_scenario(kScenario);
  scenario.seed = seed;
  scenario.world.faults = rates;
  auto world = sim::make_world(scenario);
  const servo::SessionOptions options = short_session(scenario);
  sim::SafetyMonitorArm monitor(world->arm(), options.guard.max_servo_step_rad, options.guard.max_transfer_step_rad);
  out.sink.world = world.get();
  out.sink.fixture = &scenario.fixture;
  servo::Session session({scenario.robot, scenario.laser, scenario.camera, scenario.fixture}, options);
  out.summary = session.run({monitor, world->psds(), world->camera(), world->laser()}, out.sink);
  out.injected = world->injected_faults();
  out.unsafe = monitor.unsafe();
  out.commands = monitor.commands();
  for (const auto& v : monitor.violations()) ADD_FAILURE() << v;
  out.sink.fixture = nullptr;
  out.sink.world = nullptr;
}

// Each record carries exactly its pose's faults, and the summary lists them all.
void expect_faults_in_records(const Faulted& f) {
  std::size_t in_poses = 0;
  for (const auto& pose : f.summary.poses) {
    in_poses += pose.faults.size();
    if (!pose.record_id) continue;
    const auto it = std::find_if(f.sink.records.begin(), f.sink.records.end(),
                                 [&](const records::Record& r) { return r.id == *pose.record_id; });
    ASSERT_NE(it, f.sink.records.end());
    ASSERT_TRUE(it->alignment.has_value());
    EXPECT_EQ(it->alignment->pose_index, pose.pose_index);
    ASSERT_EQ(it->alignment->faults.size(), pose.faults.size());
    for (std::size_t k = 0; k < pose.faults.size(); ++k) EXPECT_EQ(it->alignment->faults[k].message, pose.faults[k].message);
  }
  EXPECT_GE(f.summary.faults.size(), in_poses);
}

TEST(SessionFaults, PsdDropoutsAndSpikesAreReportedAndNeverRecorded) {
  sim::FaultRates rates;
  rates.psd_dropout = 0.05;
  rates.psd_spike = 0.05;
  Faulted f;
  run_faulted(rates, 3, f);
  ASSERT_TRUE(f.summary.fixture_found) << f.summary.fixture_message;
  ASSERT_GT(f.injected["psd_dropout"] + f.injected["psd_spike"], 0);
  const auto reported = records::count_faults(f.summary.faults);
  EXPECT_GT(reported.count(records::fault_kind::psd_dropout) + reported.count(records::fault_kind::psd_spike), 0u);
  // Reported faults are real ones: never more PSD faults than the world injected.
  EXPECT_LE(reported.count("psd_spike") ? reported.at("psd_spike") : 0, f.injected["psd_spike"] + f.injected["psd_dropout"]);
  ASSERT_GT(f.sink.records.size(), 0u);
  // A spike is 0.5 mm; what is recorded is within noise (2 um, 1 um quantum) of the truth.
  for (double worst : f.sink.worst_vs_truth_mm) EXPECT_LT(worst, 0.02);
  expect_faults_in_records(f);
  EXPECT_EQ(f.unsafe, 0);
}

TEST(SessionFaults, RefusedMovesAndLostFramesAreAllReportedAndNoCommandIsUnsafe) {
  sim::FaultRates rates;
  rates.move_refused = 0.1;  // per move: the short session makes ~40 of them
  rates.move_short = 0.05;
  rates.frame_lost = 0.2;
  rates.tag_occluded = 0.2;
  rates.false_tag = 0.1;
  rates.second_spot = 0.1;
  Faulted f;
  run_faulted(rates, 5, f);
  ASSERT_TRUE(f.summary.fixture_found) << f.summary.fixture_message;
  const auto reported = records::count_faults(f.summary.faults);
  auto n = [](const std::map<std::string, int>& m, const char* k) { return m.count(k) ? m.at(k) : 0; };
  ASSERT_GT(f.injected["move_refused"] + f.injected["frame_lost"], 0);
  // The session sees every refusal and every lost frame: the device says so.
  EXPECT_EQ(n(reported, records::fault_kind::move_refused), f.injected["move_refused"]);
  EXPECT_EQ(n(reported, records::fault_kind::frame_lost), f.injected["frame_lost"]);
  // A stop short is seen when it exceeds the arrival tolerance: never more often than injected.
  EXPECT_LE(n(reported, records::fault_kind::move_stopped_short), f.injected["move_short"]);
  EXPECT_EQ(f.unsafe, 0);
  EXPECT_GT(f.commands, 0);
  for (double worst : f.sink.worst_vs_truth_mm) EXPECT_LT(worst, 0.02);
  expect_faults_in_records(f);
}

TEST(SessionFaults, WithoutFaultsNothingIsReported) {
  Faulted f;
  run_faulted(sim::FaultRates{}, 3, f);
  ASSERT_TRUE(f.summary.fixture_found);
  for (const auto& e : f.summary.faults) ADD_FAILURE() << e.kind << ": " << e.message;
  EXPECT_TRUE(f.injected.empty());
}

}  // namespace
