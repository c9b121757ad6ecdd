// Robots read from URDF (CONTRACT.md §2b): FK of real arms' URDFs against
// orocos KDL built from the same file by Debian's kdl_parser, the URDFs of
// the arms shipped as DH tables against those tables, IK on the URDF chains,
// the `robot: {urdf: ...}` section form and its errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"

#ifdef POINTCAL_HAVE_KDL_PARSER
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#endif

using namespace pointcal;
using kinematics::RobotModel;

namespace {

const std::filesystem::path kRobots = std::filesystem::path(POINTCAL_SOURCE_DIR) / "data" / "robots";
const std::filesystem::path kPanda = std::filesystem::path(POINTCAL_SHARED_DIR) / "real" / "mukca" / "urdf" / "panda.urdf";

struct Arm {
  std::filesystem::path file;
  std::string base_link, tip_link;
};

std::vector<Arm> written_arms() {
  return {{kRobots / "irb120.urdf", "base_link", "tool0"},
          {kRobots / "ur5.urdf", "base_link", "tool0"},
          {kRobots / "iiwa14.urdf", "iiwa_link_0", "iiwa_link_ee"}};
}

Eigen::VectorXd random_joints(const RobotModel& r, std::mt19937& rng) {
  Eigen::VectorXd q(r.joint_count());
  for (int i = 0; i < q.size(); ++i) {
    const auto& j = r.joints[static_cast<std::size_t>(i)];
    q[i] = std::uniform_real_distribution<double>(j.min_rad, j.max_rad)(rng);
  }
  return q;
}

double angle_between(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

std::filesystem::path temp_file(const std::string& name, const std::string& text) {
  const auto dir = std::filesystem::temp_directory_path() / "pointcal_test_urdf";
  std::filesystem::create_directories(dir);
  const auto path = dir / name;
  std::ofstream(path) << text;
  return path;
}

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

#ifdef POINTCAL_HAVE_KDL_PARSER
/// FK of pointcal's model against KDL's chain from the same URDF at 500 random readings.
void expect_agrees_with_kdl(const Arm& arm) {
  const RobotModel model = datasets::read_urdf_robot(arm.file, arm.base_link, arm.tip_link);
  KDL::Tree tree;
  ASSERT_TRUE(kdl_parser::treeFromFile(arm.file.string(), tree)) << arm.file;
  KDL::Chain chain;
  ASSERT_TRUE(tree.getChain(arm.base_link, arm.tip_link, chain)) << arm.file;
  ASSERT_EQ(static_cast<int>(chain.getNrOfJoints()), model.joint_count()) << arm.file;
  KDL::ChainFkSolverPos_recursive solver(chain);
  std::mt19937 rng(31);
  double worst_mm = 0, worst_rad = 0;
  for (int k = 0; k < 500; ++k) {
    const Eigen::VectorXd q = random_joints(model, rng);
    KDL::JntArray jq(chain.getNrOfJoints());
    for (int i = 0; i < q.size(); ++i) jq(static_cast<unsigned>(i)) = q[i];
    KDL::Frame f;
    ASSERT_GE(solver.JntToCart(jq, f), 0);
    Eigen::Isometry3d T_kdl = Eigen::Isometry3d::Identity();
    for (int a = 0; a < 3; ++a) {
      T_kdl.translation()[a] = 1000.0 * f.p(a);  // KDL keeps the URDF's metres
      for (int b = 0; b < 3; ++b) T_kdl.linear()(a, b) = f.M(a, b);
    }
    const Eigen::Isometry3d T = kinematics::flange_pose(model, q);
    worst_mm = std::max(worst_mm, (T.translation() - T_kdl.translation()).norm());
    worst_rad = std::max(worst_rad, angle_between(T, T_kdl));
  }
  EXPECT_LE(worst_mm, 1e-9) << arm.file;
  EXPECT_LE(worst_rad, 1e-12) << arm.file;
  std::cout << arm.file.filename().string() << ": worst |p - p_kdl| " << worst_mm << " mm, angle " << worst_rad << " rad\n";
}
#endif

}  // namespace

#ifdef POINTCAL_HAVE_KDL_PARSER
TEST(UrdfRobot, WrittenArmsAgreeWithKdlFromTheSameUrdf) {
  for (const Arm& arm : written_arms()) expect_agrees_with_kdl(arm);
}

TEST(UrdfRobot, FrankaPandaAgreesWithKdlFromTheSameUrdf) {
  if (!std::filesystem::exists(kPanda)) GTEST_SKIP() << "no " << kPanda << " (the shared folder, POINTCAL_SHARED_DIR)";
  expect_agrees_with_kdl({kPanda, "panda_link0", "ball_link"});
}
#endif

TEST(UrdfRobot, ReadsJointsLimitsAndUnits) {
  const RobotModel r = datasets::read_urdf_robot(kRobots / "irb120.urdf", "", "tool0");
  ASSERT_EQ(r.joint_count(), 6);
  EXPECT_EQ(r.convention, kinematics::DhConvention::general);
  EXPECT_EQ(r.name, "abb_irb120");
  EXPECT_EQ(r.joints[1].name, "joint_2");
  EXPECT_EQ(r.joints[2].min_rad, -1.5707963267948966);
  EXPECT_EQ(r.joints[2].max_rad, 1.2217304763960306);
  EXPECT_EQ(r.joints[3].axis, Eigen::Vector3d::UnitX());
  EXPECT_DOUBLE_EQ(r.joints[4].origin_translation_mm.x(), 302.0);  // 0.302 m
  ASSERT_TRUE(r.urdf.has_value());
  EXPECT_EQ(r.urdf->base_link, "base_link");  // the root, by default
  EXPECT_TRUE(std::filesystem::path(r.urdf->file).is_absolute());
}

TEST(UrdfRobot, Irb120UrdfHasTheFkOfItsDhTable) {
  const RobotModel dh = datasets::load_robot_file(kRobots / "irb120.yaml");
  const RobotModel urdf = datasets::load_robot_file(kRobots / "irb120-urdf.yaml");  // the URDF section form
  ASSERT_EQ(urdf.convention, kinematics::DhConvention::general);
  std::mt19937 rng(41);
  for (int k = 0; k < 500; ++k) {
    const Eigen::VectorXd q = random_joints(dh, rng);
    const Eigen::Isometry3d a = kinematics::flange_pose(dh, q), b = kinematics::flange_pose(urdf, q);
    ASSERT_LE((a.translation() - b.translation()).norm(), 1e-9) << q.transpose();
    ASSERT_LE(angle_between(a, b), 1e-12) << q.transpose();
  }
}

TEST(UrdfRobot, Ur5UrdfHasTheFkOfItsDhTable) {
  // The description's base_link is UR's base turned by pi about z (its fixed
  // joint base_link-base), and its tool0 a fixed turn of the DH flange frame
  // at the same point: T_dh(q) = Rz(pi) T_urdf(q) B with B constant.
  const RobotModel dh = datasets::load_robot_file(kRobots / "ur5.yaml");
  const RobotModel urdf = datasets::read_urdf_robot(kRobots / "ur5.urdf", "base_link", "tool0");
  Eigen::Isometry3d T_base_base_link = Eigen::Isometry3d::Identity();
  T_base_base_link.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  const Eigen::Isometry3d B =
      (T_base_base_link * kinematics::flange_pose(urdf, zero)).inverse() * kinematics::flange_pose(dh, zero);
  EXPECT_LE(B.translation().norm(), 1e-9);  // the same flange point
  std::mt19937 rng(43);
  for (int k = 0; k < 500; ++k) {
    const Eigen::VectorXd q = random_joints(dh, rng);
    const Eigen::Isometry3d a = kinematics::flange_pose(dh, q), b = T_base_base_link * kinematics::flange_pose(urdf, q) * B;
    ASSERT_LE((a.translation() - b.translation()).norm(), 1e-9) << q.transpose();
    ASSERT_LE(angle_between(a, b), 1e-12) << q.transpose();
  }
}

TEST(UrdfRobot, Irb120UrdfIkFindsTheTruthAmongItsClosedFormSolutions) {
  const RobotModel r = datasets::read_urdf_robot(kRobots / "irb120.urdf", "base_link", "tool0");
  ASSERT_TRUE(kinematics::has_closed_form_ik(r));
  std::mt19937 rng(47);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(6);
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd truth = random_joints(r, rng);
    const auto solutions = kinematics::inverse_kinematics(r, kinematics::flange_pose(r, truth), zero, zero);
    bool found = false;
    for (const auto& s : solutions) found = found || (s - truth).cwiseAbs().maxCoeff() < 1e-7;
    EXPECT_TRUE(found) << "pose " << k << ": " << truth.transpose();
  }
}

/// The numeric IK from a start 0.2 rad (uniform, per joint) off the truth (and its restarts), at
/// 200 random readings away from singularities, reaches the pose.
void expect_numeric_ik_reaches(const RobotModel& r, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> near(-0.2, 0.2);
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(r.joint_count());
  int reached = 0, tried = 0;
  while (tried < 200) {
    const Eigen::VectorXd truth = random_joints(r, rng);
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(kinematics::geometric_jacobian(r, truth));
    if (svd.singularValues()(5) < 1e-3 * svd.singularValues()(0)) continue;  // near a singularity
    ++tried;
    Eigen::VectorXd seed_q = truth;
    for (int i = 0; i < seed_q.size(); ++i) seed_q[i] += near(rng);
    const Eigen::Isometry3d T = kinematics::flange_pose(r, truth);
    kinematics::IkOptions options;
    // Default options: the start first, then 16 deterministic (Halton) restarts.
    const auto s = kinematics::nearest_inverse_kinematics(r, T, zero, seed_q, options);
    if (!s) continue;
    const Eigen::Isometry3d T_s = kinematics::flange_pose(r, *s);
    if ((T_s.translation() - T.translation()).norm() <= 1e-6 && angle_between(T_s, T) <= 1e-8) ++reached;
  }
  EXPECT_EQ(reached, 200) << r.name;
}

TEST(UrdfRobot, NumericIkReachesPosesOfTheUr5AndTheRedundantArms) {
  expect_numeric_ik_reaches(datasets::read_urdf_robot(kRobots / "ur5.urdf", "base_link", "tool0"), 53);
  expect_numeric_ik_reaches(datasets::read_urdf_robot(kRobots / "iiwa14.urdf", "iiwa_link_0", "iiwa_link_ee"), 59);
  if (std::filesystem::exists(kPanda)) expect_numeric_ik_reaches(datasets::read_urdf_robot(kPanda, "", "ball_link"), 61);
}

TEST(UrdfRobot, ContinuousJointsReadInMinusPiToPi) {
  std::string text = read_text(kRobots / "irb120.urdf");
  const std::string revolute = "<joint name=\"joint_6\" type=\"revolute\">";
  text.replace(text.find(revolute), revolute.size(), "<joint name=\"joint_6\" type=\"continuous\">");
  const RobotModel r = datasets::read_urdf_robot_text(text, "continuous.urdf", "base_link", "tool0");
  EXPECT_EQ(r.joints[5].min_rad, -M_PI);
  EXPECT_EQ(r.joints[5].max_rad, M_PI);
}

TEST(UrdfRobot, ErrorsNameTheFileAndTheJointOrLink) {
  const std::string panda_like = read_text(kRobots / "irb120.urdf");
  // A prismatic joint on the chain.
  std::string prismatic = panda_like;
  const std::string j3 = "<joint name=\"joint_3\" type=\"revolute\">";
  prismatic.replace(prismatic.find(j3), j3.size(), "<joint name=\"joint_3\" type=\"prismatic\">");
  std::string e = error_of([&] { datasets::read_urdf_robot_text(prismatic, "p.urdf", "", "tool0"); });
  EXPECT_NE(e.find("p.urdf"), std::string::npos) << e;
  EXPECT_NE(e.find("joint 'joint_3'"), std::string::npos) << e;
  EXPECT_NE(e.find("prismatic"), std::string::npos) << e;
  // Missing links, and a tip that is not below the base.
  e = error_of([&] { datasets::read_urdf_robot_text(panda_like, "a.urdf", "", "gripper"); });
  EXPECT_NE(e.find("link 'gripper'"), std::string::npos) << e;
  e = error_of([&] { datasets::read_urdf_robot_text(panda_like, "a.urdf", "link_4", "link_2"); });
  EXPECT_NE(e.find("is not below base_link 'link_4'"), std::string::npos) << e;
  e = error_of([&] { datasets::read_urdf_robot_text(panda_like, "a.urdf", "flange", "tool0"); });
  EXPECT_NE(e.find("no revolute or continuous joint"), std::string::npos) << e;
  // xacro: the file name, or macros left in the text.
  e = error_of([&] { datasets::read_urdf_robot(temp_file("arm.urdf.xacro", panda_like), "", "tool0"); });
  EXPECT_NE(e.find("run xacro first"), std::string::npos) << e;
  std::string macro = panda_like;
  macro.replace(macro.find("0.302"), 5, "${forearm}");
  e = error_of([&] { datasets::read_urdf_robot_text(macro, "m.urdf", "", "tool0"); });
  EXPECT_NE(e.find("m.urdf: holds xacro macros; run xacro first"), std::string::npos) << e;
  // Not XML at all, and a missing file.
  e = error_of([&] { datasets::read_urdf_robot_text("<robot name='x'><link", "bad.urdf", "", "tool0"); });
  EXPECT_NE(e.find("bad.urdf: not a valid URDF"), std::string::npos) << e;
  e = error_of([&] { datasets::read_urdf_robot("/nonexistent/arm.urdf", "", "tool0"); });
  EXPECT_NE(e.find("/nonexistent/arm.urdf: cannot open"), std::string::npos) << e;
}

TEST(UrdfRobot, SectionFormResolvesTheFileBesideTheYamlAndNamesItsKeyOnError) {
  const auto yaml = temp_file("robot.yaml", "robot: {urdf: missing.urdf, tip_link: tool0}\n");
  const std::string e = error_of([&] { datasets::load_robot_file(yaml); });
  EXPECT_NE(e.find("robot.yaml: robot.urdf"), std::string::npos) << e;
  EXPECT_NE(e.find((yaml.parent_path() / "missing.urdf").string()), std::string::npos) << e;
  const auto no_tip = temp_file("robot2.yaml", "robot: {urdf: " + (kRobots / "irb120.urdf").string() + "}\n");
  EXPECT_NE(error_of([&] { datasets::load_robot_file(no_tip); }).find("tip_link"), std::string::npos);
}

TEST(UrdfRobot, EmitWritesTheUrdfFormBackAndItReadsTheSameModel) {
  const RobotModel r = datasets::load_robot_file(kRobots / "irb120-urdf.yaml");
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << "robot" << YAML::Value;
  datasets::emit(out, r);
  out << YAML::EndMap;
  const std::string text = out.c_str();
  EXPECT_NE(text.find("urdf: "), std::string::npos) << text;
  const RobotModel back = datasets::read_robot(datasets::YamlNode::from_string(text, "emitted.yaml")["robot"]);
  ASSERT_EQ(back.joint_count(), 6);
  const Eigen::VectorXd q = (Eigen::VectorXd(6) << 0.1, -0.2, 0.3, -0.4, 0.5, -0.6).finished();
  EXPECT_EQ(kinematics::flange_pose(back, q).matrix(), kinematics::flange_pose(r, q).matrix());
  EXPECT_EQ(back.name, r.name);
}
