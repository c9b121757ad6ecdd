// PSD readings that are means of several reads (PsdReading::reads, the
// dataset's optional `reads` key): the solver weights a mean of N reads by
// sigma / sqrt(N). Checked against a second construction (N copies of the
// record, each a single read: the same information exactly when the joint
// readings are noiseless), against the generator's truth (chi^2 / dof near 1
// only when the reads are declared), and through the dataset file.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/solver/calibration.hpp"

using namespace pointcal;

namespace {

solver::CalibrationProblem problem_of(const test::TrueWorld& world, std::vector<records::Record> records,
                                      const test::GeneratorNoise& noise) {
  solver::CalibrationProblem problem = test::nominal_problem(world, std::move(records), noise);
  problem.T_base_fixture_guess = world.T_base_fixture;
  return problem;
}

void set_reads(std::vector<records::Record>& records, int reads) {
  for (auto& r : records)
    for (auto& [id, reading] : r.psd) reading.reads = reads;
}

TEST(AveragedReads, MeanOfNReadsWeighsAsNCopiesOfTheRecord) {
  const unsigned seed = 7;
  const test::TrueWorld world = test::default_world(seed);
  test::GeneratorNoise noise;
  noise.joint_rad = 0.0;  // N copies of a record carry the same information as N reads only without joint noise
  const auto specs = test::random_pose_specs(world.fixture, {6, 6, 5}, seed);
  std::vector<records::Record> records = test::aligned_records(world, specs, noise, seed + 1000);
  constexpr int kReads = 4;

  std::vector<records::Record> averaged = records;
  set_reads(averaged, kReads);
  std::vector<records::Record> copies;
  for (const auto& r : records)
    for (int c = 0; c < kReads; ++c) {
      copies.push_back(r);
      copies.back().id = static_cast<int>(copies.size());
    }

  const solver::SolverOptions options;
  const solver::CalibrationResult a = solver::calibrate(problem_of(world, averaged, noise), options);
  const solver::CalibrationResult b = solver::calibrate(problem_of(world, copies, noise), options);
  const solver::CalibrationResult single = solver::calibrate(problem_of(world, records, noise), options);
  ASSERT_TRUE(a.converged) << a.status;
  ASSERT_TRUE(b.converged) << b.status;
  ASSERT_TRUE(single.converged) << single.status;
  int compared = 0;
  for (int i = 0; i < world.robot.joint_count(); ++i) {
    ASSERT_EQ(a.offsets_sigma_rad[i].has_value(), b.offsets_sigma_rad[i].has_value()) << "delta_" << i + 1;
    if (!a.offsets_sigma_rad[i]) continue;
    ++compared;
    EXPECT_NEAR(a.offsets_rad[i], b.offsets_rad[i], 1e-9) << "delta_" << i + 1;
    EXPECT_NEAR(*a.offsets_sigma_rad[i] / *b.offsets_sigma_rad[i], 1.0, 1e-6) << "delta_" << i + 1;
    // and half the single-read sigma (no priors on the offsets; the fixture
    // drawing is taken as exact in the default options)
    EXPECT_NEAR(*a.offsets_sigma_rad[i] / *single.offsets_sigma_rad[i], 1.0 / std::sqrt(double(kReads)), 1e-6)
        << "delta_" << i + 1;
  }
  EXPECT_GE(compared, 4);
  EXPECT_NEAR(a.chi2, b.chi2, 1e-6 * b.chi2);
}

TEST(AveragedReads, ChiSquareFitsTheNoiseOnlyWhenTheReadsAreDeclared) {
  constexpr int kReads = 16;
  double chi2_declared = 0, chi2_undeclared = 0;
  const int trials = 6;
  for (int t = 0; t < trials; ++t) {
    const unsigned seed = 300 + static_cast<unsigned>(t);
    const test::TrueWorld world = test::default_world(seed);
    // What the session records: the mean of 16 reads of sigma 2 um (0.5 um),
    // joint readings nearly exact so that the PSD part is what chi^2 sees.
    test::GeneratorNoise generated;
    generated.joint_rad = 1e-7;
    generated.psd_mm = 0.002 / std::sqrt(double(kReads));
    test::GeneratorNoise stated = generated;
    stated.psd_mm = 0.002;  // noise.psd_mm is the single read's
    const auto specs = test::random_pose_specs(world.fixture, {8, 8, 6}, seed);
    std::vector<records::Record> records = test::aligned_records(world, specs, generated, seed + 1000);
    const solver::CalibrationResult undeclared = solver::calibrate(problem_of(world, records, stated), {});
    set_reads(records, kReads);
    const solver::CalibrationResult declared = solver::calibrate(problem_of(world, records, stated), {});
    ASSERT_TRUE(declared.converged && undeclared.converged);
    chi2_declared += declared.reduced_chi2 / trials;
    chi2_undeclared += undeclared.reduced_chi2 / trials;
  }
  std::cout << "chi^2/dof over " << trials << " trials: reads declared " << chi2_declared << ", undeclared "
            << chi2_undeclared << "\n";
  // E[chi^2 / dof] = 1 with the right model; the standard error of the mean
  // of 6 trials with about 60 degrees of freedom each is about 0.08.
  EXPECT_GT(chi2_declared, 0.7);
  EXPECT_LT(chi2_declared, 1.3);
  EXPECT_LT(chi2_undeclared, 0.2) << "the single-read sigma overstates a mean of 16 reads 4x";
}

TEST(AveragedReads, ReadsRoundTripThroughTheDatasetAndBadCountsAreNamed) {
  namespace fs = std::filesystem;
  datasets::Dataset d = datasets::read_dataset(POINTCAL_SOURCE_DIR "/datasets/samples/irb120-dual-psd");
  ASSERT_GE(d.records.size(), 2u);
  ASSERT_FALSE(d.records[0].psd.empty());
  for (const auto& [id, reading] : d.records[1].psd) EXPECT_EQ(reading.reads, 1) << "absent key: a single read";
  const std::string psd_id = d.records[0].psd.begin()->first;
  d.records[0].psd.begin()->second.reads = 12;
  const fs::path dir = fs::temp_directory_path() / ("pointcal-reads-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  datasets::write_dataset(dir, d);
  const datasets::Dataset back = datasets::read_dataset(dir);
  EXPECT_EQ(back.records[0].psd.at(psd_id).reads, 12);
  for (const auto& [id, reading] : back.records[1].psd) EXPECT_EQ(reading.reads, 1);
  std::ifstream in(dir / "dataset.yaml");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(text.find("reads:"), text.rfind("reads:")) << "only the reading with more than one read writes the key";

  d.records[0].psd.begin()->second.reads = 0;
  try {
    datasets::write_dataset(dir / "bad", d);
    ADD_FAILURE() << "a reading of 0 reads was written";
  } catch (const datasets::FileError& e) {
    EXPECT_EQ(e.key_path(), "records[0] (id " + std::to_string(d.records[0].id) + ").psd." + psd_id + ".reads");
  }
  fs::remove_all(dir);

  const test::TrueWorld world = test::default_world(3);
  std::vector<records::Record> records =
      test::aligned_records(world, test::random_pose_specs(world.fixture, {4, 4, 4}, 3), {}, 4);
  records[2].psd.begin()->second.reads = -3;
  try {
    solver::calibrate(problem_of(world, records, {}), {});
    ADD_FAILURE() << "a reading of -3 reads was solved";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("record " + std::to_string(records[2].id)), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("-3 reads"), std::string::npos) << e.what();
  }
}

}  // namespace
