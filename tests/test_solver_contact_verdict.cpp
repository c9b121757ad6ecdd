// The verdict on contact fits (solver/contact_verdict.hpp) against simulated
// truth: a posture whose ball was not seated is set aside and named, the
// others' fit accepted and unchanged within its sigma; a misfit the model
// cannot explain (link errors fitted with offsets only) is rejected in words.
#include <cmath>
#include <map>

#include <gtest/gtest.h>

#include "contact_simulation.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/solver/contact_verdict.hpp"

namespace {

pointcal::kinematics::RobotModel panda() {
  return pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml");
}

std::vector<Eigen::VectorXd> postures() {
  std::vector<Eigen::VectorXd> q(2, Eigen::VectorXd(7));
  q[0] << 0.2, -0.3, 0.1, -2.3, 0.1, 1.8, 0.4;
  q[1] << -0.6, 0.2, -0.3, -1.9, 0.3, 2.2, -0.5;
  return q;
}

// A Panda whose joint 3 origin is 0.9 mm off and joint 5 axis tilted 3 mrad,
// recorded as a user would: the problem carries the nominal model.
pointcal::test::SimulatedContacts link_error_session(unsigned seed) {
  const auto nominal = panda();
  std::vector<Eigen::Isometry3d> E(7, Eigen::Isometry3d::Identity());
  E[2].translation() = Eigen::Vector3d(0.8, 0.0, -0.5);
  E[4].linear() = Eigen::AngleAxisd(3e-3, Eigen::Vector3d::UnitX()).toRotationMatrix();
  auto sim = pointcal::test::simulate_contacts(pointcal::kinematics::with_origin_corrections(nominal, E),
                                               Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, postures(), seed);
  sim.problem.robot = nominal;
  sim.problem.tool_tolerance_mm = 5.0;
  return sim;
}

TEST(ContactVerdict, APostureNotSeatedIsSetAsideAndNamed) {
  auto sim = pointcal::test::simulate_contacts(panda(), Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, postures(), 21);
  sim.problem.tool_tolerance_mm = 5.0;
  const auto clean = pointcal::solver::calibrate_contacts_with_verdict(sim.problem);
  ASSERT_TRUE(clean.accepted) << clean.rejection;
  EXPECT_TRUE(clean.outliers.empty());
  // Record 17's ball 0.6 mm off its socket: joint 4 read 1 mrad off (about 0.5 mm at the ball).
  auto bad = sim.problem;
  bad.records[17].joints_q_rad[3] += 1.5e-3;
  const auto checked = pointcal::solver::calibrate_contacts_with_verdict(bad);
  ASSERT_TRUE(checked.accepted) << checked.rejection;
  ASSERT_EQ(checked.outliers.size(), 1u);
  EXPECT_EQ(checked.outliers[0].record_id, bad.records[17].record_id);
  EXPECT_NE(checked.outliers[0].reason.find("not seated"), std::string::npos) << checked.outliers[0].reason;
  EXPECT_EQ(checked.problem.records.size(), bad.records.size() - 1);
  for (int i = 1; i < 6; ++i)  // the fit without it is the clean one, well within sigma
    EXPECT_LT(std::abs(checked.result.offsets_rad[i] - clean.result.offsets_rad[i]),
              0.5 * *clean.result.offsets_sigma_rad[i]);
}

// Six consecutive postures of one socket off the same way (the block slid
// for a while): set aside, and the warning names the run and the cause.
TEST(ContactVerdict, ARunOfDisagreeingPosturesSaysTheBlockMoved) {
  auto sim = pointcal::test::simulate_contacts(panda(), Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, postures(), 25);
  sim.problem.tool_tolerance_mm = 5.0;
  for (int r = 10; r <= 15; ++r) sim.problem.records[static_cast<std::size_t>(r)].joints_q_rad[3] += 1.5e-3;
  const auto checked = pointcal::solver::calibrate_contacts_with_verdict(sim.problem);
  ASSERT_EQ(checked.outliers.size(), 6u) << checked.rejection;
  std::string warning;
  for (const auto& w : checked.result.warnings)
    if (w.find("runs of consecutive records") != std::string::npos) warning = w;
  EXPECT_NE(warning.find("(10-15)"), std::string::npos) << warning;
  EXPECT_NE(warning.find("moved"), std::string::npos) << warning;
  EXPECT_NE(warning.find(sim.problem.socket_names[0]), std::string::npos) << warning;
}

TEST(ContactVerdict, LinkErrorsFittedWithOffsetsOnlyAreRejectedInWords) {
  auto sim = link_error_session(22);
  const auto offsets = pointcal::solver::calibrate_contacts_with_verdict(sim.problem);
  EXPECT_FALSE(offsets.accepted);
  EXPECT_TRUE(offsets.rejection.find("systematic") != std::string::npos ||
              offsets.rejection.find("--model full") != std::string::npos)
      << offsets.rejection;
  pointcal::solver::ContactOptions full;
  full.full_model = true;
  sim.problem.link_tolerance_mm = 1.0;
  sim.problem.link_tolerance_rad = 5e-3;
  const auto fitted = pointcal::solver::calibrate_contacts_with_verdict(sim.problem, full);
  EXPECT_TRUE(fitted.accepted) << fitted.rejection;
}

}  // namespace

namespace {

// Full against offsets on what neither saw: with link errors the full model
// wins; on an arm as drawn, few postures and no priors, its extra
// parameters follow the noise and it loses (the job then rejects it).
TEST(ContactVerdict, HeldOutComparisonPicksTheModelTheDataSupport) {
  const auto nominal = panda();
  auto sim = link_error_session(23);
  sim.problem.link_tolerance_mm = 1.0;
  sim.problem.link_tolerance_rad = 5e-3;
  pointcal::solver::ContactOptions full;
  full.full_model = true;
  const auto by_postures = pointcal::solver::compare_held_out(sim.problem, full);
  EXPECT_EQ(by_postures.scheme, "postures");
  EXPECT_EQ(by_postures.folds, 5);
  EXPECT_FALSE(by_postures.full_is_worse()) << by_postures.full_mm << " vs " << by_postures.offsets_mm;
  for (std::size_t k = 0; k < sim.problem.socket_names.size(); ++k)
    sim.problem.socket_groups.push_back(sim.problem.socket_names[k].substr(0, 2));  // "p0", "p1", "p2"
  const auto by_placements = pointcal::solver::compare_held_out(sim.problem, full);
  EXPECT_EQ(by_placements.scheme, "placements");
  EXPECT_EQ(by_placements.folds, 3);
  EXPECT_LT(by_placements.full_mm, 0.5 * by_placements.offsets_mm);

  // As drawn, 8 postures per socket, 0.1 mm play, no priors: the full model overfits.
  auto few = pointcal::test::simulate_contacts(nominal, Eigen::Vector3d::Zero(), 1e-4, 0.1, 0.05, postures(), 24,
                                               {2, 8, 50.0, 0.3, 2e-3, 2.0});
  few.problem.tool_tolerance_mm = 5.0;
  const auto overfit = pointcal::solver::compare_held_out(few.problem, full);
  EXPECT_TRUE(overfit.full_is_worse()) << overfit.full_mm << " vs " << overfit.offsets_mm;
}

}  // namespace

namespace {

// Sockets with only two postures: an outlier elsewhere does not reject the
// fit on their account, and the held-out comparison scores every posture
// once (folds that leave nothing of a socket out add nothing).
TEST(ContactVerdict, SmallSocketsAreNeitherRejectedNorScoredAsZero) {
  auto sim = pointcal::test::simulate_contacts(panda(), Eigen::Vector3d::Zero(), 3e-5, 0.03, 0.05, postures(), 26);
  sim.problem.tool_tolerance_mm = 5.0;
  std::vector<pointcal::solver::ContactRecord> kept;
  std::map<int, int> seen;
  for (const auto& r : sim.problem.records)
    if (r.socket < 4 || seen[r.socket]++ < 2) kept.push_back(r);
  sim.problem.records = kept;  // sockets p2.0, p2.1: two postures each
  sim.problem.records[17].joints_q_rad[3] += 1.5e-3;
  const auto checked = pointcal::solver::calibrate_contacts_with_verdict(sim.problem);
  EXPECT_TRUE(checked.accepted) << checked.rejection;
  ASSERT_EQ(checked.outliers.size(), 1u);
  EXPECT_EQ(checked.outliers[0].record_id, sim.problem.records[17].record_id);
  pointcal::solver::ContactOptions full;
  full.full_model = true;
  auto few = checked.problem;
  few.link_tolerance_mm = 1.0;
  few.link_tolerance_rad = 5e-3;
  const auto held = pointcal::solver::compare_held_out(few, full, 5);
  EXPECT_EQ(held.held_out, static_cast<int>(few.records.size()));  // each posture left out exactly once
  EXPECT_EQ(held.folds, 5);
  EXPECT_GT(held.offsets_mm, 0.0);
  EXPECT_THROW(pointcal::solver::compare_held_out(few, full, 1), std::invalid_argument);
  // Every socket with three postures, five folds: folds 3 and 4 leave nothing out and are not counted.
  auto three = few;
  three.records.clear();
  std::map<int, int> count;
  for (const auto& r : few.records)
    if (count[r.socket]++ < 3) three.records.push_back(r);
  const auto sparse = pointcal::solver::compare_held_out(three, full, 5);
  EXPECT_EQ(sparse.folds, 3);
  EXPECT_EQ(sparse.held_out, static_cast<int>(three.records.size()));
}

}  // namespace
