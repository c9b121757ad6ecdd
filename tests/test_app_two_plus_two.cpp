// `pointcal calibrate` on the original 2 + 2 protocol written to disk (four
// records of targets A and B, no fixture estimate, no frames, laser and
// PSDs without tolerance, the skew fixture of tests/two_plus_two.hpp): both methods run and give the generator's offsets.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "command_runner.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "two_plus_two.hpp"

using namespace pointcal;
namespace fs = std::filesystem;

namespace {

/// A 2 + 2 dataset of `world` in `dir`, with the truth for the report.
void write_two_plus_two(const fs::path& dir, const test::TrueWorld& world, unsigned seed) {
  const test::GeneratorNoise noise;
  const solver::CalibrationProblem problem = test::two_plus_two_problem(world, noise, seed);
  datasets::Dataset d;
  d.robot = problem.robot;
  d.laser = problem.laser;
  d.fixture = problem.fixture;
  d.noise = problem.noise;
  d.records = problem.records;
  d.ground_truth = datasets::GroundTruth{world.delta_rad, world.T_base_fixture};
  datasets::write_dataset(dir, d);
}

}  // namespace

/// Runs `pointcal calibrate` on `dataset` and checks offsets 2..6 against the
/// truth: within 4 sigma (full); the paper method (no sigma, a less
/// efficient estimator on the same records) within 5 of the full model's sigma.
void expect_calibrates(const fs::path& dataset, const fs::path& root, const Eigen::VectorXd& delta_rad) {
  std::vector<double> full_sigma(6, 0.0);
  for (const std::string method : {"full", "paper"}) {
    const fs::path out = root / method;
    const test::CommandOutcome run = test::run_command(
        test::pointcal_binary(), {"calibrate", dataset.string(), "--out", out.string(), "--method", method});
    ASSERT_TRUE(run.exited && run.status == 0) << method << ": " << run.err;
    const datasets::ResultFile result = datasets::read_result_file(out / "result.yaml");
    EXPECT_EQ(result.method, method);
    EXPECT_EQ(result.records_used, 4);
    EXPECT_FALSE(result.identifiable[0]) << "delta_1 is a gauge with the fixture yaw";
    for (int i = 1; i < 6; ++i) {
      if (method == "full") {
        ASSERT_TRUE(result.joint_offsets_sigma_rad[i].has_value()) << "joint " << i + 1;
        full_sigma[static_cast<std::size_t>(i)] = *result.joint_offsets_sigma_rad[i];
        EXPECT_LT(std::abs(result.joint_offsets_rad[i] - delta_rad[i]), 4 * *result.joint_offsets_sigma_rad[i])
            << "joint " << i + 1;
      } else {
        EXPECT_LT(std::abs(result.joint_offsets_rad[i] - delta_rad[i]), 5 * full_sigma[static_cast<std::size_t>(i)])
            << "paper, joint " << i + 1;
      }
    }
  }
}

TEST(TwoPlusTwo, CalibrateSolvesTheOriginalProtocolWithoutAFixtureEstimate) {
  const fs::path root = fs::temp_directory_path() / ("pointcal-2p2-" + std::to_string(::getpid()));
  fs::remove_all(root);
  const test::TrueWorld world = test::two_plus_two_world(4);
  write_two_plus_two(root / "dataset", world, 504);
  expect_calibrates(root / "dataset", root, world.delta_rad);
  fs::remove_all(root);
}

TEST(TwoPlusTwo, TheShippedSampleCalibratesToItsTruth) {
  const fs::path sample = POINTCAL_SOURCE_DIR "/datasets/samples/irb120-2plus2";
  const datasets::Dataset d = datasets::read_dataset(sample);
  ASSERT_TRUE(d.ground_truth.has_value());
  EXPECT_FALSE(d.T_base_fixture_estimate.has_value());
  EXPECT_TRUE(d.frames.empty());
  const fs::path root = fs::temp_directory_path() / ("pointcal-2p2-sample-" + std::to_string(::getpid()));
  fs::remove_all(root);
  expect_calibrates(sample, root, d.ground_truth->joint_offsets_rad);
  fs::remove_all(root);
}

// Writes datasets/samples/irb120-2plus2 (run with --gtest_also_run_disabled_tests).
TEST(TwoPlusTwo, DISABLED_WriteTheSample) {
  write_two_plus_two(POINTCAL_SOURCE_DIR "/datasets/samples/irb120-2plus2", test::two_plus_two_world(7), 507);
}
