// Contract sections (CONTRACT.md §2–§4): the shipped data files load, FK of
// the IRB 120 file matches the hand-worked pose and the in-code table, every
// section survives write -> read to the bit, and each kind of bad section is
// rejected with its file and key path.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <unistd.h>
#include <random>
#include <string>

#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "test_robots.hpp"
#include "datasets_test_support.hpp"

using namespace pointcal;
using datasets::FileError;
using datasets::YamlNode;

using pointcal::test::expect_file_error;
using pointcal::test::same_bits;

namespace {

const std::filesystem::path kData = std::filesystem::path(POINTCAL_SOURCE_DIR) / "data";




// Emits `value` under `key` and reads it back through `read`.
template <typename T, typename Read> T round_trip(const char* key, const T& value, Read read) {
  YAML::Emitter out;
  out << YAML::BeginMap << YAML::Key << key << YAML::Value;
  datasets::emit(out, value);
  out << YAML::EndMap;
  EXPECT_TRUE(out.good()) << out.GetLastError();
  return read(YamlNode::from_string(out.c_str(), "round-trip.yaml")[key]);
}

// Rotations whose matrix and quaternion are exact in binary (entries 0, ±1,
// ±0.5): their write -> read is exact to the bit, which tests the decimal
// form of every number without the rounding of matrix <-> quaternion.
Eigen::Isometry3d exact_transform(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = t;
  return T;
}

// Numbers whose shortest decimal form is long or unusual.
const double kThird = 1.0 / 3.0, kTiny = 1e-300, kPi = M_PI, kTenth = 0.1, kBig = 1.2345678901234567e17;

YamlNode section(const std::string& yaml, const char* key) { return YamlNode::from_string(yaml, "s.yaml")[key]; }

}  // namespace

TEST(SectionFiles, EveryShippedRobotLoadsAndMatchesItsTable) {
  const std::pair<const char*, kinematics::RobotModel> cases[] = {
      {"irb120.yaml", test::irb120()}, {"ur5.yaml", test::ur5()}, {"puma560-mdh.yaml", test::puma560_mdh()}};
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> angle(-2.5, 2.5);
  for (const auto& [file, table] : cases) {
    SCOPED_TRACE(file);
    const kinematics::RobotModel robot = datasets::load_robot_file(kData / "robots" / file);
    ASSERT_EQ(robot.joint_count(), table.joint_count());
    EXPECT_EQ(robot.convention, table.convention);
    // The file and the in-code table are two independent transcriptions.
    for (int k = 0; k < 20; ++k) {
      Eigen::VectorXd q(robot.joint_count());
      for (int i = 0; i < q.size(); ++i) q[i] = angle(rng);
      const Eigen::Isometry3d a = kinematics::flange_pose(robot, q), b = kinematics::flange_pose(table, q);
      EXPECT_LT((a.matrix() - b.matrix()).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
}

TEST(SectionFiles, Irb120AtZeroIsTheHandWorkedPose) {
  // 290 base + 270 upper arm + 70 elbow offset vertical: z = 630 at q = 0;
  // 302 forearm + 72 flange forward: x = 374 (see the file's comment).
  const kinematics::RobotModel robot = datasets::load_robot_file(kData / "robots" / "irb120.yaml");
  const Eigen::Isometry3d T = kinematics::flange_pose(robot, Eigen::VectorXd::Zero(6));
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(374, 0, 630)).norm(), 0.0, 1e-9);
  EXPECT_NEAR((T.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T.linear().col(0) + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
}

TEST(SectionFiles, DefaultFixtureLoads) {
  const kinematics::Fixture fixture = datasets::load_fixture_file(kData / "fixtures" / "dual-psd.yaml");
  ASSERT_EQ(fixture.psds.size(), 2u);
  EXPECT_EQ(fixture.tags.size(), 4u);
  ASSERT_EQ(fixture.targets.size(), 3u);
  EXPECT_EQ(fixture.targets[0].chain, (std::vector<std::string>{"PSD1", "PSD2"}));
  // PSD1 tilted 45 deg about y: its normal is (sin 45, 0, cos 45).
  const Eigen::Vector3d n = fixture.psds[0].T_fixture_psd.linear().col(2);
  EXPECT_NEAR((n - Eigen::Vector3d(M_SQRT1_2, 0, M_SQRT1_2)).norm(), 0.0, 1e-15);
  EXPECT_EQ(fixture.psds[1].T_fixture_psd.translation(), Eigen::Vector3d(40, 0, 20));
  ASSERT_TRUE(fixture.psds[0].tolerance.has_value());
  EXPECT_EQ(fixture.psds[0].tolerance->position_mm, 0.1);
}

TEST(SectionFiles, WrongTopLevelKeyNamesIt) {
  const std::string path = (kData / "fixtures" / "dual-psd.yaml").string();
  expect_file_error([&] { datasets::load_robot_file(path); }, path, "robot", "missing required key");
}

TEST(SectionRoundTrip, TransformWithExactRotationIsBitExact) {
  for (const Eigen::Quaterniond& q : {Eigen::Quaterniond(1, 0, 0, 0), Eigen::Quaterniond(0, 0, 0, 1),
                                      Eigen::Quaterniond(0.5, 0.5, 0.5, 0.5), Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5)}) {
    const Eigen::Isometry3d T = exact_transform(q, Eigen::Vector3d(kThird, -kTiny, kBig));
    const Eigen::Isometry3d back = round_trip("T", T, datasets::read_transform);
    EXPECT_TRUE(same_bits(back.matrix(), T.matrix()));
  }
}

TEST(SectionRoundTrip, GeneralTransformWithinRoundingOfTheQuaternion) {
  // matrix -> quaternion -> matrix is not exact in floating point; the numbers
  // in the file are, so the error is a few units in the last place.
  std::mt19937 rng(11);
  std::normal_distribution<double> g;
  for (int k = 0; k < 50; ++k) {
    const Eigen::Quaterniond q = Eigen::Quaterniond(g(rng), g(rng), g(rng), g(rng)).normalized();
    const Eigen::Isometry3d T = exact_transform(q, Eigen::Vector3d(100 * g(rng), g(rng), kTenth));
    const Eigen::Isometry3d back = round_trip("T", T, datasets::read_transform);
    EXPECT_TRUE(same_bits(back.translation(), T.translation()));
    EXPECT_LT((back.linear() - T.linear()).cwiseAbs().maxCoeff(), 1e-15);
  }
}

TEST(SectionRoundTrip, RobotIsBitExact) {
  kinematics::RobotModel robot;
  robot.name = "null";  // a name that reads as null unless quoted
  robot.convention = kinematics::DhConvention::modified;
  for (int i = 0; i < 7; ++i) {  // seven joints: nothing assumes six
    robot.joints.push_back({kThird * i, -kTenth * i, kPi / (i + 1), -kTiny, -kPi - i, kPi + kBig * i});
  }
  robot.T_base_link0 = exact_transform(Eigen::Quaterniond(0.5, 0.5, 0.5, 0.5), Eigen::Vector3d(kTenth, 0, -0.0));
  robot.T_linkN_flange = exact_transform(Eigen::Quaterniond(0, 0, 0, 1), Eigen::Vector3d(0, 0, 72.3));
  const kinematics::RobotModel back = round_trip("robot", robot, datasets::read_robot);
  EXPECT_EQ(back.name, robot.name);
  EXPECT_EQ(back.convention, robot.convention);
  ASSERT_EQ(back.joint_count(), 7);
  for (int i = 0; i < 7; ++i) {
    const auto &a = back.joints[i], &b = robot.joints[i];
    for (auto [x, y] : {std::pair{a.d_mm, b.d_mm}, {a.a_mm, b.a_mm}, {a.alpha_rad, b.alpha_rad},
                        {a.theta_offset_rad, b.theta_offset_rad}, {a.min_rad, b.min_rad}, {a.max_rad, b.max_rad}}) {
      EXPECT_TRUE(same_bits(x, y)) << "joint " << i << ": " << x << " vs " << y;
    }
  }
  EXPECT_TRUE(same_bits(back.T_base_link0.matrix(), robot.T_base_link0.matrix()));
  EXPECT_TRUE(same_bits(back.T_linkN_flange.matrix(), robot.T_linkN_flange.matrix()));
}

TEST(SectionRoundTrip, LaserIsBitExact) {
  kinematics::LaserBeam laser;
  laser.origin_flange_mm = Eigen::Vector3d(kThird, 40.000000000000007, -kTiny);
  laser.direction_flange = Eigen::Vector3d(0.6, 0.8, 0.0);
  laser.tolerance = kinematics::MountTolerance{0.5, kPi / 600};
  const kinematics::LaserBeam back = round_trip("laser", laser, datasets::read_laser);
  EXPECT_TRUE(same_bits(back.origin_flange_mm, laser.origin_flange_mm));
  EXPECT_TRUE(same_bits(back.direction_flange, laser.direction_flange));  // kept as written, not renormalised
  ASSERT_TRUE(back.tolerance.has_value());
  EXPECT_TRUE(same_bits(back.tolerance->angle_rad, laser.tolerance->angle_rad));
  laser.tolerance.reset();
  EXPECT_FALSE(round_trip("laser", laser, datasets::read_laser).tolerance.has_value());
}

TEST(SectionRoundTrip, CameraIsBitExact) {
  vision::CameraModel camera;
  camera.width_px = 1280;
  camera.height_px = 1024;
  camera.fx_px = 1100.0 + kThird;
  camera.fy_px = 1099.9;
  camera.cx_px = 639.5;
  camera.cy_px = -kTenth;
  camera.distortion = {-0.1, kTiny, 1e-5, -kThird, 0.0};
  camera.T_flange_camera = exact_transform(Eigen::Quaterniond(0.5, -0.5, 0.5, -0.5), Eigen::Vector3d(kTenth, 45, 2));
  const vision::CameraModel back = round_trip("camera", camera, datasets::read_camera);
  EXPECT_EQ(back.width_px, 1280);
  EXPECT_EQ(back.height_px, 1024);
  for (auto [x, y] : {std::pair{back.fx_px, camera.fx_px}, {back.fy_px, camera.fy_px}, {back.cx_px, camera.cx_px},
                      {back.cy_px, camera.cy_px}}) {
    EXPECT_TRUE(same_bits(x, y));
  }
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(same_bits(back.distortion[i], camera.distortion[i]));
  EXPECT_TRUE(same_bits(back.T_flange_camera.matrix(), camera.T_flange_camera.matrix()));
}

TEST(SectionRoundTrip, FixtureIsBitExact) {
  kinematics::Fixture fixture;
  fixture.name = "three PSDs: a test";
  for (int i = 0; i < 3; ++i) {
    kinematics::Psd psd;
    psd.id = i == 2 ? "7" : "PSD" + std::to_string(i + 1);  // a numeric-looking id stays a string
    psd.T_fixture_psd = exact_transform(Eigen::Quaterniond(0.5, 0.5, -0.5, 0.5), Eigen::Vector3d(kThird * i, -40, 20));
    psd.active_size_mm = Eigen::Vector2d(10.0 + kTenth, 4.5);
    psd.reflectance = 0.3;
    if (i != 1) psd.tolerance = kinematics::MountTolerance{0.1, 0.005};
    fixture.psds.push_back(psd);
  }
  fixture.tags.push_back({5, "tag36h11", 24.0 + kThird, exact_transform(Eigen::Quaterniond(1, 0, 0, 0),
                                                                        Eigen::Vector3d(-80, kTenth, 0))});
  fixture.targets = {{"A", {"PSD1", "PSD2", "7"}}, {"P", {"7"}}};
  const kinematics::Fixture back = round_trip("fixture", fixture, datasets::read_fixture);
  EXPECT_EQ(back.name, fixture.name);
  ASSERT_EQ(back.psds.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back.psds[i].id, fixture.psds[i].id);
    EXPECT_TRUE(same_bits(back.psds[i].T_fixture_psd.matrix(), fixture.psds[i].T_fixture_psd.matrix()));
    EXPECT_TRUE(same_bits(back.psds[i].active_size_mm, fixture.psds[i].active_size_mm));
    EXPECT_TRUE(same_bits(back.psds[i].reflectance, fixture.psds[i].reflectance));
    EXPECT_EQ(back.psds[i].tolerance.has_value(), fixture.psds[i].tolerance.has_value());
  }
  ASSERT_EQ(back.tags.size(), 1u);
  EXPECT_EQ(back.tags[0].id, 5);
  EXPECT_TRUE(same_bits(back.tags[0].size_mm, fixture.tags[0].size_mm));
  EXPECT_TRUE(same_bits(back.tags[0].T_fixture_tag.matrix(), fixture.tags[0].T_fixture_tag.matrix()));
  ASSERT_EQ(back.targets.size(), 2u);
  EXPECT_EQ(back.targets[0].chain, fixture.targets[0].chain);
  EXPECT_EQ(back.targets[1].id, "P");
}

TEST(SectionRoundTrip, NoiseIsBitExact) {
  const records::HardwareNoise noise{1.0e-5 + kTiny, kThird * 1e-3};
  const records::HardwareNoise back = round_trip("noise", noise, datasets::read_noise);
  EXPECT_TRUE(same_bits(back.joint_rad, noise.joint_rad));
  EXPECT_TRUE(same_bits(back.psd_mm, noise.psd_mm));
}

TEST(SectionRoundTrip, RefusesToWriteNonFiniteNumbers) {
  records::HardwareNoise noise{NAN, 0.002};
  YAML::Emitter out;
  EXPECT_THROW(datasets::emit(out, noise), std::invalid_argument);
}

// --- bad sections ------------------------------------------------------------

TEST(SectionErrors, NonUnitQuaternion) {
  expect_file_error([] { datasets::read_transform(section("T: {translation: [0, 0, 0], quat_wxyz: [1, 0, 0, 0.01]}", "T")); },
                    "s.yaml", "T.quat_wxyz", "unit quaternion");
  // Within 1e-6 of unit it is accepted (and normalised).
  const Eigen::Isometry3d T =
      datasets::read_transform(section("T: {translation: [0, 0, 0], quat_wxyz: [0.7071068, 0, 0.7071068, 0]}", "T"));
  EXPECT_NEAR((T.linear().transpose() * T.linear() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-15);
}

TEST(SectionErrors, NonUnitLaserDirection) {
  expect_file_error([] { datasets::read_laser(section("laser: {origin: [0, 40, 30], direction: [0, 0, 2]}", "laser")); },
                    "s.yaml", "laser.direction", "unit vector");
}

TEST(SectionErrors, UnknownConvention) {
  expect_file_error(
      [] {
        datasets::read_robot(section(
            "robot: {convention: poe, joints: [{d: 0, a: 0, alpha: 0, theta_offset: 0, min: -1, max: 1}]}", "robot"));
      },
      "s.yaml", "robot.convention", "expected dh or mdh");
}

TEST(SectionErrors, JointMissingKeyAndLimitsInverted) {
  expect_file_error(
      [] { datasets::read_robot(section("robot: {convention: dh, joints: [{d: 0, a: 0, alpha: 0, min: -1, max: 1}]}", "robot")); },
      "s.yaml", "robot.joints[0].theta_offset", "missing required key");
  expect_file_error(
      [] {
        datasets::read_robot(section(
            "robot: {convention: dh, joints: [{d: 0, a: 0, alpha: 0, theta_offset: 0, min: 1, max: -1}]}", "robot"));
      },
      "s.yaml", "robot.joints[0]", "min <= max");
}

const char* kFixtureHead = R"(fixture:
  psds:
    - {id: PSD1, T_fixture_psd: {translation: [0, 0, 0], quat_wxyz: [1, 0, 0, 0]}, active_size: [10, 10], reflectance: 0.3}
    - {id: PSD2, T_fixture_psd: {translation: [1, 0, 0], quat_wxyz: [1, 0, 0, 0]}, active_size: [10, 10]}
)";

TEST(SectionErrors, UnknownPsdInTargetChain) {
  const std::string yaml = std::string(kFixtureHead) + "  targets: [{id: A, chain: [PSD1, PSD3]}]\n";
  expect_file_error([&] { datasets::read_fixture(section(yaml, "fixture")); }, "s.yaml", "fixture.targets[0].chain[1]",
                    "target 'A': unknown PSD id 'PSD3'");
}

TEST(SectionErrors, ChainContinuingAfterANonReflectingPsd) {
  const std::string yaml = std::string(kFixtureHead) + "  targets: [{id: B, chain: [PSD2, PSD1]}]\n";
  expect_file_error([&] { datasets::read_fixture(section(yaml, "fixture")); }, "s.yaml", "fixture.targets[0].chain[1]",
                    "reflects nothing");
}

TEST(SectionErrors, DuplicateIdsAndBadTagFamily) {
  std::string yaml = std::string(kFixtureHead) +
                     "    - {id: PSD1, T_fixture_psd: {translation: [1, 0, 0], quat_wxyz: [1, 0, 0, 0]}, active_size: [1, 1]}\n"
                     "  targets: [{id: P, chain: [PSD1]}]\n";
  expect_file_error([&] { datasets::read_fixture(section(yaml, "fixture")); }, "s.yaml", "fixture.psds[2].id",
                    "duplicate PSD id 'PSD1'");
  const std::string tag = "{id: 0, family: %s, size: 20, T_fixture_tag: {translation: [0, 0, 0], quat_wxyz: [1, 0, 0, 0]}}";
  auto with_tags = [&](const std::string& a, const std::string& b) {
    return std::string(kFixtureHead) + "  tags: [" + a + ", " + b + "]\n  targets: [{id: P, chain: [PSD1]}]\n";
  };
  auto tag_of = [&](int id, const std::string& family) {
    std::string t = tag;
    t.replace(t.find("%s"), 2, family);
    t.replace(t.find("id: 0"), 5, "id: " + std::to_string(id));
    return t;
  };
  expect_file_error([&] { datasets::read_fixture(section(with_tags(tag_of(3, "tag36h11"), tag_of(3, "tag36h11")), "fixture")); },
                    "s.yaml", "fixture.tags[1].id", "duplicate tag id 3");
  expect_file_error([&] { datasets::read_fixture(section(with_tags(tag_of(0, "tag36h11"), tag_of(1, "tag25h9")), "fixture")); },
                    "s.yaml", "fixture.tags[1].family", "expected tag36h11");
}

TEST(SectionErrors, CameraWrongDistortionLengthAndBadSize) {
  const std::string base = "camera: {width: 640, height: 480, fx: 500, fy: 500, cx: 319.5, cy: 239.5";
  expect_file_error([&] { datasets::read_camera(section(base + ", distortion: [0, 0, 0, 0]}", "camera")); }, "s.yaml",
                    "camera.distortion", "expected 5 values, got 4");
  expect_file_error([&] { datasets::read_camera(section("camera: {width: 0, height: 480, fx: 1, fy: 1, cx: 0, cy: 0}", "camera")); },
                    "s.yaml", "camera.width", "positive");
  // T_flange_camera absent: identity.
  EXPECT_TRUE(datasets::read_camera(section(base + "}", "camera")).T_flange_camera.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(SectionErrors, NegativeNoise) {
  expect_file_error([] { datasets::read_noise(section("noise: {joint_rad: -1e-5, psd_mm: 0.002}", "noise")); }, "s.yaml",
                    "noise.joint_rad", ">= 0");
}

TEST(SectionFiles, JsonRobotFileIsAccepted) {
  const auto path = std::filesystem::temp_directory_path() / ("pointcal-robot-" + std::to_string(::getpid()) + ".json");
  {
    std::ofstream out(path);
    out << R"({"robot": {"name": "one joint", "convention": "dh", "joints": [)"
        << R"({"d": 100.0, "a": 50.0, "alpha": 0.0, "theta_offset": 0.0, "min": -3.0, "max": 3.0}]}})";
  }
  const kinematics::RobotModel robot = datasets::load_robot_file(path);
  std::filesystem::remove(path);
  ASSERT_EQ(robot.joint_count(), 1);
  // One DH link at theta = pi/2: the flange at (0, a, d).
  const Eigen::Isometry3d T = kinematics::flange_pose(robot, Eigen::VectorXd::Constant(1, M_PI / 2));
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(0, 50, 100)).norm(), 0.0, 1e-12);
}
