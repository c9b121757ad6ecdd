// The files `pointcal export` writes (datasets/export_formats.hpp), each
// checked against something it did not make: the generated URDF read back by
// pointcal's URDF reader and by KDL's kdl_parser; the UR kinematics file
// against Universal Robots' own ur_description file for the UR5 and rebuilt
// into FK as ur_description builds its chain; the tables read back by
// yaml-cpp and as CSV; the ABB text's degrees against the radians.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "pointcal/datasets/export_formats.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

#ifdef POINTCAL_HAVE_KDL_PARSER
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#endif

using namespace pointcal;
using kinematics::RobotModel;

namespace {

const std::filesystem::path kRobots = std::filesystem::path(POINTCAL_SOURCE_DIR) / "data" / "robots";
const std::filesystem::path kUrReference =
    std::filesystem::path(POINTCAL_SOURCE_DIR) / "tests" / "data" / "ur" / "ur5-default_kinematics.yaml";
constexpr double kPi = 3.141592653589793;

Eigen::VectorXd random_joints(const RobotModel& model, std::mt19937& rng) {
  Eigen::VectorXd q(model.joint_count());
  for (int i = 0; i < q.size(); ++i) {
    const auto& j = model.joints[static_cast<std::size_t>(i)];
    q[i] = std::uniform_real_distribution<double>(std::max(j.min_rad, -kPi), std::min(j.max_rad, kPi))(rng);
  }
  return q;
}

Eigen::VectorXd random_offsets(int n, std::mt19937& rng) {
  std::normal_distribution<double> offset(0.0, 0.01);
  Eigen::VectorXd delta(n);
  for (int i = 0; i < n; ++i) delta[i] = offset(rng);
  return delta;
}

double angle_between(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

// The test's own rpy (URDF, REP-103): R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Isometry3d pose_of(double x_m, double y_m, double z_m, double roll, double pitch, double yaw) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = 1000.0 * Eigen::Vector3d(x_m, y_m, z_m);
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

Eigen::Isometry3d rz(double angle) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

const char* const kUrParts[6] = {"shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3"};

/// base_link_inertia -> tool0 as ur_description's ur_macro.xacro builds it
/// from a kinematics file: per joint origin Trans(x,y,z) RPY(roll,pitch,yaw),
/// then Rz(q); wrist_3_link -> flange rpy (0, -pi/2, -pi/2), flange -> tool0
/// rpy (pi/2, 0, pi/2).
Eigen::Isometry3d ur_fk(const YAML::Node& kinematics, const Eigen::VectorXd& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) {
    const YAML::Node p = kinematics[kUrParts[i]];
    T = T * pose_of(p["x"].as<double>(), p["y"].as<double>(), p["z"].as<double>(), p["roll"].as<double>(),
                    p["pitch"].as<double>(), p["yaw"].as<double>()) *
        rz(q[i]);
  }
  return T * pose_of(0, 0, 0, 0, -kPi / 2, -kPi / 2) * pose_of(0, 0, 0, kPi / 2, 0, kPi / 2);
}

struct Worst {
  double mm = 0.0, rad = 0.0;
  void add(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
    mm = std::max(mm, (a.translation() - b.translation()).norm());
    rad = std::max(rad, angle_between(a, b));
  }
};

datasets::ResultFile result_for(const RobotModel& robot, std::mt19937& rng) {
  datasets::ResultFile r;
  const int n = robot.joint_count();
  r.joint_offsets_rad = random_offsets(n, rng);
  r.joint_offsets_rad[0] = 0.0;  // a gauge: held at 0, not estimated
  r.joint_offsets_sigma_rad.assign(static_cast<std::size_t>(n), std::nullopt);
  r.identifiable.assign(static_cast<std::size_t>(n), true);
  r.identifiable[0] = false;
  for (int i = 1; i < n; ++i) r.joint_offsets_sigma_rad[static_cast<std::size_t>(i)] = 1e-5 * (i + 1) / 3.0;
  r.records_used = 24;
  r.method = "full";
  r.status = "accepted";
  YAML::Node why(YAML::NodeType::Sequence);
  for (int i = 0; i < n; ++i) why.push_back(i == 0 ? "gauge: the base rotation absorbs it" : "identifiable");
  r.extra["identifiability"] = why;
  return r;
}

std::vector<RobotModel> robots() {
  return {datasets::load_robot_file(kRobots / "irb120.yaml"), datasets::load_robot_file(kRobots / "ur5.yaml"),
          datasets::load_robot_file(kRobots / "puma560-mdh.yaml"), datasets::load_robot_file(kRobots / "panda-mdh.yaml"),
          datasets::read_urdf_robot(kRobots / "iiwa14.urdf", "iiwa_link_0", "iiwa_link_ee")};
}

}  // namespace

TEST(ExportFormats, ChainUrdfReadBackIsTheCalibratedModel) {
  std::mt19937 rng(71);
  for (const RobotModel& robot : robots()) {
    const Eigen::VectorXd delta = random_offsets(robot.joint_count(), rng);
    const std::string text = datasets::chain_urdf(robot, delta);
    const RobotModel back = datasets::read_urdf_robot_text(text, "chain.urdf", "base", "flange");
    ASSERT_EQ(back.joint_count(), robot.joint_count()) << robot.name;
    for (int i = 0; i < robot.joint_count(); ++i) {  // limits on the readings carry over
      EXPECT_DOUBLE_EQ(back.joints[i].min_rad, robot.joints[i].min_rad) << robot.name;
      EXPECT_DOUBLE_EQ(back.joints[i].max_rad, robot.joints[i].max_rad) << robot.name;
    }
    Worst worst;
    for (int k = 0; k < 200; ++k) {
      const Eigen::VectorXd q = random_joints(robot, rng);
      worst.add(kinematics::flange_pose(back, q), kinematics::flange_pose(robot, q, delta));
    }
    EXPECT_LE(worst.mm, 1e-9) << robot.name;
    EXPECT_LE(worst.rad, 1e-12) << robot.name;
  }
}

#ifdef POINTCAL_HAVE_KDL_PARSER
TEST(ExportFormats, ChainUrdfAgreesWithKdl) {
  std::mt19937 rng(72);
  for (const RobotModel& robot : robots()) {
    const Eigen::VectorXd delta = random_offsets(robot.joint_count(), rng);
    KDL::Tree tree;
    ASSERT_TRUE(kdl_parser::treeFromString(datasets::chain_urdf(robot, delta), tree)) << robot.name;
    KDL::Chain chain;
    ASSERT_TRUE(tree.getChain("base", "flange", chain)) << robot.name;
    KDL::ChainFkSolverPos_recursive solver(chain);
    Worst worst;
    for (int k = 0; k < 200; ++k) {
      const Eigen::VectorXd q = random_joints(robot, rng);
      KDL::JntArray jq(chain.getNrOfJoints());
      for (int i = 0; i < q.size(); ++i) jq(static_cast<unsigned>(i)) = q[i];
      KDL::Frame f;
      ASSERT_GE(solver.JntToCart(jq, f), 0);
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      for (int a = 0; a < 3; ++a) {
        T.translation()[a] = 1000.0 * f.p(a);
        for (int b = 0; b < 3; ++b) T.linear()(a, b) = f.M(a, b);
      }
      worst.add(T, kinematics::flange_pose(robot, q, delta));
    }
    EXPECT_LE(worst.mm, 1e-9) << robot.name;
    EXPECT_LE(worst.rad, 1e-12) << robot.name;
  }
}
#endif

TEST(ExportFormats, UrFileOfTheNominalUr5IsUniversalRobotsOwn) {
  const RobotModel ur5 = datasets::load_robot_file(kRobots / "ur5.yaml");
  const YAML::Node ours =
      YAML::Load(datasets::ur_kinematics_yaml(ur5, Eigen::VectorXd::Zero(6), datasets::UrBaseFrame::base))["kinematics"];
  const YAML::Node theirs = YAML::LoadFile(kUrReference.string())["kinematics"];
  for (const char* part : kUrParts) {
    const YAML::Node a = ours[part], b = theirs[part];
    ASSERT_TRUE(a.IsMap()) << part;
    const Eigen::Isometry3d Ta = pose_of(a["x"].as<double>(), a["y"].as<double>(), a["z"].as<double>(),
                                         a["roll"].as<double>(), a["pitch"].as<double>(), a["yaw"].as<double>());
    const Eigen::Isometry3d Tb = pose_of(b["x"].as<double>(), b["y"].as<double>(), b["z"].as<double>(),
                                         b["roll"].as<double>(), b["pitch"].as<double>(), b["yaw"].as<double>());
    // UR's file writes pi/2 as 1.570796327 (3.2e-10 rad long): its origins differ by that much.
    EXPECT_LE((Ta.translation() - Tb.translation()).norm(), 1e-6) << part;  // mm
    EXPECT_LE(angle_between(Ta, Tb), 1e-9) << part;
  }
  EXPECT_TRUE(ours["hash"].IsScalar());
}

TEST(ExportFormats, UrFileRebuiltAsUrDescriptionDoesIsTheCalibratedModel) {
  std::mt19937 rng(73);
  struct Case {
    RobotModel robot;
    datasets::UrBaseFrame frame;
    Eigen::Isometry3d T_inertia_base;  // base_link_inertia -> pointcal's base
  };
  const std::vector<Case> cases = {
      {datasets::load_robot_file(kRobots / "ur5.yaml"), datasets::UrBaseFrame::base, Eigen::Isometry3d::Identity()},
      // From ROS's base_link: base_link_inertia is base_link turned by pi about z.
      {datasets::read_urdf_robot(kRobots / "ur5.urdf", "base_link", "tool0"), datasets::UrBaseFrame::base_link, rz(kPi)}};
  for (const Case& c : cases) {
    const Eigen::VectorXd delta = random_offsets(6, rng);
    const YAML::Node file = YAML::Load(datasets::ur_kinematics_yaml(c.robot, delta, c.frame));
    Worst worst;
    for (int k = 0; k < 200; ++k) {
      const Eigen::VectorXd q = random_joints(c.robot, rng);
      worst.add(ur_fk(file["kinematics"], q), c.T_inertia_base * kinematics::flange_pose(c.robot, q, delta));
    }
    EXPECT_LE(worst.mm, 1e-9) << c.robot.name;
    EXPECT_LE(worst.rad, 1e-12) << c.robot.name;
  }
}

TEST(ExportFormats, UrFileRefusesWhatAUrDescriptionCannotHold) {
  const Eigen::VectorXd zero6 = Eigen::VectorXd::Zero(6);
  // ROS-I's ee_link points x along the tool: not tool0.
  const RobotModel ee = datasets::read_urdf_robot(kRobots / "ur5.urdf", "base_link", "ee_link");
  try {
    datasets::ur_kinematics_yaml(ee, zero6, datasets::UrBaseFrame::base_link);
    ADD_FAILURE() << "a flange that is not tool0 was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("not UR's tool0"), std::string::npos) << e.what();
  }
  const RobotModel panda = datasets::load_robot_file(kRobots / "panda-mdh.yaml");
  EXPECT_THROW(datasets::ur_kinematics_yaml(panda, Eigen::VectorXd::Zero(7), datasets::UrBaseFrame::base),
               std::invalid_argument);
}

TEST(ExportFormats, YamlTableReadsBackBitForBit) {
  std::mt19937 rng(74);
  for (const RobotModel& robot : robots()) {
    const datasets::ResultFile r = result_for(robot, rng);
    const YAML::Node doc = YAML::Load(datasets::offsets_table_yaml(r, robot));
    EXPECT_EQ(doc["format"].as<std::string>(), "pointcal-offsets");
    EXPECT_NE(doc["sign"].as<std::string>().find("reading + offset"), std::string::npos);
    ASSERT_EQ(doc["joints"].size(), static_cast<std::size_t>(robot.joint_count()));
    for (std::size_t i = 0; i < doc["joints"].size(); ++i) {
      const YAML::Node j = doc["joints"][i];
      EXPECT_EQ(j["joint"].as<int>(), static_cast<int>(i + 1));
      EXPECT_EQ(j["offset_rad"].as<double>(), r.joint_offsets_rad[static_cast<Eigen::Index>(i)]);
      EXPECT_NEAR(j["offset_deg"].as<double>(), r.joint_offsets_rad[static_cast<Eigen::Index>(i)] * 180.0 / kPi, 1e-15);
      if (r.joint_offsets_sigma_rad[i]) EXPECT_EQ(j["sigma_rad"].as<double>(), *r.joint_offsets_sigma_rad[i]);
      else EXPECT_TRUE(j["sigma_rad"].IsNull());
      EXPECT_EQ(j["identifiable"].as<bool>(), static_cast<bool>(r.identifiable[i]));
    }
  }
}

TEST(ExportFormats, CsvTableReadsBackBitForBit) {
  std::mt19937 rng(75);
  const RobotModel robot = datasets::load_robot_file(kRobots / "irb120.yaml");
  const datasets::ResultFile r = result_for(robot, rng);
  std::istringstream in(datasets::offsets_table_csv(r, robot));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line.rfind("# ", 0), 0u) << "the first line states the sign: " << line;
  std::getline(in, line);
  EXPECT_EQ(line, "joint,name,offset_rad,sigma_rad,offset_deg,sigma_deg,identifiable");
  for (int i = 0; i < robot.joint_count(); ++i) {
    ASSERT_TRUE(std::getline(in, line));
    std::vector<std::string> cells;
    std::istringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) cells.push_back(cell);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    ASSERT_EQ(cells.size(), 7u) << line;
    EXPECT_EQ(std::stoi(cells[0]), i + 1);
    EXPECT_EQ(std::stod(cells[2]), r.joint_offsets_rad[i]);
    const auto& sigma = r.joint_offsets_sigma_rad[static_cast<std::size_t>(i)];
    if (sigma) EXPECT_EQ(std::stod(cells[3]), *sigma);
    else EXPECT_TRUE(cells[3].empty()) << line;
    EXPECT_EQ(cells[6], r.identifiable[static_cast<std::size_t>(i)] ? "true" : "false");
  }
  EXPECT_FALSE(std::getline(in, line)) << "one row per joint";
}

TEST(ExportFormats, AbbTextGivesDegreesAndLeavesTheUndeterminedAlone) {
  std::mt19937 rng(76);
  const RobotModel robot = datasets::load_robot_file(kRobots / "irb120.yaml");
  const datasets::ResultFile r = result_for(robot, rng);
  const std::string text = datasets::abb_offsets_text(r, robot, "result.yaml");
  std::istringstream in(text);
  int rows = 0;
  for (std::string line; std::getline(in, line);) {
    int axis = 0;
    char name[64];
    double degrees = 0.0, sigma = 0.0;
    if (std::sscanf(line.c_str(), "%d %63s %lf %lf", &axis, name, &degrees, &sigma) == 4) {
      ++rows;
      const double expected = r.joint_offsets_rad[axis - 1] * 180.0 / kPi;
      EXPECT_NEAR(degrees, expected, 5e-6) << line;
      EXPECT_NEAR(sigma, *r.joint_offsets_sigma_rad[static_cast<std::size_t>(axis - 1)] * 180.0 / kPi, 5e-6) << line;
    } else if (std::sscanf(line.c_str(), "%d %63s", &axis, name) == 2 && axis == 1) {
      EXPECT_NE(line.find("leave as is"), std::string::npos) << line;
    }
  }
  EXPECT_EQ(rows, robot.joint_count() - 1);
  EXPECT_NE(text.find("reading + offset"), std::string::npos);
}

TEST(ExportFormats, ResultOfAnotherRobotIsRefused) {
  std::mt19937 rng(77);
  const RobotModel irb = datasets::load_robot_file(kRobots / "irb120.yaml");
  const RobotModel panda = datasets::load_robot_file(kRobots / "panda-mdh.yaml");
  const datasets::ResultFile r = result_for(irb, rng);
  EXPECT_THROW(datasets::offsets_table_yaml(r, panda), std::invalid_argument);
  EXPECT_THROW(datasets::offsets_table_csv(r, panda), std::invalid_argument);
  EXPECT_THROW(datasets::abb_offsets_text(r, panda, "x"), std::invalid_argument);
  EXPECT_THROW(datasets::chain_urdf(panda, r.joint_offsets_rad), std::invalid_argument);
}
