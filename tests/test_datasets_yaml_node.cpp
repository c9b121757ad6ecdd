// YamlNode: every bad-input kind gives a FileError naming the file, the key
// path and what was expected (CONTRACT.md §1); JSON documents are accepted.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <unistd.h>

#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/yaml_node.hpp"
#include "datasets_test_support.hpp"

using pointcal::datasets::FileError;
using pointcal::datasets::YamlNode;

using pointcal::test::expect_file_error;
using pointcal::test::same_bits;

namespace {


const char* kDoc = R"(
robot:
  name: two-link
  joints:
    - {d: 1.5, a: 0, alpha: 0}
    - {d: .nan, a: 2, alpha: .inf, n: 3}
  flag: yes
  list: [1, 2, 3]
  empty:
)";

}  // namespace

TEST(FileError, MessageJoinsFileKeyPathAndMessage) {
  EXPECT_STREQ(FileError("a.yaml", "robot.joints[2].d", "expected a number").what(),
               "a.yaml: robot.joints[2].d: expected a number");
  EXPECT_STREQ(FileError("a.yaml", "", "cannot open").what(), "a.yaml: cannot open");
  EXPECT_STREQ(FileError("", "x", "bad").what(), "x: bad");
}

TEST(YamlNode, ReadsValuesAndTracksPaths) {
  const YamlNode root = YamlNode::from_string(kDoc, "doc.yaml");
  const YamlNode joint = root["robot"]["joints"].at(0);
  EXPECT_EQ(joint.path(), "robot.joints[0]");
  EXPECT_EQ(joint["d"].as_double(), 1.5);
  EXPECT_EQ(root["robot"]["name"].as_string(), "two-link");
  EXPECT_TRUE(root["robot"]["flag"].as_bool());
  EXPECT_EQ(root["robot"]["list"].as_doubles(3), Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(root["robot"]["joints"].at(1)["n"].as_int(), 3);
  EXPECT_TRUE(root["robot"].has("empty"));
  EXPECT_FALSE(root["robot"].optional("empty").has_value());   // null counts as absent
  EXPECT_FALSE(root["robot"].optional("unknown").has_value());
  EXPECT_EQ(root["robot"]["joints"].size(), 2u);
}

TEST(YamlNode, MissingKeyNamesThePath) {
  const YamlNode root = YamlNode::from_string(kDoc, "doc.yaml");
  expect_file_error([&] { root["robot"]["joints"].at(0)["theta_offset"]; }, "doc.yaml", "robot.joints[0].theta_offset",
                    "missing required key");
}

TEST(YamlNode, WrongTypeNamesThePath) {
  const YamlNode root = YamlNode::from_string(kDoc, "doc.yaml");
  expect_file_error([&] { root["robot"]["name"].as_double(); }, "doc.yaml", "robot.name", "expected a number");
  expect_file_error([&] { root["robot"]["list"].as_string(); }, "doc.yaml", "robot.list", "expected a string");
  expect_file_error([&] { root["robot"]["name"]["x"]; }, "doc.yaml", "robot.name", "expected a map");
  expect_file_error([&] { root["robot"]["joints"].at(0)["d"].as_int(); }, "doc.yaml", "robot.joints[0].d",
                    "expected an integer");
}

TEST(YamlNode, WrongArrayLengthNamesExpectedAndActual) {
  const YamlNode root = YamlNode::from_string(kDoc, "doc.yaml");
  expect_file_error([&] { root["robot"]["list"].as_doubles(6); }, "doc.yaml", "robot.list", "expected 6 values, got 3");
  expect_file_error([&] { root["robot"]["list"].as_vector2(); }, "doc.yaml", "robot.list", "expected 2 values, got 3");
}

TEST(YamlNode, NonFiniteNumbersAreRejected) {
  const YamlNode root = YamlNode::from_string(kDoc, "doc.yaml");
  expect_file_error([&] { root["robot"]["joints"].at(1)["d"].as_double(); }, "doc.yaml", "robot.joints[1].d",
                    "expected a finite number");
  expect_file_error([&] { root["robot"]["joints"].at(1)["alpha"].as_double(); }, "doc.yaml", "robot.joints[1].alpha",
                    "expected a finite number");
}

TEST(YamlNode, ErrorsCarryTheLine) {
  const YamlNode root = YamlNode::from_string(kDoc, "doc.yaml");
  try {
    root["robot"]["joints"].at(1)["d"].as_double();
    FAIL();
  } catch (const FileError& e) {
    EXPECT_NE(std::string(e.what()).find("line 6"), std::string::npos) << e.what();  // 1-based, after the leading newline
  }
}

TEST(YamlNode, MalformedYamlNamesFileAndLine) {
  expect_file_error([] { YamlNode::from_string("a: [1, 2\nb: 3\n", "bad.yaml"); }, "bad.yaml", "", "malformed YAML at line");
}

TEST(YamlNode, MissingFileNamesTheFile) {
  const std::string path = "/nonexistent-dir-pointcal/robot.yaml";
  expect_file_error([&] { YamlNode::load_file(path); }, path, "", "cannot open");
}

TEST(YamlNode, LoadsAFileFromDisk) {
  const auto path = std::filesystem::temp_directory_path() / ("pointcal-yaml-node-" + std::to_string(::getpid()) + ".yaml");
  std::ofstream(path) << "x: [1, 2.5]\n";
  const YamlNode root = YamlNode::load_file(path);
  EXPECT_EQ(root.file(), path.string());
  EXPECT_EQ(root["x"].as_vector2(), Eigen::Vector2d(1, 2.5));
  std::filesystem::remove(path);
}

TEST(YamlNode, AcceptsJson) {
  const YamlNode root = YamlNode::from_string(R"({"robot": {"joints": [{"d": 1.25, "ok": true}], "name": "j"}})", "r.json");
  EXPECT_EQ(root["robot"]["joints"].at(0)["d"].as_double(), 1.25);
  EXPECT_TRUE(root["robot"]["joints"].at(0)["ok"].as_bool());
  EXPECT_EQ(root["robot"]["name"].as_string(), "j");
  expect_file_error([&] { root["robot"]["joints"].at(0)["a"]; }, "r.json", "robot.joints[0].a", "missing required key");
}

TEST(YamlNode, AssignmentRebindsWithoutWritingIntoTheDocument) {
  // yaml-cpp's Node::operator= writes through to the tree; YamlNode's must not.
  const YamlNode root = YamlNode::from_string("a: 1\nb: 2\n", "doc.yaml");
  YamlNode n = root["a"];
  n = root["b"];
  EXPECT_EQ(n.as_int(), 2);
  EXPECT_EQ(root["a"].as_int(), 1);
  EXPECT_EQ(n.path(), "b");
}
