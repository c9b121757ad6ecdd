// Contact datasets (CONTRACT.md §5b): read, write, the errors, and the
// import of per-socket CSV folders (`pointcal import-contacts`).
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <gtest/gtest.h>

#include "datasets_test_support.hpp"
#include "pointcal/datasets/contact_import.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/section_files.hpp"

namespace {

namespace fs = std::filesystem;
using pointcal::test::expect_file_error;

const char* kRobot = R"(robot:
  name: two-link
  convention: mdh
  joints:
    - {d: 100.0, a: 0.0, alpha: 0.0, theta_offset: 0.0, min: -3.0, max: 3.0}
    - {d: 0.0, a: 200.0, alpha: 1.5707963267948966, theta_offset: 0.0, min: -3.0, max: 3.0}
)";

std::string contact_yaml(const std::string& contact_body, const std::string& records) {
  return std::string("format: pointcal-dataset\nversion: 1\n") + kRobot +
         "noise: {joint_rad: 1.0e-4, contact_mm: 0.05}\ncontact:\n" + contact_body + "records:\n" + records;
}

const char* kContact = R"(  tool_point: [0.0, 0.0, 30.0]
  tool_tolerance_mm: 5.0
  sockets:
    - {id: a.0, group: a}
    - {id: a.1, group: a}
  distances:
    - {between: [a.0, a.1], mm: 50.0}
)";

const char* kRecords = R"(  - {id: 0, target: a.0, joints: [0.1, 0.2]}
  - {id: 1, target: a.1, joints: [0.3, -0.4]}
)";

class ContactDataset : public ::testing::Test {
 protected:
  fs::path dir = fs::temp_directory_path() / ("pointcal_contact_" + std::to_string(::getpid()) + "_" +
                                              ::testing::UnitTest::GetInstance()->current_test_info()->name());
  void SetUp() override { fs::create_directories(dir); }
  void TearDown() override { fs::remove_all(dir); }
  std::string write(const std::string& text) {
    std::ofstream(dir / "dataset.yaml") << text;
    return (dir / "dataset.yaml").string();
  }
};

TEST_F(ContactDataset, ReadsEveryKeyAndWritesTheSameBack) {
  write(contact_yaml(kContact, kRecords));
  const auto dataset = pointcal::datasets::read_dataset(dir);
  ASSERT_TRUE(dataset.contact);
  EXPECT_EQ(dataset.contact->tool_point_tip_mm, Eigen::Vector3d(0, 0, 30));
  EXPECT_EQ(*dataset.contact->tool_tolerance_mm, 5.0);
  ASSERT_EQ(dataset.contact->sockets.size(), 2u);
  EXPECT_EQ(dataset.contact->sockets[1].id, "a.1");
  EXPECT_EQ(dataset.contact->sockets[1].group, "a");
  ASSERT_EQ(dataset.contact->distances.size(), 1u);
  EXPECT_EQ(dataset.contact->distances[0].distance_mm, 50.0);
  ASSERT_TRUE(dataset.noise && dataset.contact->contact_noise_mm);
  EXPECT_EQ(*dataset.contact->contact_noise_mm, 0.05);
  EXPECT_EQ(dataset.noise->joint_rad, 1.0e-4);
  ASSERT_EQ(dataset.records.size(), 2u);
  EXPECT_EQ(dataset.records[1].target, "a.1");
  EXPECT_TRUE(dataset.records[1].psd.empty());
  EXPECT_EQ(dataset.records[1].joints[1], -0.4);

  const fs::path copy = dir / "copy";
  pointcal::datasets::write_dataset(copy, dataset);
  const std::string text = pointcal::datasets::dataset_to_yaml(dataset);
  EXPECT_EQ(text.find("laser"), std::string::npos) << text;
  EXPECT_EQ(text.find("psd"), std::string::npos) << text;
  const auto again = pointcal::datasets::read_dataset(copy);
  EXPECT_EQ(pointcal::datasets::dataset_to_yaml(again), text);
  EXPECT_EQ(*again.contact->contact_noise_mm, 0.05);
  EXPECT_NE(text.find("contact_mm: 0.05"), std::string::npos) << text;
}

TEST_F(ContactDataset, ExactBallCentreWhenTheToleranceIsAbsent) {
  write(contact_yaml("  tool_point: [1.0, 2.0, 3.0]\n  sockets: [{id: s, group: g}]\n",
                     "  - {id: 0, target: s, joints: [0.0, 0.0]}\n"));
  const auto dataset = pointcal::datasets::read_dataset(dir);
  EXPECT_FALSE(dataset.contact->tool_tolerance_mm);
  EXPECT_TRUE(dataset.contact->distances.empty());
}

TEST_F(ContactDataset, ARecordMustNameASocket) {
  const std::string file = write(contact_yaml(kContact, "  - {id: 4, target: b.0, joints: [0.1, 0.2]}\n"));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "records[0] (id 4).target",
                    "unknown socket 'b.0' (contact.sockets: a.0, a.1)");
}

TEST_F(ContactDataset, PsdReadingsAndContactRecordsDoNotMix) {
  const std::string file = write(contact_yaml(
      kContact, "  - {id: 0, target: a.0, joints: [0.1, 0.2], psd: {PSD1: {x: 0.0, y: 0.0}}}\n"));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "records[0] (id 0).psd", "PSD or contact");
}

TEST_F(ContactDataset, SocketAndDistanceErrorsNameTheKey) {
  std::string file = write(contact_yaml("  tool_point: [0.0, 0.0, 0.0]\n  sockets: [{id: s, group: g}, {id: s, group: h}]\n",
                                        kRecords));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "contact.sockets[1].id", "duplicate socket id 's'");
  file = write(contact_yaml("  tool_point: [0.0, 0.0, 0.0]\n  sockets: [{id: a.0, group: a}]\n"
                            "  distances: [{between: [a.0, z], mm: 50.0}]\n",
                            kRecords));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "contact.distances[0].between[1]",
                    "unknown socket id 'z'");
  file = write(contact_yaml("  tool_point: [0.0, 0.0, 0.0]\n  sockets: [{id: a.0, group: a}, {id: a.1, group: a}]\n"
                            "  distances: [{between: [a.0, a.1], mm: -1.0}]\n",
                            kRecords));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "contact.distances[0].mm", "> 0");
  file = write(contact_yaml("  sockets: [{id: a.0, group: a}]\n", kRecords));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "contact.tool_point", "missing required key");
  file = write(contact_yaml("  tool_point: [0.0, 0.0, 0.0]\n  tool_tolerance_mm: 0.0\n  sockets: [{id: a.0, group: a}]\n",
                            kRecords));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "contact.tool_tolerance_mm", "> 0");
}

TEST_F(ContactDataset, AContactRecordWithTheWrongJointCountIsNamed) {
  const std::string file = write(contact_yaml(kContact, "  - {id: 2, target: a.0, joints: [0.1]}\n"));
  expect_file_error([&] { pointcal::datasets::read_dataset(dir); }, file, "records[0] (id 2).joints",
                    "expected 2 values, got 1");
}

// --- import --------------------------------------------------------------------

pointcal::kinematics::RobotModel two_link() {
  pointcal::kinematics::RobotModel robot;
  robot.convention = pointcal::kinematics::DhConvention::modified;
  robot.joints.resize(2);
  robot.joints[0].d_mm = 100.0;
  robot.joints[1].a_mm = 200.0;
  return robot;
}

TEST_F(ContactDataset, ImportsPlacementsAndSocketsInOrder) {
  fs::create_directories(dir / "left");
  fs::create_directories(dir / "right");
  std::ofstream(dir / "right" / "hole_0.csv") << "0.5,0.6\n";
  std::ofstream(dir / "left" / "hole_1.csv") << "# comment\n1.0e-01,2.0e-01\n\n0.3, -0.4\n";
  std::ofstream(dir / "left" / "hole_0.csv") << "0.7,0.8\n";
  std::ofstream(dir / "left" / "notes.txt") << "ignored\n";
  pointcal::datasets::ContactImportOptions options;
  options.socket_distance_mm = 50.0;
  options.tool_tolerance_mm = 10.0;
  options.tool_point_tip_mm = Eigen::Vector3d(0, 0, 30);
  const auto dataset = pointcal::datasets::import_contact_folder(dir, two_link(), options);
  ASSERT_EQ(dataset.contact->sockets.size(), 3u);
  EXPECT_EQ(dataset.contact->sockets[0].id, "left.0");
  EXPECT_EQ(dataset.contact->sockets[1].id, "left.1");
  EXPECT_EQ(dataset.contact->sockets[2].id, "right.0");
  EXPECT_EQ(dataset.contact->sockets[2].group, "right");
  ASSERT_EQ(dataset.contact->distances.size(), 1u);  // right has one socket: no distance
  EXPECT_EQ(dataset.contact->distances[0].socket_a, "left.0");
  EXPECT_EQ(dataset.contact->distances[0].socket_b, "left.1");
  ASSERT_EQ(dataset.records.size(), 4u);
  EXPECT_EQ(dataset.records[0].target, "left.0");
  EXPECT_EQ(dataset.records[2].target, "left.1");
  EXPECT_EQ(dataset.records[2].joints[1], -0.4);
  EXPECT_EQ(dataset.records[3].id, 3);
  EXPECT_EQ(dataset.records[3].target, "right.0");
}

TEST_F(ContactDataset, AMalformedCsvRowIsOneErrorNamingFileAndLine) {
  fs::create_directories(dir / "p");
  const std::string file = (dir / "p" / "hole_0.csv").string();
  std::ofstream(file) << "0.1,0.2\n0.1,abc\n";
  expect_file_error([&] { pointcal::datasets::import_contact_folder(dir, two_link(), {}); }, file, "line 2",
                    "value 2 'abc' is not a finite number");
  std::ofstream(file) << "0.1,0.2\n\n0.1,0.2,0.3\n";
  expect_file_error([&] { pointcal::datasets::import_contact_folder(dir, two_link(), {}); }, file, "line 3",
                    "expected 2 comma-separated joint readings, got 3");
  std::ofstream(file) << "0.1,nan\n";
  expect_file_error([&] { pointcal::datasets::import_contact_folder(dir, two_link(), {}); }, file, "line 1",
                    "not a finite number");
}

TEST_F(ContactDataset, AFolderWithoutPlacementsIsNamed) {
  expect_file_error([&] { pointcal::datasets::import_contact_folder(dir, two_link(), {}); }, dir.string(), "",
                    "no placement found");
}

}  // namespace
