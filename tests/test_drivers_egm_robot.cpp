// The EGM sensor side against the simulated controller peer over loopback
// UDP, with the simulator's arm behind the peer: moves settle where the
// in-process simulator settles (same seed, same noise draws), the speed and
// step limits hold on our side, and every failure is a clear DriverError.
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <mutex>
#include <thread>

#include "drivers_peers.hpp"
#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/egm_robot.hpp"
#include "pointcal/drivers/peers/egm_controller_peer.hpp"

namespace pointcal::drivers {
namespace {

using Clock = std::chrono::steady_clock;

EgmRobotOptions fast_options() {
  EgmRobotOptions o;
  o.local = {"127.0.0.1", 0};
  o.max_speed_rad_s = 2.0;
  o.settle_s = 0.03;
  o.receive_timeout_s = 0.3;
  o.connect_timeout_s = 2.0;
  o.move_timeout_margin_s = 1.0;
  return o;
}

struct Cell {
  std::unique_ptr<sim::World> world = test::default_world();
  std::mutex mutex;
  std::unique_ptr<EgmRobot> robot;
  std::unique_ptr<peers::EgmControllerPeer> peer;

  explicit Cell(EgmRobotOptions options = fast_options(), double controller_speed = 4.0) {
    robot = std::make_unique<EgmRobot>(world->arm().joint_limits(), options);
    peers::EgmControllerPeerOptions p;
    p.sensor = robot->local_endpoint();
    p.cycle_s = 0.002;
    p.speed_rad_s = controller_speed;
    p.arm_mutex = &mutex;
    peer = std::make_unique<peers::EgmControllerPeer>(world->arm(), p);
  }
};

Eigen::VectorXd offset_target(const Eigen::VectorXd& q, double by) {
  Eigen::VectorXd t = q;
  for (int i = 0; i < t.size(); ++i) t[i] += (i % 2 == 0 ? by : -by) * (1.0 + 0.1 * i);
  return t;
}

void expect_error(const std::function<void()>& f, DriverErrorKind kind, const std::string& fragment) {
  test::expect_driver_error(f, kind, "EGM robot", fragment);
}

TEST(EgmRobot, ReadsTheControllersFeedback) {
  Cell cell;
  const Eigen::VectorXd q = cell.robot->read_joints();
  // Degrees on the wire, rad here: equal to the world's readings to rounding.
  EXPECT_LT((q - cell.world->readings()).cwiseAbs().maxCoeff(), 1e-12);
  const EgmControllerState s = cell.robot->state();
  EXPECT_EQ(s.motors, egm::MotorState::on);
  EXPECT_EQ(s.mci, egm::MciState::running);
}

TEST(EgmRobot, MoveSettlesWhereTheInProcessSimulatorSettles) {
  Cell cell;
  auto reference = test::default_world();  // same scenario, same seed, driven in process
  const Eigen::VectorXd start = cell.robot->read_joints();
  const Eigen::VectorXd target = offset_target(start, 0.1);
  const auto t0 = Clock::now();
  const Eigen::VectorXd settled = cell.robot->move_to(target);
  const double seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  const Eigen::VectorXd expected = reference->arm().move_to(target);

  EXPECT_LT((settled - expected).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_LT((settled - target).cwiseAbs().maxCoeff(), fast_options().position_tolerance_rad);
  // One sensor move is one arm move, so the true joints scatter by the same draw.
  EXPECT_EQ(cell.world->motion_count().moves, 1);
  EXPECT_LT((cell.world->true_joint_variables() - reference->true_joint_variables()).cwiseAbs().maxCoeff(), 1e-9);
  // Speed limit on our side: the largest joint travel at 2 rad/s, plus the settle time.
  const double travel = (target - start).cwiseAbs().maxCoeff();
  EXPECT_GE(seconds, travel / 2.0 + 0.03 - 0.005);
  EXPECT_LT(seconds, 2.0);
  EXPECT_EQ(cell.robot->motion_count().moves, 1);
}

TEST(EgmRobot, RefusesTargetsOutsideTheLimitsOrTheStepLimitWithoutMoving) {
  EgmRobotOptions options = fast_options();
  options.max_move_rad = 0.05;
  Cell cell(options);
  Eigen::VectorXd q = cell.robot->read_joints();
  Eigen::VectorXd beyond = q;
  beyond[2] = cell.world->arm().joint_limits()[2].second + 0.01;
  try {
    cell.robot->move_to(beyond);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("joint 3"), std::string::npos) << e.what();
  }
  Eigen::VectorXd far = q;
  far[4] += 0.08;
  try {
    cell.robot->move_to(far);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("max_move_rad"), std::string::npos) << e.what();
  }
  EXPECT_THROW(cell.robot->move_to(Eigen::VectorXd::Zero(5)), std::invalid_argument);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  EXPECT_EQ(cell.world->motion_count().moves, 0);
  EXPECT_LT((cell.robot->read_joints() - q).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(EgmRobot, ControllerNotInEgmModeIsAWrongModeError) {
  Cell cell;
  const Eigen::VectorXd q = cell.robot->read_joints();
  cell.peer->set_modes(egm::MotorState::off, egm::MciState::running, egm::RapidState::running);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  expect_error([&] { cell.robot->move_to(offset_target(q, 0.01)); }, DriverErrorKind::wrong_mode, "MOTORS_OFF");
  cell.peer->set_modes(egm::MotorState::on, egm::MciState::stopped, egm::RapidState::running);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  expect_error([&] { cell.robot->move_to(offset_target(q, 0.01)); }, DriverErrorKind::wrong_mode, "MCI_STOPPED");
  EXPECT_EQ(cell.world->motion_count().moves, 0);
}

TEST(EgmRobot, LeavingEgmDuringAMoveStopsIt) {
  // The controller follows at 1 rad/s, so the 0.45 rad move lasts about half a
  // second: the mode change 40 ms in lands mid-move even on a loaded machine
  // (at 4 rad/s the arm could finish and count a move before the flip).
  Cell cell(fast_options(), 1.0);
  const Eigen::VectorXd q = cell.robot->read_joints();
  auto move = std::async(std::launch::async, [&] { return cell.robot->move_to(offset_target(q, 0.3)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(40));
  cell.peer->set_modes(egm::MotorState::on, egm::MciState::error, egm::RapidState::stopped);
  expect_error([&] { move.get(); }, DriverErrorKind::wrong_mode, "during the move");
  EXPECT_EQ(cell.world->motion_count().moves, 0);
}

TEST(EgmRobot, LostLinkIsATimeoutBeforeAndDuringAMove) {
  Cell cell;
  const Eigen::VectorXd q = cell.robot->read_joints();
  auto move = std::async(std::launch::async, [&] { return cell.robot->move_to(offset_target(q, 0.3)); });
  std::this_thread::sleep_for(std::chrono::milliseconds(40));
  cell.peer->set_silent(true);
  expect_error([&] { move.get(); }, DriverErrorKind::timeout, "during the move");
  expect_error([&] { cell.robot->read_joints(); }, DriverErrorKind::timeout, "no message from the controller");
}

TEST(EgmRobot, NoControllerIsATimeoutNamingTheRapidSetUp) {
  EgmRobotOptions options = fast_options();
  options.connect_timeout_s = 0.1;
  EgmRobot robot(test::default_world()->arm().joint_limits(), options);
  expect_error([&] { robot.read_joints(); }, DriverErrorKind::timeout, "EGMRunJoint");
}

TEST(EgmRobot, AnArmThatDoesNotSettleInTimeIsATimeout) {
  // The controller follows at 0.05 rad/s while we ramp at 2 rad/s: the feedback
  // lags far behind and the move's time budget runs out.
  EgmRobotOptions options = fast_options();
  options.move_timeout_margin_s = 0.2;
  Cell cell(options, 0.05);
  const Eigen::VectorXd q = cell.robot->read_joints();
  expect_error([&] { cell.robot->move_to(offset_target(q, 0.2)); }, DriverErrorKind::timeout, "did not settle");
}

TEST(EgmRobot, WrongJointCountIsAProtocolError) {
  EgmRobotOptions options = fast_options();
  auto world = test::default_world();
  auto limits = world->arm().joint_limits();
  limits.pop_back();  // a 5-joint model against a 6-joint controller
  EgmRobot robot(limits, options);
  std::mutex mutex;
  peers::EgmControllerPeerOptions p;
  p.sensor = robot.local_endpoint();
  p.arm_mutex = &mutex;
  peers::EgmControllerPeer peer(world->arm(), p);
  expect_error([&] { robot.read_joints(); }, DriverErrorKind::protocol, "reports 6 joints");
}

}  // namespace
}  // namespace pointcal::drivers
