// `--model full` on contact data against simulated truth: an arm whose joint
// origins are off (translations and axis tilts drawn from the priors), the
// postures pulled onto the sockets on that TRUE arm (contact_simulation.hpp,
// finite differences, not the solver's Jacobian). Checked: the corrected
// chain's definition, which parameters the data cannot determine, sigma by a
// Monte Carlo, the held-out placement against `--model offsets`, and
// calibrated.urdf read back by KDL's kdl_parser (a second URDF implementation).
#include <cmath>
#include <cstdio>
#include <map>
#include <random>

#include <gtest/gtest.h>

#include "contact_simulation.hpp"
#include "pointcal/datasets/calibrated_urdf.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/urdf_robot.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/contact_calibration.hpp"
#include "pointcal/validation/monte_carlo.hpp"

#ifdef POINTCAL_HAVE_KDL_PARSER
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#endif

namespace {

using pointcal::kinematics::RobotModel;

RobotModel panda() { return pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/panda-mdh.yaml"); }

std::vector<Eigen::VectorXd> panda_postures() {
  std::vector<Eigen::VectorXd> postures(4, Eigen::VectorXd(7));
  postures[0] << 0.2, -0.3, 0.1, -2.3, 0.1, 1.8, 0.4;
  postures[1] << -0.6, 0.2, -0.3, -1.9, 0.3, 2.2, -0.5;
  postures[2] << 0.9, 0.4, 0.2, -1.5, -0.2, 1.6, 1.0;
  postures[3] << 0.0, 0.6, 0.0, -1.2, 0.0, 2.0, 0.0;
  return postures;
}

Eigen::Isometry3d random_correction(std::mt19937& rng, double mm, double rad) {
  std::normal_distribution<double> unit(0.0, 1.0);
  Eigen::Isometry3d E = Eigen::Isometry3d::Identity();
  E.translation() = mm * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
  const Eigen::Vector3d w = rad * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
  E.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  return E;
}

TEST(OriginCorrections, TheChainIsOriginTimesCorrectionThenTheTurn) {
  const RobotModel robot = panda();
  const RobotModel general = pointcal::kinematics::to_general_chain(robot);
  std::mt19937 rng(3);
  std::vector<Eigen::Isometry3d> E;
  for (int i = 0; i < 7; ++i) E.push_back(random_correction(rng, 1.0, 0.01));
  const RobotModel corrected = pointcal::kinematics::with_origin_corrections(robot, E);
  std::uniform_real_distribution<double> angle(-2.0, 2.0);
  for (int trial = 0; trial < 50; ++trial) {
    Eigen::VectorXd q(7);
    for (int i = 0; i < 7; ++i) q[i] = angle(rng);
    Eigen::Isometry3d T = general.T_base_link0;  // composed here, joint by joint
    for (int i = 0; i < 7; ++i) {
      const auto& j = general.joints[static_cast<std::size_t>(i)];
      Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
      origin.linear() = j.origin_rotation;
      origin.translation() = j.origin_translation_mm;
      T = T * origin * E[static_cast<std::size_t>(i)] * Eigen::AngleAxisd(q[i] + j.theta_offset_rad, j.axis);
    }
    T = T * general.T_linkN_flange;
    EXPECT_LT((pointcal::kinematics::flange_pose(corrected, q).matrix() - T.matrix()).norm(), 1e-9);
  }
  // Identity corrections: the robot's own FK.
  const RobotModel same = pointcal::kinematics::with_origin_corrections(robot, std::vector<Eigen::Isometry3d>(7, Eigen::Isometry3d::Identity()));
  Eigen::VectorXd q = panda_postures()[0];
  EXPECT_LT((pointcal::kinematics::flange_pose(same, q).matrix() - pointcal::kinematics::flange_pose(robot, q).matrix()).norm(), 1e-9);
  EXPECT_THROW(pointcal::kinematics::with_origin_corrections(robot, std::vector<Eigen::Isometry3d>(3)), std::invalid_argument);
  for (int trial = 0; trial < 20; ++trial) {
    std::normal_distribution<double> unit(0.0, 1.0);
    const Eigen::Vector3d a = trial == 0 ? Eigen::Vector3d::UnitZ() : Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized();
    const auto [u, v] = pointcal::kinematics::axis_perpendiculars(a);
    EXPECT_NEAR(u.norm(), 1.0, 1e-12);
    EXPECT_NEAR(u.dot(a), 0.0, 1e-12);
    EXPECT_LT((u.cross(v) - a).norm(), 1e-12);  // right-handed (u, v, a)
  }
}

// The simulated arm: the nominal Panda with `E` on its origins; the problem
// carries the NOMINAL model, as a user's would.
pointcal::test::SimulatedContacts simulate_full(const RobotModel& nominal, const std::vector<Eigen::VectorXd>& postures,
                                                const std::vector<Eigen::Isometry3d>& E, unsigned seed, int placements,
                                                double link_mm, double link_rad) {
  const RobotModel truth = pointcal::kinematics::with_origin_corrections(nominal, E);
  auto sim = pointcal::test::simulate_contacts(truth, Eigen::Vector3d::Zero(), 2e-5, 0.02, 0.05, postures, seed,
                                               {placements, 30, 50.0, 0.35, 2e-3, 2.0});
  sim.problem.robot = nominal;
  sim.problem.tool_tolerance_mm = 5.0;
  sim.problem.link_tolerance_mm = link_mm;
  sim.problem.link_tolerance_rad = link_rad;
  return sim;
}

pointcal::solver::ContactOptions full_options() {
  pointcal::solver::ContactOptions options;
  options.full_model = true;
  return options;
}

pointcal::test::SimulatedContacts simulate_full(const std::vector<Eigen::Isometry3d>& E, unsigned seed, int placements,
                                                double link_mm, double link_rad) {
  return simulate_full(panda(), panda_postures(), E, seed, placements, link_mm, link_rad);
}

// The parameters the data determine, from a solve on an arm as drawn.
std::vector<bool> kept_parameters(const RobotModel& robot, const std::vector<Eigen::VectorXd>& postures) {
  const auto n = static_cast<std::size_t>(robot.joint_count());
  const auto sim = simulate_full(robot, postures, std::vector<Eigen::Isometry3d>(n, Eigen::Isometry3d::Identity()), 1, 3, 0.3, 1e-3);
  const auto result = pointcal::solver::calibrate_contacts(sim.problem, full_options());
  std::vector<bool> kept;
  for (const auto& p : result.link_parameters) kept.push_back(p.sigma.has_value());
  return kept;
}

// A truth in the kept parameters only (the held ones are combinations of
// those kept, so a truth there would be absorbed and not comparable).
std::vector<Eigen::Isometry3d> truth_in(const RobotModel& robot, const std::vector<bool>& kept, std::mt19937& rng,
                                        double mm, double rad) {
  std::normal_distribution<double> unit(0.0, 1.0);
  const RobotModel general = pointcal::kinematics::to_general_chain(robot);
  std::vector<Eigen::Isometry3d> E(static_cast<std::size_t>(robot.joint_count()), Eigen::Isometry3d::Identity());
  for (int i = 0; i < robot.joint_count(); ++i) {
    const auto [u, v] = pointcal::kinematics::axis_perpendiculars(general.joints[static_cast<std::size_t>(i)].axis);
    Eigen::Vector3d w = Eigen::Vector3d::Zero();
    for (int k = 0; k < 5; ++k) {
      if (!kept[static_cast<std::size_t>(5 * i + k)]) continue;
      const double value = (k < 3 ? mm : rad) * unit(rng);
      if (k < 3) E[static_cast<std::size_t>(i)].translation()[k] = value;
      else w += value * (k == 3 ? u : v);
    }
    if (w.norm() > 0) E[static_cast<std::size_t>(i)].linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  }
  return E;
}

TEST(ContactFullModel, HoldsWhatTheDataCannotDetermineAndNamesIt) {
  const auto sim = simulate_full(std::vector<Eigen::Isometry3d>(7, Eigen::Isometry3d::Identity()), 1, 3, 0.3, 1e-3);
  const auto result = pointcal::solver::calibrate_contacts(sim.problem, full_options());
  ASSERT_TRUE(result.converged) << result.status;
  EXPECT_EQ(result.gauges, (std::vector<std::string>{"delta_1", "delta_7"}));
  ASSERT_EQ(result.link_parameters.size(), 35u);
  // Joint 1's origin: every error of it moves all sockets alike (the free sockets absorb it).
  for (int k = 0; k < 5; ++k) {
    EXPECT_FALSE(result.link_parameters[static_cast<std::size_t>(k)].sigma) << result.link_parameters[k].name;
    EXPECT_NE(result.link_parameters[static_cast<std::size_t>(k)].identifiability.find("socket["), std::string::npos);
  }
  int kept = 0;
  for (const auto& p : result.link_parameters) kept += p.sigma.has_value();
  // A revolute chain measured at a point, base and tool free: 4 per joint
  // beyond the first, less what the free ball centre and sockets take.
  EXPECT_GE(kept, 15);
  EXPECT_LE(kept, 24);
  std::printf("kept %d origin errors of 35\n", kept);
}

// Monte Carlo of sigma: truth drawn from the priors (so the posterior sigma is
// the honest one), every kept origin error, offset and ball-centre component.
// Returns err / sigma of each; the first and last offsets are the gauges.
std::vector<double> monte_carlo_z(const RobotModel& robot, const std::vector<Eigen::VectorXd>& postures, int trials) {
  const std::vector<bool> kept = kept_parameters(robot, postures);
  const RobotModel general = pointcal::kinematics::to_general_chain(robot);
  const int n = robot.joint_count();
  std::mt19937 rng(42);
  std::vector<double> z;
  for (int trial = 0; trial < trials; ++trial) {
    const auto E = truth_in(robot, kept, rng, 0.3, 1e-3);
    const auto sim = simulate_full(robot, postures, E, 500 + trial, 3, 0.3, 1e-3);
    const auto result = pointcal::solver::calibrate_contacts(sim.problem, full_options());
    EXPECT_TRUE(result.converged) << "trial " << trial << ": " << result.status;
    EXPECT_EQ(result.gauges, (std::vector<std::string>{"delta_1", "delta_" + std::to_string(n)})) << "trial " << trial;
    if (!result.converged || result.gauges.size() != 2) continue;
    for (int i = 1; i + 1 < n; ++i)
      z.push_back((result.offsets_rad[i] - sim.truth.offsets_rad[i]) / *result.offsets_sigma_rad[i]);
    for (const auto& p : result.link_parameters) {
      EXPECT_EQ(p.sigma.has_value(), kept[static_cast<std::size_t>(5 * p.joint + p.component)]) << p.name;
      if (!p.sigma) continue;
      const Eigen::Isometry3d& T = E[static_cast<std::size_t>(p.joint)];
      const auto [u, v] = pointcal::kinematics::axis_perpendiculars(general.joints[static_cast<std::size_t>(p.joint)].axis);
      const Eigen::AngleAxisd turn(T.linear());
      const double truth = p.component < 3 ? T.translation()[p.component]
                                           : (turn.angle() * turn.axis()).dot(p.component == 3 ? u : v);
      z.push_back((p.value - truth) / *p.sigma);
    }
    // With the last offset held the ball centre takes the true turn about the last axis.
    const Eigen::Isometry3d F = general.T_linkN_flange;
    const Eigen::Vector3d tool_eq = F.inverse() * (Eigen::AngleAxisd(sim.truth.offsets_rad[n - 1], general.joints.back().axis) *
                                                   (F * sim.truth.tool_point_tip_mm));
    for (int c = 0; c < 3; ++c) z.push_back((result.tool_point_tip_mm[c] - tool_eq[c]) / (*result.tool_point_sigma_mm)[c]);
  }
  return z;
}

void expect_honest(const std::vector<double>& z, const char* arm, double rms_low, double rms_high, double share) {
  const pointcal::validation::SigmaCheck c = pointcal::validation::sigma_check(z);
  std::printf("%s: %d errors, RMS err/sigma %.3f, %.1f %% within 3 sigma\n", arm, c.count, c.rms, 100.0 * c.within_3);
  EXPECT_GT(c.rms, rms_low);
  EXPECT_LT(c.rms, rms_high);
  EXPECT_GE(c.within_3, share);
}

TEST(ContactFullModel, MonteCarloSigmaIsHonest) {
  expect_honest(monte_carlo_z(panda(), panda_postures(), 200), "Panda (MDH)", 0.9, 1.1, 0.98);
}

// A URDF chain whose joints turn about y and x (the IRB 120 as ROS-Industrial
// describes it): the tilt directions and the ordered QR are not tied to z axes.
TEST(ContactFullModel, MonteCarloOnAUrdfChainWithOtherAxes) {
  const RobotModel irb = pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/irb120-urdf.yaml");
  std::vector<Eigen::VectorXd> postures(3, Eigen::VectorXd(6));
  postures[0] << 0.3, 0.2, 0.1, 0.5, 0.8, 0.2;
  postures[1] << -0.5, 0.4, -0.2, -0.6, 1.0, -0.4;
  postures[2] << 0.8, -0.1, 0.3, 0.3, -0.7, 0.9;
  expect_honest(monte_carlo_z(irb, postures, 100), "IRB 120 (URDF)", 0.9, 1.1, 0.98);
}

// The README's metric on a placement the fit did not see: the full model
// brings it to the noise, the offsets model cannot.
TEST(ContactFullModel, APlacementItDidNotSeeAgreesAsOffsetsCannot) {
  std::mt19937 rng(9);
  std::vector<Eigen::Isometry3d> E;
  for (int i = 0; i < 7; ++i) E.push_back(random_correction(rng, 0.3, 1e-3));  // every component, held ones too
  const auto sim = simulate_full(E, 77, 4, 0.3, 1e-3);
  auto train = sim.problem;  // placements 0-2; placement 3 held out
  train.records.clear();
  train.socket_names.resize(6);
  train.distances.resize(3);
  std::vector<pointcal::solver::ContactRecord> held;
  for (const auto& r : sim.problem.records) (r.socket < 6 ? train.records : held).push_back(r);
  const auto full = pointcal::solver::calibrate_contacts(train, full_options());
  const auto offsets = pointcal::solver::calibrate_contacts(train);
  ASSERT_TRUE(full.converged && offsets.converged);
  auto consistency = [&](const pointcal::solver::ContactResult& r) {
    const RobotModel model = pointcal::solver::calibrated_model(train.robot, r);
    std::map<int, std::vector<Eigen::Vector3d>> balls;
    for (const auto& rec : held)
      balls[rec.socket].push_back(pointcal::kinematics::flange_pose(model, rec.joints_q_rad, r.offsets_rad) * r.tool_point_tip_mm);
    double sum = 0;
    int count = 0;
    for (auto& [s, list] : balls) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& b : list) mean += b / static_cast<double>(list.size());
      for (const auto& b : list) sum += (b - mean).norm(), ++count;
    }
    return sum / count;
  };
  const double c_full = consistency(full), c_offsets = consistency(offsets);
  std::printf("held-out consistency: full %.4f mm, offsets %.4f mm (ball play 0.02 mm per axis)\n", c_full, c_offsets);
  EXPECT_LT(c_full, 0.06);              // ~ the noise: 1.6 x 0.02 mm is the mean distance of pure play
  EXPECT_GT(c_offsets, 2.0 * c_full);   // offsets alone cannot explain link errors
  EXPECT_NEAR(full.reduced_chi2, 1.0, 0.25);
}

#ifdef POINTCAL_HAVE_KDL_PARSER
// The largest distance (mm) over `trials` random readings between the origin
// of `link` in `urdf` (by KDL) and the calibrated model's ball.
double kdl_ball_gap(const std::string& urdf, const RobotModel& robot, const std::string& link,
                    const pointcal::solver::ContactResult& result, std::mt19937& rng, int trials) {
  KDL::Tree tree;
  EXPECT_TRUE(kdl_parser::treeFromString(urdf, tree));
  KDL::Chain chain;
  EXPECT_TRUE(tree.getChain(robot.urdf->base_link, link, chain)) << link;
  KDL::ChainFkSolverPos_recursive fk(chain);
  const RobotModel model = pointcal::solver::calibrated_model(robot, result);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  const int n = robot.joint_count();
  double worst = 0.0;
  for (int trial = 0; trial < trials; ++trial) {
    Eigen::VectorXd q(n);
    KDL::JntArray jq(static_cast<unsigned>(n));
    for (int i = 0; i < n; ++i) jq(static_cast<unsigned>(i)) = q[i] = angle(rng);
    KDL::Frame frame;
    if (fk.JntToCart(jq, frame) < 0) return 1e9;
    const Eigen::Vector3d kdl_mm(frame.p.x() * 1000.0, frame.p.y() * 1000.0, frame.p.z() * 1000.0);
    const Eigen::Vector3d ball = pointcal::kinematics::flange_pose(model, q, result.offsets_rad) * result.tool_point_tip_mm;
    worst = std::max(worst, (kdl_mm - ball).norm());
  }
  return worst;
}

// calibrated.urdf of a full-model result, read back by kdl_parser: its FK to
// the tip link with the raw readings is the calibrated model's ball.
TEST(ContactFullModel, CalibratedUrdfReadByKdlIsTheCalibratedModel) {
  const RobotModel robot = pointcal::datasets::load_robot_file(POINTCAL_SOURCE_DIR "/data/robots/irb120-urdf.yaml");
  std::mt19937 rng(5);
  pointcal::solver::ContactResult result;
  result.offsets_rad = Eigen::VectorXd::Zero(6);
  for (int i = 0; i < 6; ++i) {
    result.origin_corrections.push_back(random_correction(rng, 0.5, 3e-3));
    result.offsets_rad[i] = 0.01 * (i + 1) - 0.03;
  }
  result.link_parameters.resize(1);  // marks a full-model result for calibrated_model
  result.tool_point_tip_mm = Eigen::Vector3d(1.5, -2.0, 30.0);
  const std::string text = pointcal::datasets::calibrated_urdf_of(robot, result.offsets_rad, result.origin_corrections,
                                                                  result.tool_point_tip_mm);
  EXPECT_LT(kdl_ball_gap(text, robot, robot.urdf->tip_link, result, rng, 100), 1e-9);
  // A tip link moved by a revolute joint has no fixed origin to take the
  // ball centre: a fixed joint to a new link <tip>_ball carries it.
  const RobotModel moving = pointcal::datasets::read_urdf_robot(robot.urdf->file, robot.urdf->base_link, "link_6");
  const std::string added = pointcal::datasets::calibrated_urdf_of(moving, result.offsets_rad, result.origin_corrections,
                                                                   result.tool_point_tip_mm);
  EXPECT_LT(kdl_ball_gap(added, moving, pointcal::datasets::ball_link_name(moving), result, rng, 20), 1e-9);
}
#endif

}  // namespace
