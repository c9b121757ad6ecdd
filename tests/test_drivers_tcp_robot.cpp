// The line-based TCP robot protocol: the client against the reference server
// over loopback, the simulator's arm behind it. Moves land where the
// in-process simulator lands (same seed); every failure is a clear error.
#include <gtest/gtest.h>

#include <mutex>

#include "drivers_peers.hpp"
#include "pointcal/drivers/driver_error.hpp"
#include "pointcal/drivers/peers/tcp_robot_server.hpp"
#include "pointcal/drivers/socket.hpp"
#include "pointcal/drivers/tcp_robot.hpp"

namespace pointcal::drivers {
namespace {

struct Cell {
  std::unique_ptr<sim::World> world = test::default_world();
  std::mutex mutex;
  std::unique_ptr<peers::TcpRobotServer> server;
  explicit Cell(bool with_laser = true) {
    peers::TcpRobotServerOptions o;
    o.arm_mutex = &mutex;
    server = std::make_unique<peers::TcpRobotServer>(world->arm(), with_laser ? &world->laser() : nullptr, o);
  }
  TcpRobotOptions client_options() const {
    TcpRobotOptions o;
    o.server = server->local_endpoint();
    o.reply_timeout_s = 0.3;
    o.move_timeout_s = 1.0;
    return o;
  }
};

void expect_error(const std::function<void()>& f, DriverErrorKind kind, const std::string& fragment) {
  test::expect_driver_error(f, kind, "TCP robot", fragment);
}

TEST(TcpRobot, HelloLimitsAndJointsComeFromTheArmBehindTheServer) {
  Cell cell;
  TcpRobot robot(cell.client_options());
  EXPECT_EQ(robot.joint_count(), 6);
  const auto limits = cell.world->arm().joint_limits();
  for (int i = 0; i < 6; ++i) {
    EXPECT_EQ(robot.joint_limits()[i], limits[i]);  // shortest round-trip text: exact
  }
  EXPECT_EQ(robot.read_joints(), cell.world->readings());
  EXPECT_TRUE(robot.state().ready);
}

TEST(TcpRobot, ModelLimitsTightenTheServersAndAWrongJointCountIsRefused) {
  Cell cell;
  auto tighter = cell.world->arm().joint_limits();
  tighter[1] = {-0.5, 0.5};
  {
    TcpRobot robot(cell.client_options(), tighter);
    EXPECT_EQ(robot.joint_limits()[1], std::make_pair(-0.5, 0.5));
  }  // the server serves one client at a time
  tighter.pop_back();
  expect_error([&] { TcpRobot r(cell.client_options(), tighter); }, DriverErrorKind::protocol, "robot model has 5");
}

TEST(TcpRobot, MovesLandWhereTheInProcessSimulatorLands) {
  Cell cell;
  auto reference = test::default_world();
  TcpRobot robot(cell.client_options());
  Eigen::VectorXd q = robot.read_joints();
  for (int k = 0; k < 3; ++k) {
    q[k] += 0.05;
    q[5 - k] -= 0.02;
    EXPECT_EQ(robot.move_to(q), reference->arm().move_to(q));
  }
  EXPECT_LT((cell.world->true_joint_variables() - reference->true_joint_variables()).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(robot.motion_count().moves, 3);
  EXPECT_EQ(cell.server->moves(), 3);
}

TEST(TcpRobot, ControllerNotReadyIsAWrongModeError) {
  Cell cell;
  TcpRobot robot(cell.client_options());
  cell.server->set_ready(false, "motors off (enabling switch released)");
  Eigen::VectorXd q = robot.read_joints();
  q[0] += 0.01;
  expect_error([&] { robot.move_to(q); }, DriverErrorKind::wrong_mode, "enabling switch");
  EXPECT_EQ(cell.world->motion_count().moves, 0);
}

TEST(TcpRobot, OutOfLimitTargetIsRefusedBeforeItIsSent) {
  Cell cell;
  TcpRobot robot(cell.client_options());
  Eigen::VectorXd q = robot.read_joints();
  q[3] = robot.joint_limits()[3].second + 0.1;
  EXPECT_THROW(robot.move_to(q), std::invalid_argument);
  EXPECT_EQ(cell.server->moves(), 0);
}

TEST(TcpRobot, SilentServerIsATimeoutAndClosesTheConnection) {
  Cell cell;
  TcpRobot robot(cell.client_options());
  cell.server->set_stalled(true);
  expect_error([&] { robot.read_joints(); }, DriverErrorKind::timeout, "JOINTS: no reply");
  expect_error([&] { robot.read_joints(); }, DriverErrorKind::connection, "closed");
}

TEST(TcpRobot, DroppedConnectionIsAConnectionError) {
  Cell cell;
  TcpRobot robot(cell.client_options());
  robot.read_joints();
  cell.server->drop_client();
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  expect_error([&] { robot.read_joints(); }, DriverErrorKind::connection, "");
}

TEST(TcpRobot, NoServerIsAConnectionError) {
  Endpoint gone;
  {
    TcpListener l({"127.0.0.1", 0}, "tmp");
    gone = l.local_endpoint();
  }
  TcpRobotOptions o;
  o.server = gone;
  expect_error([&] { TcpRobot r(o); }, DriverErrorKind::connection, "cannot connect");
}

TEST(TcpRobot, LaserSwitchesThroughTheServerOrIsRefusedWithoutOne) {
  Cell cell;
  TcpRobot robot(cell.client_options());
  TcpRobotLaser laser(robot);
  laser.set_on(true);
  EXPECT_TRUE(cell.world->laser().is_on());
  laser.set_on(false);
  EXPECT_FALSE(cell.world->laser().is_on());
  Cell without(false);
  TcpRobot robot2(without.client_options());
  expect_error([&] { robot2.set_laser(true); }, DriverErrorKind::refused, "NO_LASER");
}

TEST(TcpRobot, ServerAnswersBadRequestsWithErr) {
  // The server as an integrator's script would be tested: raw lines in, raw lines out.
  Cell cell;
  TcpStream raw = TcpStream::connect(cell.server->local_endpoint(), Seconds(1.0), "raw");
  raw.send("MOVE 1 2\nFLY\nMOVE 0 0 0 0 0 nan\n");
  EXPECT_EQ(raw.read_line(Seconds(1.0)).value().rfind("ERR BAD_REQUEST MOVE needs 6", 0), 0u);
  EXPECT_EQ(raw.read_line(Seconds(1.0)).value().rfind("ERR BAD_REQUEST unknown request", 0), 0u);
  EXPECT_EQ(raw.read_line(Seconds(1.0)).value().rfind("ERR BAD_REQUEST", 0), 0u);
}

}  // namespace
}  // namespace pointcal::drivers
