// The shipped sample datasets calibrate to the simulator's truth, and the
// one with frames goes through offline vision.
#include <gtest/gtest.h>

#include <filesystem>

#include "pointcal/app/calibration_job.hpp"

using namespace pointcal;
namespace fs = std::filesystem;

namespace {
void expect_within_sigma(const app::CalibrationJob& job) {
  ASSERT_TRUE(job.dataset.ground_truth.has_value());
  const auto& r = job.result;
  EXPECT_FALSE(r.identifiable[0]);
  int identified = 0;
  for (int i = 1; i < 6; ++i) {
    if (!r.identifiable[static_cast<std::size_t>(i)]) continue;
    ++identified;
    const double sigma = *r.offsets_sigma_rad[static_cast<std::size_t>(i)];
    EXPECT_LT(std::abs(r.offsets_rad[i] - job.dataset.ground_truth->joint_offsets_rad[i]), 4.0 * sigma) << "joint " << i + 1;
  }
  EXPECT_GE(identified, 4);
}
}  // namespace

TEST(Samples, RecordsOnlyDatasetCalibratesWithinSigma) {
  const fs::path out = fs::temp_directory_path() / ("pointcal-sample-" + std::to_string(::getpid()));
  app::CalibrationJobOptions options;
  options.folds = 0;
  const auto job = app::run_calibration_job(POINTCAL_SOURCE_DIR "/datasets/samples/irb120-dual-psd", out, options);
  expect_within_sigma(job);
  EXPECT_FALSE(job.vision.has_value());  // no frames
  EXPECT_TRUE(fs::exists(out / "result.yaml"));
  fs::remove_all(out);
}

TEST(Samples, FramesDatasetRunsVisionOfflineAndAgreesWithTheSolvedFixture) {
  const fs::path out = fs::temp_directory_path() / ("pointcal-sample-frames-" + std::to_string(::getpid()));
  app::CalibrationJobOptions options;
  options.folds = 0;
  const auto job = app::run_calibration_job(POINTCAL_SOURCE_DIR "/datasets/samples/irb120-dual-psd-frames", out, options);
  expect_within_sigma(job);
  ASSERT_TRUE(job.vision.has_value());
  EXPECT_GE(job.vision->used.size(), 1u);
  ASSERT_TRUE(job.vision->T_base_fixture.has_value());
  // The vision estimate (nominal kinematics and hand-eye) lands within a few mm of the solved pose.
  const Eigen::Isometry3d D = job.vision->T_base_fixture->inverse() * job.result.T_base_fixture;
  EXPECT_LT(D.translation().norm(), 5.0);
  fs::remove_all(out);
}
