// The cell refinement against a known truth: beams aligned (noise-free) on
// a "true" cell whose fixture pose, laser mount, PSDs and joint offsets
// differ from the model; the refined model predicts the readings of
// held-out aligned poses (the truth says they are zero) far better than the
// nominal one does. And the inputs are checked.
#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

#include "pointcal/servo/cell_refinement.hpp"
#include "pointcal/servo/fine_alignment.hpp"
#include "pointcal/servo/pose_planner.hpp"
#include "cell_builder.hpp"

namespace {

using namespace pointcal;

// The largest predicted reading coordinate at a truly aligned pose.
double worst_prediction(const servo::CellModel& model, const Eigen::Isometry3d& T, const servo::AlignedBeam& beam) {
  const auto& target = model.fixture.targets[static_cast<std::size_t>(beam.target_index)];
  const auto predicted = servo::ChainModel(model, target, T, beam.joints).predict(beam.joints);
  EXPECT_TRUE(predicted.has_value());
  return predicted ? predicted->cwiseAbs().maxCoeff() : 1e9;
}

TEST(ServoCellRefinement, PredictsHeldOutAlignedPosesFromTheTruth) {
  const auto nominal = test::servo_cell();
  const Eigen::Isometry3d T_estimate = test::servo_T_base_fixture();
  // The truth: fixture 3 mm and 1 degree off, laser 0.5 mm and 0.5 degree,
  // PSD2 tilted, zero offsets of a few mrad (joint 1's is the fixture's gauge).
  auto truth = nominal;
  Eigen::Isometry3d T_true = T_estimate;
  T_true.translation() += Eigen::Vector3d(2.0, -1.5, 1.8);
  T_true.linear() = Eigen::AngleAxisd(0.017, Eigen::Vector3d(0.3, -0.5, 1).normalized()).toRotationMatrix() * T_true.linear();
  truth.laser.origin_flange_mm += Eigen::Vector3d(0.4, -0.3, 0.0);
  truth.laser.direction_flange = (truth.laser.direction_flange.normalized() + Eigen::Vector3d(0.006, -0.005, 0)).normalized();
  truth.fixture.psds[1].T_fixture_psd.linear() =
      truth.fixture.psds[1].T_fixture_psd.linear() * Eigen::AngleAxisd(0.004, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const double offsets[6] = {0.0, 0.002, -0.003, 0.0025, -0.002, 0.003};
  for (int i = 0; i < 6; ++i) truth.robot.joints[static_cast<std::size_t>(i)].theta_offset_rad += offsets[i];

  // Aligned beams: the truth's own fine alignment from the planned poses, noise-free.
  servo::PosePlanOptions plan_options;
  plan_options.poses_per_target = {{"A", 5}, {"B", 5}, {"P", 4}};
  const auto plan = servo::plan_poses(nominal, T_estimate, test::servo_view_joints(), plan_options);
  ASSERT_GE(plan.poses.size(), 12u);
  std::vector<std::pair<double, double>> limits;
  for (const auto& j : nominal.robot.joints) limits.push_back({j.min_rad, j.max_rad});
  std::vector<servo::AlignedBeam> beams;
  for (const auto& pose : plan.poses) {
    const auto& target = truth.fixture.targets[static_cast<std::size_t>(pose.target_index)];
    auto plant = std::make_shared<servo::ChainModel>(truth, target, T_true, pose.joints);
    servo::FineAlignmentOptions o;
    o.tolerance_mm = 1e-6;
    o.max_iterations = 60;
    servo::FineAlignment fine(plant, limits, o);
    Eigen::VectorXd q = pose.joints;
    servo::FineStatus status = servo::FineStatus::stepping;
    while (status == servo::FineStatus::stepping || status == servo::FineStatus::settling) {
      const auto e = plant->predict(q);
      ASSERT_TRUE(e.has_value());
      std::vector<std::optional<Eigen::Vector2d>> r;
      for (Eigen::Index k = 0; k < e->size() / 2; ++k) r.emplace_back(e->segment<2>(2 * k));
      status = fine.update(q, r);
      if (status == servo::FineStatus::stepping) q = fine.next_joints();
    }
    ASSERT_EQ(status, servo::FineStatus::converged) << fine.message();
    servo::AlignedBeam beam{pose.target_index, q, {}};
    for (std::size_t k = 0; k < target.chain.size(); ++k) beam.readings_mm.push_back(Eigen::Vector2d::Zero());
    beams.push_back(beam);
  }
  // Fit on the first 8, judge on the rest.
  const std::vector<servo::AlignedBeam> fit(beams.begin(), beams.begin() + 8);
  const auto refined = servo::refine_cell(nominal, T_estimate, fit);
  EXPECT_EQ(refined.beams, 8);
  EXPECT_EQ(refined.joint_offsets_rad[0], 0.0) << "joint 1 is the fixture's gauge";
  double nominal_worst = 0, refined_worst = 0;
  for (std::size_t b = 8; b < beams.size(); ++b) {
    nominal_worst = std::max(nominal_worst, worst_prediction(nominal, T_estimate, beams[b]));
    refined_worst = std::max(refined_worst, worst_prediction(refined.model, refined.T_base_fixture, beams[b]));
  }
  // Millimetres off before, a small fraction of that after.
  EXPECT_GT(nominal_worst, 1.0);
  EXPECT_LT(refined_worst, 0.1 * nominal_worst) << "nominal " << nominal_worst << " mm, refined " << refined_worst << " mm";
  // No beams: the inputs unchanged.
  const auto unchanged = servo::refine_cell(nominal, T_estimate, {});
  EXPECT_TRUE(unchanged.T_base_fixture.isApprox(T_estimate, 0.0));
}

// A beam the model cannot trace at the estimate (the flange turned up: the
// laser points away from the fixture plane) leaves nothing to fit: the
// inputs come back unchanged, not a model moved by a failed solve.
TEST(ServoCellRefinement, UntraceableBeamsLeaveTheModelAsItWas) {
  const auto nominal = test::servo_cell();
  const Eigen::Isometry3d T = test::servo_T_base_fixture();
  Eigen::VectorXd q = test::servo_view_joints();
  q[4] += 3.14159;  // the wrist turned over
  const auto& target = nominal.fixture.targets[0];
  ASSERT_FALSE(servo::ChainModel(nominal, target, T, q).predict(q).has_value()) << "the beam should miss";
  servo::AlignedBeam beam{0, q, std::vector<Eigen::Vector2d>(target.chain.size(), Eigen::Vector2d::Zero())};
  const auto refined = servo::refine_cell(nominal, T, {beam});
  EXPECT_TRUE(refined.T_base_fixture.isApprox(T, 0.0));
  EXPECT_EQ(refined.joint_offsets_rad, Eigen::VectorXd::Zero(nominal.robot.joint_count()));
  EXPECT_EQ(refined.model.laser.origin_flange_mm, nominal.laser.origin_flange_mm);
  EXPECT_EQ(refined.model.laser.direction_flange, nominal.laser.direction_flange);
  EXPECT_EQ(refined.rms_mm, 0.0);
}

TEST(ServoCellRefinement, RejectsBadBeams) {
  const auto nominal = test::servo_cell();
  const Eigen::Isometry3d T = test::servo_T_base_fixture();
  servo::AlignedBeam beam{0, test::servo_view_joints(), {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()}};
  auto expect_throw = [&](servo::AlignedBeam b, const std::string& fragment) {
    try {
      servo::refine_cell(nominal, T, {b});
      ADD_FAILURE() << "no exception for " << fragment;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  auto b = beam;
  b.target_index = 7;
  expect_throw(b, "target index 7");
  b = beam;
  b.readings_mm.pop_back();
  expect_throw(b, "1 readings for a chain of 2");
  b = beam;
  b.joints[2] = std::nan("");
  expect_throw(b, "finite joints");
  b = beam;
  b.readings_mm[1].x() = std::nan("");
  expect_throw(b, "non-finite reading");
  // The estimate and the options.
  Eigen::Isometry3d T_bad = T;
  T_bad.translation().y() = std::nan("");
  try {
    servo::refine_cell(nominal, T_bad, {beam});
    ADD_FAILURE() << "no exception for a non-finite estimate";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fixture estimate is not finite"), std::string::npos) << e.what();
  }
  servo::CellRefinementOptions o;
  o.fixture_sigma_rad = std::numeric_limits<double>::infinity();
  EXPECT_THROW(servo::refine_cell(nominal, T, {beam}, o), std::invalid_argument);
}

}  // namespace
