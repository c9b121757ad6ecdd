// Datasets (CONTRACT.md §5): a hand-written dataset reads as written; each
// kind of bad record is rejected naming the file and the record; a full
// dataset survives write -> read to the bit; DatasetWriter keeps a valid
// dataset.yaml on disk after every append and resumes where it stopped.
#include <gtest/gtest.h>

#include <unistd.h>

#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "datasets_test_support.hpp"

using namespace pointcal;
using datasets::Dataset;
using datasets::FileError;
namespace fs = std::filesystem;

using pointcal::test::expect_file_error;
using pointcal::test::same_bits;

namespace {

// A fresh directory per test, removed afterwards.
struct TempDir {
  fs::path path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() /
           ("pointcal-dataset-" + std::to_string(::getpid()) + "-" + info->test_suite_name() + "-" + info->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

void write_text(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}



// A three-joint arm (nothing may assume six), written by hand from CONTRACT.md §5.
const std::string kDataset = R"(format: pointcal-dataset
version: 1
robot:
  name: three-link
  convention: dh
  joints:
    - {d: 100.0, a: 0.0, alpha: 1.5707963267948966, theta_offset: 0.0, min: -3.0, max: 3.0}
    - {d: 0.0, a: 200.0, alpha: 0.0, theta_offset: -0.5, min: -3.0, max: 3.0}
    - {d: 0.0, a: 150.0, alpha: 0.0, theta_offset: 0.0, min: -3.0, max: 3.0}
laser:
  origin: [0.0, 40.0, 30.0]
  direction: [0.0, 0.0, 1.0]
fixture:
  name: test fixture
  psds:
    - {id: PSD1, T_fixture_psd: {translation: [-40, 0, 20], quat_wxyz: [1, 0, 0, 0]}, active_size: [10, 10], reflectance: 0.3}
    - {id: PSD2, T_fixture_psd: {translation: [40, 0, 20], quat_wxyz: [1, 0, 0, 0]}, active_size: [10, 10], reflectance: 0.3}
  targets:
    - {id: A, chain: [PSD1, PSD2]}
    - {id: P, chain: [PSD1]}
noise:
  joint_rad: 1.0e-5
  psd_mm: 0.002
records:
  - id: 3
    target: A
    joints: [0.1, -0.2, 0.3]
    psd:
      PSD1: {x: 0.0012, y: -0.0008, intensity: 0.83}
      PSD2: {x: -0.0021, y: 0.0004, intensity: 0.21}
    images: [images/r000.png]
    time: "2026-12-13T18:00:00Z"
    alignment:
      moves: 7
      seconds: 6.4
      error_mm: [0.8, 0.09, 0.011, 0.004]
  - id: 7
    target: P
    joints: [0.4, 0.5, -0.6]
    psd:
      PSD1: {x: 0.001, y: 0.002, intensity: 0.9}
frames:
  - {image: images/f000.png, joints: [0, 0, 0], laser: on}
  - {image: images/f001.png, joints: [0.1, 0, 0], laser: off}
ground_truth:
  joint_offsets: [0.0, 0.001, -0.002]
  T_base_fixture: {translation: [500, 0, 100], quat_wxyz: [0, 0, 0, 1]}
unknown_key: ignored
)";

// Writes the dataset text (with `from` replaced by `to`) and its images into `dir`.
void make_dataset(const fs::path& dir, const std::string& from = "", const std::string& to = "") {
  std::string text = kDataset;
  if (!from.empty()) {
    const auto at = text.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    text.replace(at, from.size(), to);
  }
  write_text(dir / "dataset.yaml", text);
  for (const char* image : {"images/r000.png", "images/f000.png", "images/f001.png"}) write_text(dir / image, "png");
}

records::Record make_record(int id, const std::string& target, double q0) {
  records::Record record;
  record.id = id;
  record.target = target;
  record.joints = Eigen::Vector3d(q0, -q0 / 3.0, 0.1 * q0);
  record.psd["PSD1"] = {q0 * 1e-3, -1.0 / 7.0 * 1e-3, 0.5};
  return record;
}

}  // namespace

TEST(ReadDataset, HandWrittenDatasetReadsAsWritten) {
  TempDir dir;
  make_dataset(dir.path);
  const Dataset d = datasets::read_dataset(dir.path);
  EXPECT_EQ(d.robot.joint_count(), 3);
  EXPECT_EQ(d.robot.joints[1].theta_offset_rad, -0.5);
  EXPECT_FALSE(d.camera.has_value());
  ASSERT_TRUE(d.noise.has_value());
  EXPECT_EQ(d.noise->psd_mm, 0.002);
  ASSERT_EQ(d.records.size(), 2u);
  const records::Record& r = d.records[0];
  EXPECT_EQ(r.id, 3);
  EXPECT_EQ(r.target, "A");
  EXPECT_EQ(r.joints, Eigen::Vector3d(0.1, -0.2, 0.3));
  ASSERT_EQ(r.psd.size(), 2u);
  EXPECT_EQ(r.psd.at("PSD2").x_mm, -0.0021);
  EXPECT_EQ(r.psd.at("PSD1").intensity, 0.83);
  EXPECT_EQ(r.images, std::vector<std::string>{"images/r000.png"});
  EXPECT_EQ(r.time, "2026-12-13T18:00:00Z");
  ASSERT_TRUE(r.alignment.has_value());
  EXPECT_EQ(r.alignment->moves, 7);
  EXPECT_EQ(r.alignment->error_mm, (std::vector<double>{0.8, 0.09, 0.011, 0.004}));
  EXPECT_EQ(d.records[1].psd.count("PSD2"), 0u);  // not lit: absent
  ASSERT_EQ(d.frames.size(), 2u);
  EXPECT_TRUE(d.frames[0].laser_on);
  EXPECT_FALSE(d.frames[1].laser_on);
  ASSERT_TRUE(d.ground_truth.has_value());
  EXPECT_EQ(d.ground_truth->joint_offsets_rad, Eigen::Vector3d(0.0, 0.001, -0.002));
  // quat [0, 0, 0, 1] is Rz(pi).
  EXPECT_NEAR((d.ground_truth->T_base_fixture.linear() - Eigen::Vector3d(-1, -1, 1).asDiagonal().toDenseMatrix()).norm(),
              0.0, 1e-15);
}

TEST(ReadDataset, JointCountMismatchNamesTheRecord) {
  TempDir dir;
  make_dataset(dir.path, "joints: [0.4, 0.5, -0.6]", "joints: [0.4, 0.5]");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(), "records[1] (id 7).joints",
                    "expected 3 values, got 2");
}

TEST(ReadDataset, UnknownTargetIdNamesTheRecord) {
  TempDir dir;
  make_dataset(dir.path, "target: P", "target: Q");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(),
                    "records[1] (id 7).target", "unknown target 'Q' (fixture targets: A, P)");
}

TEST(ReadDataset, UnknownPsdIdInAReadingNamesTheRecord) {
  TempDir dir;
  make_dataset(dir.path, "PSD1: {x: 0.001, y: 0.002", "PSD9: {x: 0.001, y: 0.002");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(),
                    "records[1] (id 7).psd.PSD9", "unknown PSD id 'PSD9'");
}

TEST(ReadDataset, NonFiniteReadingNamesTheRecord) {
  TempDir dir;
  make_dataset(dir.path, "x: 0.001, y: 0.002", "x: .nan, y: 0.002");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(),
                    "records[1] (id 7).psd.PSD1.x", "expected a finite number");
}

TEST(ReadDataset, DuplicateRecordId) {
  TempDir dir;
  make_dataset(dir.path, "id: 7", "id: 3");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(), "records[1] (id 3).id",
                    "duplicate record id 3 (also records[0] (id 3))");
}

TEST(ReadDataset, MissingImageNamesRecordAndPath) {
  TempDir dir;
  make_dataset(dir.path);
  fs::remove(dir.path / "images/r000.png");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(),
                    "records[0] (id 3).images[0]", "image file 'images/r000.png' not found");
}

TEST(ReadDataset, MissingRequiredKeyInARecord) {
  TempDir dir;
  make_dataset(dir.path, "    target: A\n", "");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(),
                    "records[0] (id 3).target", "missing required key");
}

TEST(ReadDataset, FrameJointCountAndLaserState) {
  TempDir dir;
  make_dataset(dir.path, "joints: [0.1, 0, 0], laser: off", "joints: [0.1, 0, 0], laser: dim");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(), "frames[1].laser",
                    "expected on or off");
  make_dataset(dir.path, "joints: [0, 0, 0], laser: on", "joints: [0, 0, 0, 0], laser: on");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(), "frames[0].joints",
                    "expected 3 values, got 4");
}

TEST(ReadDataset, WrongFormatOrVersion) {
  TempDir dir;
  make_dataset(dir.path, "format: pointcal-dataset", "format: pointcal-result");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(), "format",
                    "expected pointcal-dataset");
  make_dataset(dir.path, "version: 1", "version: 2");
  expect_file_error([&] { datasets::read_dataset(dir.path); }, (dir.path / "dataset.yaml").string(), "version",
                    "unsupported version 2");
}

TEST(ReadDataset, MissingDirectoryNamesTheFile) {
  const fs::path dir = "/nonexistent-pointcal-dataset";
  expect_file_error([&] { datasets::read_dataset(dir); }, (dir / "dataset.yaml").string(), "", "cannot open");
}

TEST(ReadDataset, JsonDatasetIsAccepted) {
  TempDir dir;
  write_text(dir.path / "dataset.yaml", R"({"format": "pointcal-dataset", "version": 1,
    "robot": {"convention": "mdh", "joints": [{"d": 1, "a": 2, "alpha": 0, "theta_offset": 0, "min": -1, "max": 1}]},
    "laser": {"origin": [0, 0, 0], "direction": [1, 0, 0]},
    "fixture": {"psds": [{"id": "S", "T_fixture_psd": {"translation": [0, 0, 0], "quat_wxyz": [1, 0, 0, 0]},
                          "active_size": [5, 5]}],
                "targets": [{"id": "P", "chain": ["S"]}]},
    "records": [{"id": 0, "target": "P", "joints": [0.25], "psd": {"S": {"x": 0.5, "y": -0.5}}}]})");
  const Dataset d = datasets::read_dataset(dir.path);
  EXPECT_EQ(d.robot.convention, kinematics::DhConvention::modified);
  ASSERT_EQ(d.records.size(), 1u);
  EXPECT_EQ(d.records[0].psd.at("S").y_mm, -0.5);
}

TEST(WriteDataset, FullDatasetRoundTripsToTheBit) {
  TempDir dir;
  make_dataset(dir.path);
  Dataset d = datasets::read_dataset(dir.path);
  // Numbers with long decimal forms, and every optional part present.
  d.records[1].joints = Eigen::Vector3d(1.0 / 3.0, -M_PI / 7.0, 1e-300);
  d.records[1].psd["PSD2"] = {2.0 / 3.0 * 1e-3, -0.1, 1.0 / 9.0};
  d.camera = vision::CameraModel{1280, 1024, 1100.0 / 3.0, 1100.1, 639.5, 511.5, {0.1, -0.01, 1e-4, 0, 1.0 / 3.0},
                                 Eigen::Isometry3d::Identity()};
  d.ground_truth->joint_offsets_rad = Eigen::Vector3d(-1e-5 / 3.0, 2e-4 / 7.0, 0.0);
  const fs::path out = dir.path / "copy";
  datasets::write_dataset(out, d);
  fs::create_directories(out / "images");
  for (const char* image : {"images/r000.png", "images/f000.png", "images/f001.png"}) fs::copy(dir.path / image, out / image);
  const Dataset back = datasets::read_dataset(out);

  ASSERT_EQ(back.records.size(), d.records.size());
  for (std::size_t i = 0; i < d.records.size(); ++i) {
    const records::Record &a = back.records[i], &b = d.records[i];
    EXPECT_EQ(a.id, b.id);
    EXPECT_EQ(a.target, b.target);
    EXPECT_TRUE(same_bits(a.joints, b.joints)) << i;
    ASSERT_EQ(a.psd.size(), b.psd.size());
    for (const auto& [id, reading] : b.psd) {
      EXPECT_TRUE(same_bits(a.psd.at(id).x_mm, reading.x_mm));
      EXPECT_TRUE(same_bits(a.psd.at(id).y_mm, reading.y_mm));
      EXPECT_TRUE(same_bits(a.psd.at(id).intensity, reading.intensity));
    }
    EXPECT_EQ(a.images, b.images);
    EXPECT_EQ(a.time, b.time);
    ASSERT_EQ(a.alignment.has_value(), b.alignment.has_value());
    if (b.alignment) {
      EXPECT_EQ(a.alignment->moves, b.alignment->moves);
      EXPECT_TRUE(same_bits(a.alignment->seconds, b.alignment->seconds));
      EXPECT_EQ(a.alignment->error_mm, b.alignment->error_mm);
    }
  }
  ASSERT_EQ(back.frames.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(back.frames[i].image, d.frames[i].image);
    EXPECT_TRUE(same_bits(back.frames[i].joints, d.frames[i].joints));
    EXPECT_EQ(back.frames[i].laser_on, d.frames[i].laser_on);
  }
  ASSERT_TRUE(back.camera && back.noise && back.ground_truth);
  EXPECT_TRUE(same_bits(back.camera->fx_px, d.camera->fx_px));
  EXPECT_TRUE(same_bits(back.camera->distortion[4], d.camera->distortion[4]));
  EXPECT_TRUE(same_bits(back.noise->joint_rad, d.noise->joint_rad));
  EXPECT_TRUE(same_bits(back.ground_truth->joint_offsets_rad, d.ground_truth->joint_offsets_rad));
  EXPECT_TRUE(same_bits(back.ground_truth->T_base_fixture.matrix(), d.ground_truth->T_base_fixture.matrix()));
  EXPECT_TRUE(same_bits(back.robot.joints[0].alpha_rad, d.robot.joints[0].alpha_rad));
  EXPECT_EQ(back.fixture.targets[0].chain, d.fixture.targets[0].chain);
}

TEST(WriteDataset, RefusesAnInvalidDatasetAndWritesNothing) {
  TempDir dir;
  make_dataset(dir.path);
  Dataset d = datasets::read_dataset(dir.path);
  d.records[0].joints = Eigen::Vector2d(0, 0);
  const fs::path out = dir.path / "bad";
  expect_file_error([&] { datasets::write_dataset(out, d); }, (out / "dataset.yaml").string(), "records[0] (id 3).joints",
                    "expected 3 values, got 2");
  EXPECT_FALSE(fs::exists(out / "dataset.yaml"));
  d.records[0].joints = Eigen::Vector3d(0, NAN, 0);
  expect_file_error([&] { datasets::write_dataset(out, d); }, (out / "dataset.yaml").string(),
                    "records[0] (id 3).joints[1]", "expected a finite number");
}

TEST(DatasetWriter, AppendResumeAppendKeepsEveryRecordInOrder) {
  TempDir dir;
  make_dataset(dir.path);
  Dataset header = datasets::read_dataset(dir.path);
  header.records.clear();
  header.frames.clear();
  header.ground_truth.reset();
  const fs::path session = dir.path / "session";
  std::vector<records::Record> appended;
  {
    auto writer = datasets::DatasetWriter::create(session, header);
    EXPECT_TRUE(datasets::read_dataset(session).records.empty());
    for (int k = 0; k < 3; ++k) {
      appended.push_back(make_record(10 + k, k % 2 ? "P" : "A", 0.1 * (k + 1)));
      writer.append(appended.back());
      // After every append the file on disk is a complete, valid dataset.
      EXPECT_EQ(datasets::read_dataset(session).records.size(), static_cast<std::size_t>(k + 1));
    }
  }  // the session "stops" here
  auto writer = datasets::DatasetWriter::resume(session);
  EXPECT_EQ(writer.dataset().records.size(), 3u);
  for (int k = 3; k < 5; ++k) {
    appended.push_back(make_record(10 + k, "A", -0.1 * k));
    writer.append(appended.back());
    EXPECT_EQ(datasets::read_dataset(session).records.size(), static_cast<std::size_t>(k + 1));
  }
  write_text(session / "images/f.png", "png");
  writer.append_frame({"images/f.png", Eigen::Vector3d(0.5, 0.25, 0.125), true});
  writer.set_ground_truth({Eigen::Vector3d(0, 1e-3, -2e-3), Eigen::Isometry3d::Identity()});

  const Dataset final_dataset = datasets::read_dataset(session);
  ASSERT_EQ(final_dataset.records.size(), appended.size());
  for (std::size_t i = 0; i < appended.size(); ++i) {
    EXPECT_EQ(final_dataset.records[i].id, appended[i].id);
    EXPECT_EQ(final_dataset.records[i].target, appended[i].target);
    EXPECT_TRUE(same_bits(final_dataset.records[i].joints, appended[i].joints));
    EXPECT_TRUE(same_bits(final_dataset.records[i].psd.at("PSD1").y_mm, appended[i].psd.at("PSD1").y_mm));
  }
  ASSERT_EQ(final_dataset.frames.size(), 1u);
  EXPECT_TRUE(final_dataset.frames[0].laser_on);
  ASSERT_TRUE(final_dataset.ground_truth.has_value());
  EXPECT_EQ(final_dataset.ground_truth->joint_offsets_rad[2], -2e-3);
}

TEST(DatasetWriter, BadAppendChangesNothing) {
  TempDir dir;
  make_dataset(dir.path);
  auto writer = datasets::DatasetWriter::resume(dir.path);
  const std::string before = read_text(dir.path / "dataset.yaml");
  const std::string file = (dir.path / "dataset.yaml").string();
  expect_file_error([&] { writer.append(make_record(3, "A", 0.1)); }, file, "records[2] (id 3).id", "duplicate record id 3");
  records::Record wrong = make_record(20, "A", 0.1);
  wrong.joints = Eigen::VectorXd::Zero(6);
  expect_file_error([&] { writer.append(wrong); }, file, "records[2] (id 20).joints", "expected 3 values, got 6");
  records::Record missing_image = make_record(21, "A", 0.1);
  missing_image.images = {"images/none.png"};
  expect_file_error([&] { writer.append(missing_image); }, file, "records[2] (id 21).images[0]", "not found");
  expect_file_error([&] { writer.append_frame({"images/none.png", Eigen::Vector3d::Zero(), false}); }, file,
                    "frames[2].image", "not found");
  EXPECT_EQ(writer.dataset().records.size(), 2u);
  EXPECT_EQ(read_text(dir.path / "dataset.yaml"), before);
}

TEST(DatasetWriter, CreateRefusesToOverwriteUnlessAsked) {
  TempDir dir;
  make_dataset(dir.path);
  Dataset header = datasets::read_dataset(dir.path);
  header.records.clear();
  expect_file_error([&] { datasets::DatasetWriter::create(dir.path, header); }, (dir.path / "dataset.yaml").string(), "",
                    "already exists");
  EXPECT_EQ(datasets::read_dataset(dir.path).records.size(), 2u);
  datasets::DatasetWriter::create(dir.path, header, /*overwrite=*/true);
  EXPECT_TRUE(datasets::read_dataset(dir.path).records.empty());
}
