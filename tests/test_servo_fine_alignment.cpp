// The fine controller against closed forms: a linear plant, Broyden's secant
// condition, step saturation and limits; the chain model's Jacobian against
// Jet auto-diff through the same optics; the closed loop against a "true"
// world that differs from the model.
#include <gtest/gtest.h>

#include <ceres/jet.h>

#include <cmath>
#include <limits>
#include <random>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/servo/coarse_alignment.hpp"
#include "pointcal/servo/fine_alignment.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "cell_builder.hpp"

namespace {

using namespace pointcal;
using Limits = std::vector<std::pair<double, double>>;

/// readings = A (q - q_star), Jacobian J (possibly wrong).
struct LinearModel final : servo::ReadingModel {
  Eigen::MatrixXd A, J;
  Eigen::VectorXd q_star;
  int rows() const override { return static_cast<int>(A.rows()); }
  std::optional<Eigen::VectorXd> predict(const Eigen::VectorXd& q) const override { return A * (q - q_star); }
  std::optional<Eigen::MatrixXd> jacobian(const Eigen::VectorXd&) const override { return J; }
};

std::shared_ptr<LinearModel> linear_model(int rows, unsigned seed, double jacobian_error) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  auto m = std::make_shared<LinearModel>();
  m->A = Eigen::MatrixXd::NullaryExpr(rows, 6, [&] { return 300 * n(rng); });
  m->J = m->A + jacobian_error * Eigen::MatrixXd::NullaryExpr(rows, 6, [&] { return 300 * n(rng); });
  m->q_star = Eigen::VectorXd::NullaryExpr(6, [&] { return 0.1 * n(rng); });
  return m;
}

std::vector<std::optional<Eigen::Vector2d>> as_readings(const Eigen::VectorXd& e) {
  std::vector<std::optional<Eigen::Vector2d>> r;
  for (Eigen::Index k = 0; k < e.size() / 2; ++k) r.push_back(Eigen::Vector2d(e.segment<2>(2 * k)));
  return r;
}

Limits wide_limits() { return Limits(6, {-3.0, 3.0}); }

servo::FineAlignmentOptions exact_options() {
  servo::FineAlignmentOptions o;
  o.adaptive = false;
  o.gain = 1.0;
  o.damping = 0.0;
  o.max_joint_step_rad = 10.0;
  o.max_reading_step_mm = std::numeric_limits<double>::infinity();
  o.stable_readings = 2;
  return o;
}

TEST(ServoFineAlignment, LinearPlantConvergesInOneStepWithUnitGain) {
  for (int rows : {2, 4}) {
    auto plant = linear_model(rows, 7 + rows, 0.0);
    servo::FineAlignment fine(plant, wide_limits(), exact_options());
    const Eigen::VectorXd q0 = plant->q_star + Eigen::VectorXd::Constant(6, 0.002);
    const Eigen::VectorXd e0 = *plant->predict(q0);
    ASSERT_EQ(fine.update(q0, as_readings(e0)), servo::FineStatus::stepping);
    // The minimum-norm solution in closed form: dq = -A^T (A A^T)^-1 e.
    const Eigen::VectorXd expected = -plant->A.transpose() * (plant->A * plant->A.transpose()).ldlt().solve(e0);
    EXPECT_LT((fine.last_step() - expected).norm(), 1e-12 * (1 + expected.norm()));
    EXPECT_EQ(fine.rank(), rows);
    EXPECT_EQ(fine.singular_values().size(), rows);
    const Eigen::VectorXd e1 = *plant->predict(fine.next_joints());
    EXPECT_LT(e1.cwiseAbs().maxCoeff(), 1e-9);
    // Two readings within tolerance: settled, then converged; no more steps.
    EXPECT_EQ(fine.update(fine.next_joints(), as_readings(e1)), servo::FineStatus::settling);
    EXPECT_EQ(fine.update(fine.next_joints(), as_readings(e1)), servo::FineStatus::converged);
  }
}

// With a noise model, two observations of one commanded point (the step
// between them predicted exactly: a linear plant, no model error) weigh
// equally: the aim is the mean of the prediction and the new reading, and
// its covariance half the observation's, R = sigma_q^2 J J^T + sigma_r^2 I.
TEST(ServoFineAlignment, LandingFilterAveragesObservationsInClosedForm) {
  auto plant = linear_model(4, 11, 0.0);
  auto options = exact_options();
  options.stable_readings = 1;
  options.joint_noise_rad = 1e-5;
  options.reading_noise_mm = 0.001;
  options.motion_model_error = 0.0;
  options.broyden = false;
  options.tolerance_mm = 0.001;  // the filter, not the stop rule: every observation here is outside it
  servo::FineAlignment fine(plant, wide_limits(), options);
  const Eigen::VectorXd q0 = plant->q_star + Eigen::VectorXd::Constant(6, 1e-4);
  const Eigen::VectorXd scatter0 = (Eigen::VectorXd(4) << 0.012, -0.008, 0.02, 0.011).finished();
  const Eigen::VectorXd e0 = *plant->predict(q0) + scatter0;
  ASSERT_EQ(fine.update(q0, as_readings(e0)), servo::FineStatus::stepping);
  const Eigen::MatrixXd R = 1e-10 * plant->J * plant->J.transpose() + 1e-6 * Eigen::MatrixXd::Identity(4, 4);
  EXPECT_LT((fine.aim_error() - e0).norm(), 1e-15);
  EXPECT_LT((fine.aim_covariance() - R).norm(), 1e-15);
  const Eigen::VectorXd q1 = fine.next_joints();
  const Eigen::VectorXd scatter1 = (Eigen::VectorXd(4) << -0.009, 0.015, 0.013, -0.007).finished();
  const Eigen::VectorXd e1 = *plant->predict(q1) + scatter1;
  ASSERT_EQ(fine.update(q1, as_readings(e1)), servo::FineStatus::stepping);
  const Eigen::VectorXd predicted = e0 + plant->J * (q1 - q0);
  EXPECT_LT((fine.aim_error() - 0.5 * (predicted + e1)).norm(), 1e-12);
  EXPECT_LT((fine.aim_covariance() - 0.5 * R).norm(), 1e-12);
  // The plant's true error at q1 is zero (the first step took out e0, scatter
  // included, exactly): the aim is the mean of the two scatters ...
  EXPECT_LT((fine.aim_error() - 0.5 * (scatter1 - scatter0)).norm(), 1e-12);
  // ... and the step corrects the aim, not the last reading.
  const Eigen::VectorXd expected = -plant->J.transpose() * (plant->J * plant->J.transpose()).ldlt().solve(fine.aim_error());
  EXPECT_LT((fine.last_step() - expected).norm(), 1e-9 * (1 + expected.norm()));
}

// On a noisy linear plant the filtered steps land closer to the goal than
// steps on the raw readings: the RMS of the true error at the commanded
// joints over many landings, same draws.
TEST(ServoFineAlignment, LandingFilterBeatsRawStepsUnderScatter) {
  auto plant = linear_model(4, 12, 0.02);
  double rms[2] = {0, 0};
  for (int filtered = 0; filtered < 2; ++filtered) {
    auto options = exact_options();
    options.tolerance_mm = 1e-9;  // never converges: measure the landings
    options.max_iterations = 400;
    options.broyden = false;
    if (filtered) options.joint_noise_rad = 1e-5, options.reading_noise_mm = 0.001;
    servo::FineAlignment fine(plant, wide_limits(), options);
    std::mt19937 rng(5);
    std::normal_distribution<double> n(0, 1);
    Eigen::VectorXd q = plant->q_star;
    double sum = 0;
    int count = 0;
    for (int k = 0; k < 300; ++k) {
      const Eigen::VectorXd scatter = plant->A * Eigen::VectorXd::NullaryExpr(6, [&] { return 1e-5 * n(rng); });
      const Eigen::VectorXd noise = Eigen::VectorXd::NullaryExpr(4, [&] { return 0.001 * n(rng); });
      ASSERT_EQ(fine.update(q, as_readings(*plant->predict(q) + scatter + noise)), servo::FineStatus::stepping);
      q = fine.next_joints();
      if (k >= 20) sum += plant->predict(q)->squaredNorm(), ++count;
    }
    rms[filtered] = std::sqrt(sum / count);
  }
  // Raw steps put the last scatter back in (about its RMS); filtered ones average it away.
  EXPECT_LT(rms[1], 0.4 * rms[0]) << "raw " << rms[0] << " mm, filtered " << rms[1] << " mm";
}

// No step moves a lit PSD's reading by more than max_reading_step_mm (as the Jacobian predicts).
TEST(ServoFineAlignment, ReadingStepLimitHolds) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 50; ++trial) {
    auto plant = linear_model(4, 100 + trial, 0.0);
    auto options = exact_options();
    options.max_reading_step_mm = 0.5 + 2 * (u(rng) + 1);
    servo::FineAlignment fine(plant, wide_limits(), options);
    const Eigen::VectorXd q = plant->q_star + Eigen::VectorXd::NullaryExpr(6, [&] { return 0.02 * u(rng); });
    ASSERT_EQ(fine.update(q, as_readings(*plant->predict(q))), servo::FineStatus::stepping);
    const Eigen::VectorXd motion = plant->A * fine.last_step();
    for (int k = 0; k < 2; ++k) EXPECT_LE(motion.segment<2>(2 * k).norm(), options.max_reading_step_mm * (1 + 1e-9));
  }
}

// The coarse stage (coarse_controller_options) on the plant where the fine
// stage converges and, later, diverges: coarse never converges on the
// estimate (the caller stops it on light), never declares divergence, takes
// the coarse options' gain (one step: exactly gain times the closed-form
// step), and keeps its step inside the guard's limit and its own.
TEST(ServoFineAlignment, CoarseStageSteersWithoutConvergingOrDiverging) {
  auto plant = linear_model(2, 31, 0.0);
  servo::CoarseOptions coarse;
  coarse.gain = 0.5;
  coarse.max_joint_step_rad = 10.0;
  coarse.max_iterations = 20;
  auto fine_options = exact_options();
  fine_options.stable_readings = 1;
  fine_options.max_reading_step_mm = 0.05;  // binds the fine stage's step, not the coarse one's
  const servo::FineAlignmentOptions co = servo::coarse_controller_options(fine_options, coarse, 100.0);
  EXPECT_EQ(co.stage, servo::AlignmentStage::coarse);
  EXPECT_EQ(co.max_iterations, 20);
  EXPECT_FALSE(co.adaptive);
  EXPECT_DOUBLE_EQ(co.gain, 0.5);
  EXPECT_LT(servo::coarse_controller_options(fine_options, coarse, 0.01).max_joint_step_rad, 0.01);

  const Eigen::VectorXd q0 = plant->q_star + Eigen::VectorXd::Constant(6, 0.002);
  const Eigen::VectorXd e0 = *plant->predict(q0);
  servo::FineAlignment c(plant, wide_limits(), co);
  ASSERT_EQ(c.update(q0, as_readings(e0)), servo::FineStatus::stepping);
  const Eigen::VectorXd full = -plant->A.transpose() * (plant->A * plant->A.transpose()).ldlt().solve(e0);
  EXPECT_LT((c.last_step() - 0.5 * full).norm(), 1e-12 * (1 + full.norm()));
  servo::FineAlignment f1(plant, wide_limits(), fine_options);
  ASSERT_EQ(f1.update(q0, as_readings(e0)), servo::FineStatus::stepping);
  EXPECT_GT(e0.norm(), 0.5);
  EXPECT_LE((plant->A * f1.last_step()).norm(), 0.05 * (1 + 1e-9)) << "the fine stage's step is limited";

  // At the centre: fine converges, coarse steps on (a zero step).
  servo::FineAlignment f(plant, wide_limits(), fine_options);
  const auto centre = as_readings(Eigen::VectorXd::Zero(2));
  EXPECT_EQ(f.update(plant->q_star, centre), servo::FineStatus::converged);
  servo::FineAlignment c2(plant, wide_limits(), co);
  EXPECT_EQ(c2.update(plant->q_star, centre), servo::FineStatus::stepping);
  EXPECT_LT(c2.last_step().norm(), 1e-15);

  // An error that grows tenfold per observation: fine diverges, coarse steps on.
  servo::FineAlignment f3(plant, wide_limits(), fine_options);
  servo::FineAlignment c3(plant, wide_limits(), co);
  servo::FineStatus fs = servo::FineStatus::stepping, cs = servo::FineStatus::stepping;
  Eigen::VectorXd e = Eigen::Vector2d(0.3, -0.2);
  for (int k = 0; k < 4; ++k, e *= 10) {
    if (fs == servo::FineStatus::stepping) fs = f3.update(q0, as_readings(e));
    cs = c3.update(q0, as_readings(e));
    EXPECT_EQ(cs, servo::FineStatus::stepping) << "observation " << k;
  }
  EXPECT_EQ(fs, servo::FineStatus::diverged);
}

TEST(ServoFineAlignment, BroydenMatchesTheObservedMotion) {
  auto plant = linear_model(4, 3, 0.3);  // the model Jacobian is 30% wrong
  servo::FineAlignment fine(plant, wide_limits(), exact_options());
  const Eigen::VectorXd q0 = plant->q_star + Eigen::VectorXd::Constant(6, 0.001);
  fine.update(q0, as_readings(*plant->predict(q0)));
  const Eigen::VectorXd dq = fine.last_step();
  const Eigen::MatrixXd J0 = fine.jacobian();
  const Eigen::VectorXd q1 = fine.next_joints();
  fine.update(q1, as_readings(*plant->predict(q1)));
  const Eigen::MatrixXd J1 = fine.jacobian();
  // Secant condition: the corrected Jacobian reproduces the plant along the move ...
  EXPECT_LT((J1 * dq - plant->A * dq).norm(), 1e-9 * (plant->A * dq).norm());
  // ... and is unchanged orthogonally to it (rank-one update).
  Eigen::VectorXd v = Eigen::VectorXd::Random(6);
  v -= v.dot(dq) / dq.squaredNorm() * dq;
  EXPECT_LT((J1 * v - J0 * v).norm(), 1e-9 * (J0 * v).norm());
}

TEST(ServoFineAlignment, WrongJacobianStillConvergesWithBroyden) {
  for (unsigned seed = 1; seed <= 5; ++seed) {
    auto plant = linear_model(4, seed, 0.25);
    auto options = exact_options();
    options.max_iterations = 40;
    servo::FineAlignment fine(plant, wide_limits(), options);
    Eigen::VectorXd q = plant->q_star + Eigen::VectorXd::Constant(6, 0.003);
    servo::FineStatus s;
    while ((s = fine.update(q, as_readings(*plant->predict(q)))) == servo::FineStatus::stepping ||
           s == servo::FineStatus::settling)
      q = fine.next_joints();
    EXPECT_EQ(s, servo::FineStatus::converged) << "seed " << seed << ": " << fine.message();
    EXPECT_LE((*plant->predict(q)).cwiseAbs().maxCoeff(), options.tolerance_mm);
  }
}

TEST(ServoFineAlignment, StepNeverExceedsTheLimitOrLeavesTheJointRange) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  const Limits limits(6, {-0.5, 0.5});
  for (int trial = 0; trial < 200; ++trial) {
    auto plant = linear_model(trial % 2 ? 4 : 2, 100 + trial, 0.5);
    plant->q_star = Eigen::VectorXd::NullaryExpr(6, [&] { return 2.0 * u(rng); });  // possibly outside the range
    auto options = exact_options();
    options.max_joint_step_rad = 0.01 + 0.05 * (u(rng) + 1);
    options.joint_limit_margin_rad = 0.01;
    servo::FineAlignment fine(plant, limits, options);
    Eigen::VectorXd q = Eigen::VectorXd::NullaryExpr(6, [&] { return 0.45 * u(rng); });
    for (int k = 0; k < 10; ++k) {
      const auto s = fine.update(q, as_readings(*plant->predict(q)));
      if (s != servo::FineStatus::stepping) break;
      const Eigen::VectorXd dq = fine.next_joints() - q;
      ASSERT_LE(dq.cwiseAbs().maxCoeff(), options.max_joint_step_rad * (1 + 1e-12));
      for (int i = 0; i < 6; ++i) {
        ASSERT_GE(fine.next_joints()[i], -0.49 - 1e-12);
        ASSERT_LE(fine.next_joints()[i], 0.49 + 1e-12);
      }
      q = fine.next_joints();
    }
  }
}

TEST(ServoFineAlignment, BlockedByALimitIsReported) {
  auto plant = linear_model(2, 5, 0.0);
  plant->q_star = Eigen::VectorXd::Constant(6, 1.0);  // every joint wants to go up
  plant->A = Eigen::MatrixXd::Zero(2, 6);
  plant->A(0, 0) = 300;
  plant->A(1, 0) = 100;
  plant->J = plant->A;
  servo::FineAlignment fine(plant, Limits(6, {-0.5, 0.5}), exact_options());
  Eigen::VectorXd q = Eigen::VectorXd::Zero(6);
  q[0] = 0.5;
  EXPECT_EQ(fine.update(q, as_readings(*plant->predict(q))), servo::FineStatus::joint_limit);
}

TEST(ServoFineAlignment, LostPsdIsReportedWithTheLastGoodJoints) {
  auto plant = linear_model(4, 9, 0.0);
  servo::FineAlignment fine(plant, wide_limits(), exact_options());
  const Eigen::VectorXd q0 = plant->q_star + Eigen::VectorXd::Constant(6, 0.001);
  fine.update(q0, as_readings(*plant->predict(q0)));
  auto dark = as_readings(*plant->predict(fine.next_joints()));
  dark[1].reset();
  EXPECT_EQ(fine.update(fine.next_joints(), dark), servo::FineStatus::lost);
  ASSERT_TRUE(fine.last_good_joints().has_value());
  EXPECT_EQ((*fine.last_good_joints() - q0).norm(), 0.0);
}

TEST(ServoFineAlignment, AdaptiveGainMatchesItsClosedForm) {
  servo::AdaptiveGain g{2.0, 0.5, 3.0};
  EXPECT_NEAR(g(0.0), 2.0, 1e-15);
  EXPECT_NEAR(g(1e6), 0.5, 1e-12);
  const double h = 1e-6;
  EXPECT_NEAR((g(h) - g(0.0)) / h, -3.0, 1e-4);
}

// Readings of a chain under a world (robot with offsets, laser, fixture), templated for Jets.
template <typename T>
Eigen::Matrix<T, 4, 1> chain_readings(const servo::CellModel& cell, const Eigen::Isometry3d& T_base_fixture,
                                      const std::vector<T>& q) {
  const auto T_base_flange = kinematics::flange_pose<T>(cell.robot, std::span<const T>(q));
  kinematics::Ray<T> ray{T_base_flange * cell.laser.origin_flange_mm.cast<T>(),
                         T_base_flange.linear() * cell.laser.direction_flange.cast<T>()};
  std::vector<kinematics::Isometry3<T>> frames;
  for (const char* id : {"PSD1", "PSD2"})
    frames.push_back(kinematics::cast_isometry<T>(T_base_fixture * cell.fixture.psds[cell.fixture.psd_index(id)].T_fixture_psd));
  std::vector<Eigen::Matrix<T, 2, 1>> r(2);
  std::vector<kinematics::Vector3<T>> p(2);
  kinematics::trace_chain<T>(ray, frames, r, p);
  return {r[0].x(), r[0].y(), r[1].x(), r[1].y()};
}

TEST(ServoFineAlignment, ChainModelJacobianMatchesJetAutoDiff) {
  const auto cell = test::servo_cell();
  const auto T_base_fixture = test::servo_T_base_fixture();
  servo::PosePlanOptions plan_options;
  plan_options.poses_per_target = {{"A", 3}, {"B", 0}, {"P", 0}};
  const auto plan = servo::plan_poses(cell, T_base_fixture, test::servo_view_joints(), plan_options);
  ASSERT_EQ(plan.poses.size(), 3u);
  for (const auto& pose : plan.poses) {
    const Eigen::VectorXd q = pose.joints + Eigen::VectorXd::Constant(6, 0.002);
    servo::ChainModel model(cell, cell.fixture.targets[0], T_base_fixture, q);
    const auto J = model.jacobian(q);
    ASSERT_TRUE(J.has_value());
    using Jet = ceres::Jet<double, 6>;
    std::vector<Jet> qj(6);
    for (int i = 0; i < 6; ++i) qj[i] = Jet(q[i], i);
    const auto r = chain_readings<Jet>(cell, T_base_fixture, qj);
    for (int row = 0; row < 4; ++row) {
      EXPECT_NEAR((*model.predict(q))[row], r[row].a, 1e-9);
      for (int i = 0; i < 6; ++i) EXPECT_NEAR((*J)(row, i), r[row].v[i], 1e-4 * (1 + std::abs(r[row].v[i])));
    }
  }
}

/// The closed loop against a truth that differs from the model: fixture off
/// by 0.8 mm and 8 mrad, laser mount off by 0.4 mm and 4 mrad, joint offsets.
TEST(ServoFineAlignment, ConvergesOnATruthThatDiffersFromTheModel) {
  const auto cell = test::servo_cell();
  const auto T_estimate = test::servo_T_base_fixture();
  auto truth = cell;
  truth.laser.origin_flange_mm += Eigen::Vector3d(0.3, -0.2, 0.1);
  truth.laser.direction_flange = (truth.laser.direction_flange + Eigen::Vector3d(0.003, -0.0025, 0)).normalized();
  Eigen::Isometry3d T_true = T_estimate;
  T_true.translation() += Eigen::Vector3d(0.5, -0.6, 0.2);
  T_true.linear() = T_true.linear() * Eigen::AngleAxisd(0.008, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  Eigen::VectorXd delta(6);
  delta << 0, 4e-4, -3e-4, 5e-4, -4e-4, 2e-4;

  servo::PosePlanOptions plan_options;
  plan_options.poses_per_target = {{"A", 4}, {"B", 0}, {"P", 0}};
  const auto plan = servo::plan_poses(cell, T_estimate, test::servo_view_joints(), plan_options);
  ASSERT_EQ(plan.poses.size(), 4u);
  const auto limits = [&] {
    Limits l;
    for (const auto& j : cell.robot.joints) l.push_back({j.min_rad, j.max_rad});
    return l;
  }();
  for (const auto& pose : plan.poses) {
    auto model = std::make_shared<servo::ChainModel>(cell, cell.fixture.targets[0], T_estimate, pose.joints);
    servo::FineAlignmentOptions options;
    options.max_joint_step_rad = 0.05;
    options.tolerance_mm = 0.005;  // noiseless readings: converge well inside the shipped tolerance
    servo::FineAlignment fine(model, limits, options);
    Eigen::VectorXd q = pose.joints;
    servo::FineStatus s;
    int moves = 0;
    for (;;) {
      std::vector<double> theta(6);
      for (int i = 0; i < 6; ++i) theta[i] = q[i] + delta[i];
      const Eigen::Vector4d e = chain_readings<double>(truth, T_true, theta);
      std::vector<std::optional<Eigen::Vector2d>> r{Eigen::Vector2d(e.head<2>()), Eigen::Vector2d(e.tail<2>())};
      s = fine.update(q, r);
      if (s == servo::FineStatus::stepping) q = fine.next_joints(), ++moves;
      else if (s != servo::FineStatus::settling) break;
    }
    EXPECT_EQ(s, servo::FineStatus::converged) << fine.message();
    EXPECT_LE(moves, 6);
    EXPECT_LE(fine.error().cwiseAbs().maxCoeff(), options.tolerance_mm);
  }
}

TEST(ServoFineAlignment, HoldLineKeepsDistanceAndRoll) {
  const auto cell = test::servo_cell();
  const auto T_base_fixture = test::servo_T_base_fixture();
  servo::PosePlanOptions plan_options;
  plan_options.poses_per_target = {{"A", 1}, {"B", 0}, {"P", 0}};
  const auto pose = servo::plan_poses(cell, T_base_fixture, test::servo_view_joints(), plan_options).poses.at(0);
  Eigen::VectorXd q0 = pose.joints;
  q0[1] += 0.004;
  q0[4] -= 0.004;  // off the line by a millimetre or so
  auto model = std::make_shared<servo::ChainModel>(cell, cell.fixture.targets[0], T_base_fixture, q0);
  const Eigen::VectorXd s0 = model->secondary(q0);
  for (auto mode : {servo::NullSpaceTask::minimum_motion, servo::NullSpaceTask::hold_line}) {
    servo::FineAlignmentOptions options;
    options.null_space = mode;
    options.max_joint_step_rad = 0.05;
    servo::FineAlignment fine(model, Limits(6, {-7.0, 7.0}), options);
    Eigen::VectorXd q = q0;
    servo::FineStatus s;
    while ((s = fine.update(q, as_readings(*model->predict(q)))) == servo::FineStatus::stepping ||
           s == servo::FineStatus::settling)
      q = fine.next_joints();
    ASSERT_EQ(s, servo::FineStatus::converged);
    const Eigen::VectorXd s1 = model->secondary(q);
    if (mode == servo::NullSpaceTask::hold_line) {
      EXPECT_LT(std::abs(s1[0] - s0[0]), 0.05);   // mm along the beam
      EXPECT_LT(std::abs(s1[1] - s0[1]), 1e-3);   // rad about it
    }
  }
}

}  // namespace
