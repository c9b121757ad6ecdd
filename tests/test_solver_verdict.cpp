// The verdict (issue 15) against cells the tests build from a truth they
// hold: the chi-square tail against closed forms; clean cells (errors inside
// their declared tolerances) accepted at the documented rate; and each kind
// of cell that is not as the file says either rejected with a diagnosis that
// names the cause, or (a single bad record) the record named and set aside
// and the offsets within 3 sigma of the truth. No accepted result is more
// than 4 sigma from the truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>

#include "aligned_poses.hpp"
#include "solver_problems.hpp"
#include "pointcal/solver/chi_square.hpp"
#include "pointcal/solver/cross_validation.hpp"
#include "pointcal/solver/tool_accuracy.hpp"
#include "pointcal/solver/verdict.hpp"

using namespace pointcal;
using test::TrueWorld;

namespace {

// The job's model: every deviation with a tolerance estimated with it as prior.
solver::SolverOptions job_options() {
  solver::SolverOptions o;
  o.free_psd_geometry = true;
  o.free_laser_mount = true;
  return o;
}

const test::GeneratorNoise kNoise{1e-5, 0.002, 0.0};

std::vector<test::PoseSpec> protocol(const TrueWorld& world, unsigned seed) {
  return test::random_pose_specs(world.fixture, {6, 6, 24}, seed);
}

// A fixture estimate as the camera gives one: a few mm and mrad off the truth.
Eigen::Isometry3d vision_estimate(const Eigen::Isometry3d& T) {
  Eigen::Isometry3d out = T;
  out.translation() += Eigen::Vector3d(1.5, -1.0, 0.8);
  out.linear() = Eigen::AngleAxisd(0.008, Eigen::Vector3d(0.3, -0.5, 1).normalized()).toRotationMatrix() * T.linear();
  return out;
}

solver::CalibrationProblem problem_of(const TrueWorld& world, std::vector<records::Record> records,
                                      const kinematics::Fixture& drawing = test::dual_psd_fixture(),
                                      const kinematics::LaserBeam& laser = test::default_laser()) {
  solver::CalibrationProblem p = test::nominal_problem(world, std::move(records), kNoise);
  p.fixture = drawing;
  p.laser = laser;
  p.T_base_fixture_guess = vision_estimate(world.T_base_fixture);
  return p;
}

// The calibrate job's held-out step: 5 interleaved folds over the records
// used, each fold solved as the job solves it, the held-out test applied to
// the verdict.
solver::CrossValidation held_out(const solver::CalibrationProblem& p, solver::CheckedCalibration& c) {
  solver::SolverOptions fold_options = job_options();
  fold_options.analyse = true;
  const solver::CrossValidation cv = solver::cross_validate(solver::without_records(p, c.verdict.outliers), fold_options,
                                                            5, c.result.residual_rms_mm);
  solver::judge_held_out(cv, {}, c.verdict);
  return cv;
}

// The verdict as the calibrate job gives it: in sample, then (with 20 records
// or more, as the job's 5 folds need) the held-out test.
solver::CheckedCalibration solve(const TrueWorld& world, std::vector<records::Record> records,
                                 const kinematics::Fixture& drawing = test::dual_psd_fixture(),
                                 const kinematics::LaserBeam& laser = test::default_laser(), bool with_held_out = true) {
  const solver::CalibrationProblem p = problem_of(world, std::move(records), drawing, laser);
  solver::CheckedCalibration c = solver::calibrate_with_verdict(p, job_options());
  if (with_held_out && p.records.size() - c.verdict.outliers.size() >= 20) held_out(p, c);
  return c;
}


std::string all_text(const solver::Verdict& v) {
  std::string s = v.rejection;
  for (const auto& d : v.diagnosis) s += "\n" + d;
  for (const auto& o : v.outliers) s += "\nrecord " + std::to_string(o.record_id) + ": " + o.reason;
  for (const auto& h : v.hypotheses)
    s += "\ntried " + h.cause + ": chi2/dof " + std::to_string(h.reduced_chi2) + (h.explains ? " explains" : "");
  for (const auto& n : v.notes) s += "\n" + n;
  return s;
}

// Every identifiable offset within `k` sigma of the truth (joints 2..N-1).
void expect_within(const solver::CalibrationResult& r, const TrueWorld& world, double k) {
  for (int i = 0; i < world.robot.joint_count(); ++i) {
    if (!r.identifiable[i] || !r.offsets_sigma_rad[i]) continue;
    const double z = (r.offsets_rad[i] - world.delta_rad[i]) / *r.offsets_sigma_rad[i];
    EXPECT_LT(std::abs(z), k) << "delta_" << i + 1 << ": " << z << " sigma from the truth";
  }
}

// "Never worse than before": an accepted result puts the tool point no
// farther from the true robot's than the uncalibrated model does (mean, 95th
// percentile and maximum over the workspace sample; as calibrated and after
// re-registering the base frame), and no offset more than 4 sigma from the
// truth. Returns whether it is worse; with `strict` that fails the test,
// without it (the clean cells, where it happens: see there) the result's own
// sigma must own up to it: the error with the unidentified offsets taken from
// the truth within 3 times the predicted tool-point sigma. With
// POINTCAL_PRINT_VERDICTS set, each verdict is printed (for the docs' table).
bool expect_honest(const solver::CheckedCalibration& c, const TrueWorld& world, bool strict = true) {
  const bool print = std::getenv("POINTCAL_PRINT_VERDICTS") != nullptr;
  if (print) std::printf("%s: %s\n", c.verdict.accepted ? "accepted" : "rejected", all_text(c.verdict).c_str());
  if (!c.verdict.accepted) return false;
  expect_within(c.result, world, 4.0);
  const solver::ToolAccuracy a = solver::tool_accuracy(world.robot, c.result, world.delta_rad);
  EXPECT_TRUE(a.uncalibrated && a.calibrated && a.registered && a.identified);
  if (!(a.uncalibrated && a.calibrated && a.registered && a.identified)) return false;
  std::string worse;
  for (const auto& [which, d] : {std::pair{"calibrated", *a.calibrated}, std::pair{"registered", *a.registered}}) {
    if (d.mean_mm > a.uncalibrated->mean_mm) worse += std::string(" ") + which + " mean";
    if (d.p95_mm > a.uncalibrated->p95_mm) worse += std::string(" ") + which + " p95";
    if (d.max_mm > a.uncalibrated->max_mm) worse += std::string(" ") + which + " max";
  }
  char figures[256];
  std::snprintf(figures, sizeof figures,
                "tool point (mean / p95 / max, mm): uncalibrated %.3g / %.3g / %.3g, calibrated %.3g / %.3g / %.3g, "
                "registered %.3g / %.3g / %.3g, predicted sigma %.3g",
                a.uncalibrated->mean_mm, a.uncalibrated->p95_mm, a.uncalibrated->max_mm, a.calibrated->mean_mm,
                a.calibrated->p95_mm, a.calibrated->max_mm, a.registered->mean_mm, a.registered->p95_mm,
                a.registered->max_mm, a.predicted_sigma.mean_mm);
  if (print) std::printf("%s%s\n", figures, worse.empty() ? "" : ("; WORSE than uncalibrated:" + worse).c_str());
  if (strict) EXPECT_TRUE(worse.empty()) << "worse than uncalibrated:" << worse << "; " << figures;
  if (!worse.empty()) EXPECT_LE(a.identified->mean_mm, 3 * a.predicted_sigma.mean_mm) << figures;
  return !worse.empty();
}

Eigen::Isometry3d psd_error(double mm, double rad) {
  Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
  D.translation() = Eigen::Vector3d(mm, 0.3 * mm, 0);
  D.linear() = Eigen::AngleAxisd(rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return D;
}

}  // namespace

TEST(ChiSquare, UpperTailMatchesClosedForms) {
  for (double x : {0.01, 0.5, 1.0, 3.0, 10.0, 40.0, 200.0}) {
    EXPECT_NEAR(solver::chi_square_upper_tail(x, 2), std::exp(-x / 2), 1e-13 * std::max(1.0, std::exp(-x / 2)) + 1e-300);
    EXPECT_NEAR(solver::chi_square_upper_tail(x, 1) / std::erfc(std::sqrt(x / 2)), 1.0, 1e-10) << x;
    EXPECT_NEAR(solver::chi_square_upper_tail(x, 4) / (std::exp(-x / 2) * (1 + x / 2)), 1.0, 1e-10) << x;
  }
  // Large dof: the mean has a tail near one half, +5 sd about 3e-7 (normal limit, skewed).
  EXPECT_NEAR(solver::chi_square_upper_tail(1000, 1000), 0.494, 0.002);
  EXPECT_GT(solver::chi_square_upper_tail(1000 + 5 * std::sqrt(2000.0), 1000), 2e-7);
  EXPECT_LT(solver::chi_square_upper_tail(1000 + 5 * std::sqrt(2000.0), 1000), 3e-6);
  EXPECT_THROW(solver::chi_square_upper_tail(-1, 3), std::invalid_argument);
  EXPECT_THROW(solver::chi_square_upper_tail(1, 0), std::invalid_argument);
}

namespace {

// A clean cell of `seed`: the default world with its fixture and laser mount
// off their drawings by errors drawn inside the declared tolerances.
TrueWorld clean_cell_world(unsigned seed) {
  TrueWorld world = test::default_world(seed);
  world.fixture = test::perturbed_fixture(world.fixture, 1000 + seed);
  std::mt19937 rng(seed);
  std::normal_distribution<double> unit(0, 1);
  world.laser.origin_flange_mm += 0.5 * Eigen::Vector3d(unit(rng), unit(rng), 0);
  world.laser.direction_flange = (world.laser.direction_flange + 0.005 * Eigen::Vector3d(unit(rng), unit(rng), 0)).normalized();
  return world;
}

}  // namespace

// 200 cells with PSD and laser errors drawn inside their declared tolerances:
// the family-wise levels (fit 1e-4, records 1e-3) allow about 0.1 % of
// rejections; 2 of 200 would already be far out.
TEST(SolverVerdict, CleanCellsInsideTheirTolerancesAreAccepted) {
  int rejected = 0, with_outliers = 0, worse = 0;
  for (unsigned seed = 1; seed <= 200; ++seed) {
    const TrueWorld world = clean_cell_world(seed);
    const auto specs = test::random_pose_specs(world.fixture, {4, 4, 16}, seed);
    const auto c = solve(world, test::aligned_records(world, specs, kNoise, seed), test::dual_psd_fixture(),
                         test::default_laser(), false);
    if (!c.verdict.accepted) ++rejected;
    if (!c.verdict.outliers.empty()) ++with_outliers;
    if (!c.verdict.accepted) std::printf("seed %u rejected: %s\n", seed, all_text(c.verdict).c_str());
    if (expect_honest(c, world, false)) ++worse;
  }
  EXPECT_LE(rejected, 1);
  EXPECT_LE(with_outliers, 2);
  // Not always better than no calibration: with 24 poses and the PSDs and the
  // laser freed within their tolerances, delta_2 and delta_3 come out with a
  // sigma of 0.1-0.4 mrad, as large as the offsets drawn (up to 2 mrad), and an
  // honest 2-sigma miss can put the tool point farther off than no correction
  // (5 of the 200 cells as calibrated, 1 of them after re-registration, in
  // p95 / max only). The verdict does not test for it; the sigma says it (see
  // expect_honest). This guards the count.
  if (std::getenv("POINTCAL_PRINT_VERDICTS")) std::printf("clean cells worse than uncalibrated: %d of 200\n", worse);
  EXPECT_LE(worse, 5);
}

TEST(SolverVerdict, PsdOffItsDrawingWithNoToleranceIsRejectedAndNamed) {
  TrueWorld world = test::default_world(21);
  world.fixture.psds[0].T_fixture_psd = world.fixture.psds[0].T_fixture_psd * psd_error(0.35, 0.0105);
  kinematics::Fixture drawing = test::dual_psd_fixture();
  for (auto& psd : drawing.psds) psd.tolerance.reset();  // "no tolerance declared"
  const auto c = solve(world, test::aligned_records(world, protocol(world, 21), kNoise, 21), drawing);
  expect_honest(c, world);
  EXPECT_FALSE(c.verdict.accepted);
  ASSERT_FALSE(c.verdict.diagnosis.empty());
  EXPECT_NE(c.verdict.diagnosis.front().find("PSD1 is not as drawn"), std::string::npos) << all_text(c.verdict);
  EXPECT_NE(c.verdict.diagnosis.front().find("no tolerance"), std::string::npos) << all_text(c.verdict);
}

TEST(SolverVerdict, PsdOffBeyondItsToleranceIsRejectedAndNamed) {
  TrueWorld world = test::default_world(22);
  world.fixture.psds[1].T_fixture_psd = world.fixture.psds[1].T_fixture_psd * psd_error(0.8, 0.03);
  const auto c = solve(world, test::aligned_records(world, protocol(world, 22), kNoise, 22));
  expect_honest(c, world);
  EXPECT_FALSE(c.verdict.accepted) << "accepted with a PSD 8 tolerances off: " << all_text(c.verdict);
  ASSERT_FALSE(c.verdict.diagnosis.empty());
  // A shift of PSD2 along the fixture is nearly one of PSD1 the other way (with the fixture pose):
  // PSD2 must be among the explanations, first or "also consistent".
  EXPECT_NE(all_text(c.verdict).find("PSD2 is not as drawn"), std::string::npos) << all_text(c.verdict);
}

TEST(SolverVerdict, LaserMountOffBeyondItsToleranceIsRejectedAndNamed) {
  TrueWorld world = test::default_world(23);
  world.laser.origin_flange_mm += Eigen::Vector3d(2.0, -1.5, 0);  // 5 tolerances of 0.5 mm
  world.laser.direction_flange = Eigen::Vector3d(0.02, 0.015, 1).normalized();  // 5 of 5 mrad
  const auto c = solve(world, test::aligned_records(world, protocol(world, 23), kNoise, 23));
  expect_honest(c, world);
  EXPECT_FALSE(c.verdict.accepted);
  ASSERT_FALSE(c.verdict.diagnosis.empty());
  EXPECT_NE(c.verdict.diagnosis.front().find("laser mount"), std::string::npos) << all_text(c.verdict);
}

TEST(SolverVerdict, LinkLengthErrorsAreRejectedAsTheArmsGeometry) {
  TrueWorld world = test::default_world(24);
  const kinematics::RobotModel nominal = world.robot;
  world.robot.joints[1].a_mm += 1.0;  // the true arm; the file keeps the nominal one
  world.robot.joints[3].d_mm -= 0.8;
  auto records = test::aligned_records(world, protocol(world, 24), kNoise, 24);
  TrueWorld told = world;
  told.robot = nominal;
  const auto c = solve(told, records);
  expect_honest(c, world);
  EXPECT_FALSE(c.verdict.accepted);
  EXPECT_NE(all_text(c.verdict).find("geometry"), std::string::npos) << all_text(c.verdict);
}

TEST(SolverVerdict, AJointReadingGlitchIsSetAsideAndNamed) {
  const TrueWorld world = test::default_world(25);
  auto records = test::aligned_records(world, protocol(world, 25), kNoise, 25);
  records[17].joints[2] += 4e-3;
  const auto c = solve(world, records);
  expect_honest(c, world);
  ASSERT_TRUE(c.verdict.accepted) << all_text(c.verdict);
  ASSERT_EQ(c.verdict.outliers.size(), 1u) << all_text(c.verdict);
  EXPECT_EQ(c.verdict.outliers[0].record_id, 17);
  expect_within(c.result, world, 3.0);
}

TEST(SolverVerdict, ARecordUnderTheWrongTargetIsSetAsideAndTheRightOneNamed) {
  const TrueWorld world = test::default_world(26);
  auto records = test::aligned_records(world, protocol(world, 26), kNoise, 26);
  ASSERT_EQ(records[2].target, "A");
  records[2].target = "B";
  const auto c = solve(world, records);
  expect_honest(c, world);
  ASSERT_TRUE(c.verdict.accepted) << all_text(c.verdict);
  ASSERT_EQ(c.verdict.outliers.size(), 1u) << all_text(c.verdict);
  EXPECT_EQ(c.verdict.outliers[0].record_id, 2);
  EXPECT_NE(c.verdict.outliers[0].reason.find("fits target A"), std::string::npos) << all_text(c.verdict);
  expect_within(c.result, world, 3.0);
}

TEST(SolverVerdict, SwappedPsdReadingsAreSetAsideAndNamed) {
  const TrueWorld world = test::default_world(27);
  // Landings scattered about the aligned pose (as the fine servo's 50 um stop
  // leaves them), so that the two readings of a record differ.
  test::GeneratorNoise landed = kNoise;
  landed.landing_rad = 1e-4;
  auto records = test::aligned_records(world, protocol(world, 27), landed, 27);
  auto& psd = records[8].psd;  // a B record: both PSDs lit
  ASSERT_EQ(psd.size(), 2u);
  ASSERT_GT((Eigen::Vector2d(psd["PSD1"].x_mm, psd["PSD1"].y_mm) - Eigen::Vector2d(psd["PSD2"].x_mm, psd["PSD2"].y_mm)).norm(), 0.02);
  std::swap(psd["PSD1"], psd["PSD2"]);
  const auto c = solve(world, records);
  expect_honest(c, world);
  ASSERT_TRUE(c.verdict.accepted) << all_text(c.verdict);
  ASSERT_EQ(c.verdict.outliers.size(), 1u) << all_text(c.verdict);
  EXPECT_EQ(c.verdict.outliers[0].record_id, 8);
  EXPECT_NE(c.verdict.outliers[0].reason.find("swapped"), std::string::npos) << all_text(c.verdict);
  expect_within(c.result, world, 3.0);
}

TEST(SolverVerdict, AFixtureKnockedMidSessionIsRejectedWithTheStep) {
  const TrueWorld world = test::default_world(28);
  const auto specs = protocol(world, 28);
  const std::size_t half = specs.size() / 2;
  auto before = test::aligned_records(world, {specs.begin(), specs.begin() + half}, kNoise, 28);
  TrueWorld knocked = world;
  knocked.T_base_fixture.translation() += Eigen::Vector3d(0.3, -0.25, 0.1);
  auto after = test::aligned_records(knocked, {specs.begin() + half, specs.end()}, kNoise, 29);
  for (auto& r : after) {
    r.id += static_cast<int>(half);
    before.push_back(r);
  }
  const auto c = solve(world, before);
  expect_honest(c, world);
  EXPECT_FALSE(c.verdict.accepted);
  ASSERT_FALSE(c.verdict.diagnosis.empty());
  const std::string expected = "between record " + std::to_string(half - 1) + " and record " + std::to_string(half);
  EXPECT_NE(c.verdict.diagnosis.front().find(expected), std::string::npos) << all_text(c.verdict);
}

// The held-out test against closed forms: the statistic is the sum of the
// records' whitened chi-squares against chi-square(their coordinates); an
// implausible one rejects an accepted verdict with the sentence, and leaves a
// rejected one as it was.
TEST(SolverVerdict, TheHeldOutTestMatchesItsClosedFormAndRejects) {
  solver::CrossValidation cv;
  cv.folds = 5;
  cv.held_out_chi2 = 10.0;
  cv.held_out_coordinates = 4;
  cv.fold_inflation = {1.2, 1.4};
  const solver::HeldOutTest t = solver::held_out_test(cv);
  EXPECT_EQ(t.dof, 4);
  EXPECT_NEAR(t.p_value, std::exp(-5.0) * (1 + 5.0), 1e-12);
  EXPECT_NEAR(t.ratio, std::sqrt(2.5), 1e-12);
  EXPECT_NEAR(t.mean_inflation, 1.3, 1e-12);

  solver::Verdict plausible;
  plausible.accepted = true;
  solver::judge_held_out(cv, {}, plausible);  // p = 0.04: above 1e-4
  EXPECT_TRUE(plausible.accepted);
  ASSERT_TRUE(plausible.held_out_p_value.has_value());
  EXPECT_NEAR(*plausible.held_out_p_value, t.p_value, 1e-15);

  cv.held_out_chi2 = 40.0;  // p = exp(-20) (1 + 20) = 4.3e-8
  solver::Verdict overfit;
  overfit.accepted = true;
  solver::judge_held_out(cv, {}, overfit);
  EXPECT_FALSE(overfit.accepted);
  EXPECT_NE(overfit.rejection.find("records held out of the fit are predicted 3.16 times worse than the noise model"),
            std::string::npos) << overfit.rejection;
  EXPECT_NE(overfit.rejection.find("overfits"), std::string::npos);
  EXPECT_FALSE(overfit.diagnosis.empty());

  solver::Verdict already;
  already.accepted = false;
  already.rejection = "the fit does not agree";
  solver::judge_held_out(cv, {}, already);
  EXPECT_EQ(already.rejection, "the fit does not agree");

  solver::CrossValidation none;
  none.folds = 5;
  solver::Verdict untested;
  untested.accepted = true;
  solver::judge_held_out(none, {}, untested);
  EXPECT_TRUE(untested.accepted);
  EXPECT_FALSE(untested.held_out_p_value.has_value());
}

// Clean cells (errors inside their tolerances, 4 + 4 + 16 P poses as the
// in-sample test): the held-out residuals, whitened by the noise model and the
// fold fits' parameter covariance, are about chi-square distributed: their
// mean chi^2/dof near 1 and few below 1 %; none rejected at 1e-4. (200 trials:
// 0 rejected, 8 below 1 % where 2 are expected: the folds' statistics are
// correlated through their shared records, so the tail is somewhat heavier
// than chi-square's.) POINTCAL_HELD_OUT_TRIALS sets the
// count (default 24: 5 solves each, ~5 s).
TEST(SolverVerdict, CleanCellsPredictTheirHeldOutRecordsWithinTheNoise) {
  const char* env = std::getenv("POINTCAL_HELD_OUT_TRIALS");
  const unsigned trials = env ? static_cast<unsigned>(std::atoi(env)) : 24u;
  int rejected = 0, below_1_percent = 0, in_sample_rejected = 0;
  double sum_reduced = 0, sum_inflation = 0;
  for (unsigned seed = 1; seed <= trials; ++seed) {
    const TrueWorld world = clean_cell_world(seed);
    const auto specs = test::random_pose_specs(world.fixture, {4, 4, 16}, seed);
    const solver::CalibrationProblem p = problem_of(world, test::aligned_records(world, specs, kNoise, seed));
    solver::CheckedCalibration c = solver::calibrate_with_verdict(p, job_options());
    if (!c.verdict.accepted) {
      ++in_sample_rejected;
      continue;
    }
    const solver::CrossValidation cv = held_out(p, c);
    const solver::HeldOutTest t = solver::held_out_test(cv);
    ASSERT_GT(t.dof, 0);
    sum_reduced += t.chi2 / t.dof;
    sum_inflation += t.mean_inflation;
    if (t.p_value < 0.01) ++below_1_percent;
    if (!c.verdict.accepted) {
      ++rejected;
      std::printf("seed %u rejected held out: %s\n", seed, all_text(c.verdict).c_str());
    }
  }
  const int tested = static_cast<int>(trials) - in_sample_rejected;
  ASSERT_GT(tested, 0);
  if (std::getenv("POINTCAL_PRINT_VERDICTS"))
    std::printf("held out, clean cells: %d trials, %d rejected in sample, %d of %d rejected held out (1e-4), %d below "
                "p = 0.01, mean held-out chi^2/dof %.3f, mean inflation %.3f\n",
                trials, in_sample_rejected, rejected, tested, below_1_percent, sum_reduced / tested,
                sum_inflation / tested);
  EXPECT_EQ(rejected, 0);
  EXPECT_LE(below_1_percent, std::max(3, tested / 10));  // 1 % nominal; the tail is heavier (above)
  EXPECT_GT(sum_reduced / tested, 0.8);
  EXPECT_LT(sum_reduced / tested, 1.25);
}

// A cell whose in-sample fit is plausible but whose held-out records are not:
// the arm's link lengths 0.1 mm off (a2 +0.1, d4 -0.08), few poses (4 + 4 +
// 12 P) and wide PSD and laser tolerances (2 mm / 50 mrad) whose deviations
// absorb part of the geometry error in the fit: the fit passes its chi-square
// (p = 0.011), the records it did not see miss by 1.45 times the noise (p =
// 2.3e-6). Without the held-out test this calibration would be accepted. (Of
// seeds 31-40 at 0.1 mm, three are like this; the others pass both tests,
// the held-out p-value 2-100 times below the in-sample one.)
TEST(SolverVerdict, AFitThatOnlyAgreesWithTheRecordsItSawIsRejectedHeldOut) {
  TrueWorld world = test::default_world(34);
  const kinematics::RobotModel nominal = world.robot;
  world.robot.joints[1].a_mm += 0.1;
  world.robot.joints[3].d_mm -= 0.08;
  kinematics::Fixture drawing = test::dual_psd_fixture();
  for (auto& psd : drawing.psds) psd.tolerance = kinematics::MountTolerance{2.0, 0.05};
  kinematics::LaserBeam laser = test::default_laser();
  laser.tolerance = kinematics::MountTolerance{2.0, 0.05};
  const auto records = test::aligned_records(world, test::random_pose_specs(world.fixture, {4, 4, 12}, 34), kNoise, 34);
  TrueWorld told = world;
  told.robot = nominal;
  const solver::CalibrationProblem p = problem_of(told, records, drawing, laser);
  solver::CheckedCalibration c = solver::calibrate_with_verdict(p, job_options());
  ASSERT_TRUE(c.verdict.accepted) << "the in-sample verdict should pass this cell: " << all_text(c.verdict);
  EXPECT_GE(c.verdict.p_value, 1e-4);
  held_out(p, c);
  if (std::getenv("POINTCAL_PRINT_VERDICTS"))
    std::printf("%s: %s\n", c.verdict.accepted ? "accepted" : "rejected", all_text(c.verdict).c_str());
  EXPECT_FALSE(c.verdict.accepted) << all_text(c.verdict);
  EXPECT_NE(c.verdict.rejection.find("records held out of the fit are predicted"), std::string::npos)
      << c.verdict.rejection;
  ASSERT_TRUE(c.verdict.held_out_p_value.has_value());
  EXPECT_LT(*c.verdict.held_out_p_value, 1e-4);
}

