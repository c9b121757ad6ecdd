// result.yaml (CONTRACT.md §6): a hand-written file reads as written, a
// result survives write -> read to the bit (null sigmas and extra keys too),
// and bad files are rejected with file and key path.
#include <gtest/gtest.h>

#include <unistd.h>

#include <bit>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "datasets_test_support.hpp"

namespace fs = std::filesystem;
using pointcal::datasets::FileError;
using pointcal::datasets::ResultFile;

using pointcal::test::expect_file_error;
using pointcal::test::same_bits;

namespace {

struct TempDir {
  fs::path path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = fs::temp_directory_path() / ("pointcal-result-" + std::to_string(::getpid()) + "-" + info->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};



const std::string kResult = R"(format: pointcal-result
version: 1
joint_offsets: [0, 0.0012, -0.0007, 0.0003, 0.0001, 0]
joint_offsets_sigma: [null, 1.0e-6, 2.0e-6, 3.0e-6, 4.0e-6, null]
identifiable: [false, true, true, true, true, false]
T_base_fixture: {translation: [500, 20, 100], quat_wxyz: [1, 0, 0, 0]}
residual_rms: 0.0021
records_used: 24
method: full
)";

}  // namespace

TEST(ResultFile, HandWrittenFileReadsAsWritten) {
  TempDir dir;
  std::ofstream(dir.path / "result.yaml") << kResult << "warnings: [joint 1 not identifiable]\n";
  const ResultFile r = pointcal::datasets::read_result_file(dir.path / "result.yaml");
  ASSERT_EQ(r.joint_offsets_rad.size(), 6);
  EXPECT_EQ(r.joint_offsets_rad[1], 0.0012);
  EXPECT_FALSE(r.joint_offsets_sigma_rad[0].has_value());
  EXPECT_EQ(r.joint_offsets_sigma_rad[2], 2.0e-6);
  EXPECT_EQ(r.identifiable, (std::vector<bool>{false, true, true, true, true, false}));
  EXPECT_EQ(r.T_base_fixture.translation(), Eigen::Vector3d(500, 20, 100));
  EXPECT_EQ(r.residual_rms_mm, 0.0021);
  EXPECT_EQ(r.records_used, 24);
  EXPECT_EQ(r.method, "full");
  ASSERT_EQ(r.extra.count("warnings"), 1u);
  EXPECT_EQ(r.extra.at("warnings")[0].as<std::string>(), "joint 1 not identifiable");
}

TEST(ResultFile, RoundTripsToTheBitWithNullsAndExtras) {
  TempDir dir;
  ResultFile r;
  r.joint_offsets_rad = Eigen::VectorXd(7);
  r.joint_offsets_rad << 0, 1e-3 / 3, -M_PI * 1e-4, 1e-300, 2.0 / 7 * 1e-3, -0.0, 5e-5;
  r.joint_offsets_sigma_rad = {std::nullopt, 1e-6 / 3, 2e-6, 3e-6, 4e-6, std::nullopt, 1e-7};
  r.identifiable = {false, true, true, true, true, false, true};
  r.T_base_fixture.translation() = Eigen::Vector3d(500.0 / 3, -20.1, 1e-9);
  r.residual_rms_mm = 0.0021 / 3;
  r.records_used = 31;
  r.method = "baseline";
  r.status = "rejected";
  r.rejection = "the fit does not agree with the noise model";
  r.outliers = {{7, "does not fit the other records"}};
  YAML::Node correlations;
  correlations.push_back(0.25);
  r.extra["correlations"] = correlations;
  const fs::path file = dir.path / "result.yaml";
  pointcal::datasets::write_result_file(file, r);
  const ResultFile back = pointcal::datasets::read_result_file(file);
  ASSERT_EQ(back.joint_offsets_rad.size(), 7);
  for (int i = 0; i < 7; ++i) {
    EXPECT_TRUE(same_bits(back.joint_offsets_rad[i], r.joint_offsets_rad[i])) << i;
    ASSERT_EQ(back.joint_offsets_sigma_rad[i].has_value(), r.joint_offsets_sigma_rad[i].has_value()) << i;
    if (r.joint_offsets_sigma_rad[i]) EXPECT_TRUE(same_bits(*back.joint_offsets_sigma_rad[i], *r.joint_offsets_sigma_rad[i]));
  }
  EXPECT_EQ(back.identifiable, r.identifiable);
  for (int i = 0; i < 3; ++i) EXPECT_TRUE(same_bits(back.T_base_fixture.translation()[i], r.T_base_fixture.translation()[i]));
  EXPECT_TRUE(same_bits(back.residual_rms_mm, r.residual_rms_mm));
  EXPECT_EQ(back.records_used, 31);
  EXPECT_EQ(back.method, "baseline");
  EXPECT_EQ(back.status, "rejected");
  EXPECT_EQ(back.rejection, r.rejection);
  ASSERT_EQ(back.outliers.size(), 1u);
  EXPECT_EQ(back.outliers[0].id, 7);
  EXPECT_EQ(back.outliers[0].reason, r.outliers[0].reason);
  ASSERT_EQ(back.extra.count("correlations"), 1u);
  EXPECT_EQ(back.extra.at("correlations")[0].as<double>(), 0.25);
}

TEST(ResultFile, RefusesInconsistentResultsAndWritesNothing) {
  TempDir dir;
  const fs::path file = dir.path / "result.yaml";
  ResultFile r;
  r.joint_offsets_rad = Eigen::VectorXd::Zero(6);
  r.joint_offsets_sigma_rad.assign(5, 1e-6);
  r.identifiable.assign(6, true);
  r.method = "full";
  r.status = "accepted";
  expect_file_error([&] { pointcal::datasets::write_result_file(file, r); }, file.string(), "joint_offsets_sigma",
                    "expected 6 values, got 5");
  r.joint_offsets_sigma_rad.assign(6, 1e-6);
  r.joint_offsets_rad[2] = NAN;
  expect_file_error([&] { pointcal::datasets::write_result_file(file, r); }, file.string(), "joint_offsets[2]",
                    "expected a finite number");
  r.joint_offsets_rad[2] = 0;
  r.extra["method"] = YAML::Node("other");
  expect_file_error([&] { pointcal::datasets::write_result_file(file, r); }, file.string(), "method", "contract's keys");
  EXPECT_FALSE(fs::exists(file));
}

TEST(ResultFile, BadFilesNameTheKey) {
  TempDir dir;
  const fs::path file = dir.path / "result.yaml";
  auto write_with = [&](const std::string& from, const std::string& to) {
    std::string text = kResult;
    text.replace(text.find(from), from.size(), to);
    std::ofstream(file) << text;
  };
  write_with("identifiable: [false, true,", "identifiable: [true,");
  expect_file_error([&] { pointcal::datasets::read_result_file(file); }, file.string(), "identifiable", "expected 6");
  write_with("null, 1.0e-6", "null, -1.0e-6");
  expect_file_error([&] { pointcal::datasets::read_result_file(file); }, file.string(), "joint_offsets_sigma[1]", ">= 0");
  write_with("records_used: 24\n", "");
  expect_file_error([&] { pointcal::datasets::read_result_file(file); }, file.string(), "records_used",
                    "missing required key");
  write_with("format: pointcal-result", "format: pointcal-dataset");
  expect_file_error([&] { pointcal::datasets::read_result_file(file); }, file.string(), "format", "expected pointcal-result");
}
