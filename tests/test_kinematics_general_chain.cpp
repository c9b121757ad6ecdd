// The general serial chain (DhConvention::general, what a URDF describes):
// FK against orocos KDL built joint by joint as kdl_parser builds a URDF
// joint, against the DH tables it is converted from and to, its geometric
// Jacobian against finite differences, its Jet derivatives against finite
// differences, and IK (closed form where the converted chain allows it).
#include <gtest/gtest.h>

#include <ceres/jet.h>

#include <cmath>
#include <random>

#include "kdl_chain.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/inverse_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "test_robots.hpp"

#ifdef POINTCAL_HAVE_KDL
#include <kdl/chainfksolverpos_recursive.hpp>
#endif

using namespace pointcal::kinematics;

namespace {

Eigen::Matrix3d random_rotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized().toRotationMatrix();
}

/// A 6-joint chain with arbitrary origins (up to 300 mm, any rotation), axes
/// not along any frame axis, a theta_offset and a rotated base and tool.
RobotModel random_chain(unsigned seed, int joints = 6) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> length(-300.0, 300.0), angle(-1.0, 1.0);
  std::normal_distribution<double> n(0.0, 1.0);
  RobotModel r;
  r.name = "random chain " + std::to_string(seed);
  r.convention = DhConvention::general;
  for (int i = 0; i < joints; ++i) {
    JointDh j;
    j.origin_rotation = random_rotation(rng);
    j.origin_translation_mm = Eigen::Vector3d(length(rng), length(rng), length(rng));
    j.axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    j.theta_offset_rad = angle(rng);
    j.min_rad = -3.0;
    j.max_rad = 3.0;
    r.joints.push_back(j);
  }
  r.T_base_link0.linear() = random_rotation(rng);
  r.T_base_link0.translation() = Eigen::Vector3d(length(rng), length(rng), length(rng));
  r.T_linkN_flange.linear() = random_rotation(rng);
  r.T_linkN_flange.translation() = Eigen::Vector3d(length(rng), length(rng), length(rng));
  r.validate();
  return r;
}

Eigen::VectorXd random_joints(const RobotModel& r, std::mt19937& rng) {
  Eigen::VectorXd q(r.joint_count());
  for (int i = 0; i < q.size(); ++i) {
    const JointDh& j = r.joints[static_cast<std::size_t>(i)];
    q[i] = std::uniform_real_distribution<double>(j.min_rad, j.max_rad)(rng);
  }
  return q;
}

double rotation_angle(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

void expect_same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b, double mm, double rad,
                      const std::string& what) {
  EXPECT_LE((a.translation() - b.translation()).norm(), mm) << what;
  EXPECT_LE(rotation_angle(a.linear().transpose() * b.linear()), rad) << what;
}

}  // namespace

#ifdef POINTCAL_HAVE_KDL
TEST(GeneralChain, ForwardKinematicsMatchesKdlAtRandomJoints) {
  for (unsigned seed : {1u, 2u, 3u}) {
    const RobotModel r = random_chain(seed);
    const KDL::Chain chain = pointcal::test::to_kdl_chain(r);
    KDL::ChainFkSolverPos_recursive solver(chain);
    std::mt19937 rng(seed + 100);
    for (int k = 0; k < 200; ++k) {
      const Eigen::VectorXd q = random_joints(r, rng);
      KDL::JntArray jq(static_cast<unsigned>(q.size()));
      for (int i = 0; i < q.size(); ++i) jq(static_cast<unsigned>(i)) = q[i];
      KDL::Frame f;
      ASSERT_GE(solver.JntToCart(jq, f), 0);
      Eigen::Isometry3d T_kdl = Eigen::Isometry3d::Identity();
      for (int a = 0; a < 3; ++a) {
        T_kdl.translation()[a] = f.p(a);
        for (int b = 0; b < 3; ++b) T_kdl.linear()(a, b) = f.M(a, b);
      }
      expect_same_pose(flange_pose(r, q), T_kdl, 1e-9, 1e-12, r.name);
    }
  }
}
#endif

TEST(GeneralChain, DhTablesRewrittenAsGeneralChainsKeepTheirForwardKinematics) {
  for (const RobotModel& dh : {pointcal::test::irb120(), pointcal::test::ur5(), pointcal::test::puma560_mdh()}) {
    const RobotModel general = to_general_chain(dh);
    ASSERT_EQ(general.convention, DhConvention::general);
    general.validate();
    std::mt19937 rng(7);
    for (int k = 0; k < 200; ++k) {
      const Eigen::VectorXd q = random_joints(dh, rng);
      expect_same_pose(flange_pose(general, q), flange_pose(dh, q), 1e-9, 1e-12, dh.name);
    }
  }
}

TEST(GeneralChain, StandardDhOfAGeneralChainHasItsForwardKinematics) {
  // Random axes (skew), and arms whose axes are parallel or intersect (the
  // degenerate common normals) written as general chains.
  std::vector<RobotModel> chains = {random_chain(4), random_chain(5), random_chain(6, 7)};
  for (const RobotModel& dh : {pointcal::test::irb120(), pointcal::test::ur5(), pointcal::test::puma560_mdh()}) {
    chains.push_back(to_general_chain(dh));
  }
  for (const RobotModel& general : chains) {
    const RobotModel dh = to_standard_dh(general);
    ASSERT_EQ(dh.convention, DhConvention::standard);
    dh.validate();
    std::mt19937 rng(8);
    for (int k = 0; k < 200; ++k) {
      const Eigen::VectorXd q = random_joints(general, rng);
      expect_same_pose(flange_pose(dh, q), flange_pose(general, q), 1e-9, 1e-12, general.name);
      // Each joint turns the same way: the Jacobians agree column by column.
      EXPECT_LE((geometric_jacobian(dh, q) - geometric_jacobian(general, q)).norm(), 1e-9) << general.name;
    }
  }
}

TEST(GeneralChain, GeometricJacobianMatchesFiniteDifferences) {
  const RobotModel r = random_chain(9);
  std::mt19937 rng(10);
  constexpr double h = 1e-6;
  for (int k = 0; k < 20; ++k) {
    const Eigen::VectorXd q = random_joints(r, rng);
    const Matrix6X J = geometric_jacobian(r, q);
    const Eigen::Isometry3d T0 = flange_pose(r, q);
    for (int i = 0; i < q.size(); ++i) {
      Eigen::VectorXd plus = q, minus = q;
      plus[i] += h;
      minus[i] -= h;
      const Eigen::Isometry3d Tp = flange_pose(r, plus), Tm = flange_pose(r, minus);
      const Eigen::Vector3d v = (Tp.translation() - Tm.translation()) / (2 * h);
      // Angular velocity: the rotation vector of R(q+h) R(q-h)^T over 2h.
      const Eigen::Vector3d w = rotation_vector(Tp.linear() * Tm.linear().transpose()) / (2 * h);
      EXPECT_LE((J.col(i).head<3>() - v).norm(), 1e-5 * std::max(1.0, v.norm())) << "joint " << i + 1;
      EXPECT_LE((J.col(i).tail<3>() - w).norm(), 1e-8) << "joint " << i + 1;
    }
    (void)T0;
  }
}

TEST(GeneralChain, JetDerivativesMatchFiniteDifferences) {
  using Jet = ceres::Jet<double, 6>;
  const RobotModel r = random_chain(11);
  std::mt19937 rng(12);
  const Eigen::VectorXd q = random_joints(r, rng);
  std::vector<Jet> joints(6);
  for (int i = 0; i < 6; ++i) joints[static_cast<std::size_t>(i)] = Jet(q[i], i);
  const Isometry3<Jet> T = flange_pose<Jet>(r, std::span<const Jet>(joints));
  const Eigen::Isometry3d T0 = flange_pose(r, q);
  constexpr double h = 1e-5;
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 4; ++b) EXPECT_NEAR(T.matrix()(a, b).a, T0.matrix()(a, b), 1e-12);
  }
  for (int i = 0; i < 6; ++i) {
    Eigen::VectorXd plus = q, minus = q;
    plus[i] += h;
    minus[i] -= h;
    const Eigen::Matrix4d dT = (flange_pose(r, plus).matrix() - flange_pose(r, minus).matrix()) / (2 * h);
    for (int a = 0; a < 3; ++a) {
      for (int b = 0; b < 3; ++b) EXPECT_NEAR(T.linear()(a, b).v[i], dT(a, b), 1e-8) << "R(" << a << "," << b << ")";
      EXPECT_NEAR(T.translation()(a).v[i], dT(a, 3), 1e-5) << "p(" << a << ")";
    }
  }
}

TEST(GeneralChain, ClosedFormIkServesAGeneralChainOfAnIrb120) {
  const RobotModel general = to_general_chain(pointcal::test::irb120());
  ASSERT_TRUE(has_closed_form_ik(general));
  EXPECT_FALSE(has_closed_form_ik(random_chain(13)));
  std::mt19937 rng(14);
  const Eigen::VectorXd delta = Eigen::VectorXd::Zero(6);
  for (int k = 0; k < 200; ++k) {
    const Eigen::VectorXd truth = random_joints(general, rng);
    const auto solutions = inverse_kinematics(general, flange_pose(general, truth), delta, Eigen::VectorXd::Zero(6));
    bool found = false;
    for (const Eigen::VectorXd& s : solutions) found = found || (s - truth).cwiseAbs().maxCoeff() < 1e-6;
    EXPECT_TRUE(found) << "pose " << k;
  }
}

TEST(GeneralChain, NumericIkReachesPosesOfASkewChainFromANearbyStart) {
  const RobotModel r = random_chain(15);
  std::mt19937 rng(16);
  std::normal_distribution<double> n(0.0, 0.1);
  const Eigen::VectorXd delta = Eigen::VectorXd::Zero(6);
  for (int k = 0; k < 50; ++k) {
    const Eigen::VectorXd truth = random_joints(r, rng);
    Eigen::VectorXd seed = truth;
    for (int i = 0; i < 6; ++i) seed[i] += n(rng);  // a start 0.1 rad (1 sigma) per joint away
    const auto solution = nearest_inverse_kinematics(r, flange_pose(r, truth), delta, seed);
    ASSERT_TRUE(solution.has_value()) << "pose " << k;
    expect_same_pose(flange_pose(r, *solution), flange_pose(r, truth), 1e-6, 1e-8, "pose " + std::to_string(k));
  }
}

TEST(GeneralChain, ValidateRejectsANonUnitAxisAndAnImproperOrigin) {
  RobotModel r = random_chain(17);
  r.joints[2].axis *= 1.01;
  EXPECT_THROW(r.validate(), std::invalid_argument);
  r = random_chain(17);
  r.joints[3].origin_rotation(0, 0) *= -1.0;
  EXPECT_THROW(r.validate(), std::invalid_argument);
}
