#pragma once
// Test and benchmark support (tests/support/): aligned records generated directly from a TRUE world (true
// joint offsets, true fixture pose, true PSD geometry, true laser mount),
// independent of the solver. For each pose the true flange pose is the closed
// form of target_geometry (true laser on the true ideal line), the true joint
// angles come from a damped Newton IK on the true arm, the chain is checked
// with trace_chain to cross every PSD centre, and only then are the readings
// made noisy: the controller reports q = theta - delta_true - e_joint and the
// PSDs report the true crossing plus e_psd.
#include <cmath>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "pointcal/kinematics/transform.hpp"
#include "pointcal/records/record.hpp"
#include "cell_builder.hpp"
#include "test_robots.hpp"

namespace pointcal::test {

/// What the simulator would hide from the pipeline.
struct TrueWorld {
  kinematics::RobotModel robot;        ///< the nominal arm; the truth adds delta_rad
  Eigen::VectorXd delta_rad;           ///< true zero offsets
  Eigen::Isometry3d T_base_fixture;    ///< true fixture pose
  kinematics::Fixture fixture;         ///< true PSD frames (electrical centres, normals)
  kinematics::LaserBeam laser;         ///< true mount
};

/// One pose to align: target, laser distance before chain[0], roll about the
/// beam, and for a one-PSD chain the beam direction in the fixture frame.
struct PoseSpec {
  std::string target;
  double distance_mm = 150;
  double roll_rad = 0;
  std::optional<Eigen::Vector3d> direction_fixture;
};

/// `per_target[k]` poses on target k of `fixture`: distances uniform in
/// [100, 250] mm, rolls uniform in [-roll_max, roll_max], and for one-PSD
/// chains directions in a cone of `cone_rad` about fixture -z.
inline std::vector<PoseSpec> random_pose_specs(const kinematics::Fixture& fixture, const std::vector<int>& per_target,
                                               unsigned seed, double roll_max_rad = 1.4, double cone_rad = 0.45) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> distance(100, 250), roll(-roll_max_rad, roll_max_rad),
      polar(0.15, cone_rad), azimuth(-M_PI, M_PI);
  std::vector<PoseSpec> specs;
  for (std::size_t k = 0; k < fixture.targets.size() && k < per_target.size(); ++k) {
    for (int i = 0; i < per_target[k]; ++i) {
      PoseSpec s;
      s.target = fixture.targets[k].id;
      s.distance_mm = distance(rng);
      s.roll_rad = roll(rng);
      if (fixture.targets[k].chain.size() == 1) {
        const double a = polar(rng), b = azimuth(rng);
        s.direction_fixture = Eigen::Vector3d(std::sin(a) * std::cos(b), std::sin(a) * std::sin(b), -std::cos(a));
      }
      specs.push_back(s);
    }
  }
  return specs;
}

/// Damped Newton on the flange pose from `seed`: joints (= q + delta) with
/// flange_pose(robot, joints) == T_goal, or nullopt. Test support only.
inline std::optional<Eigen::VectorXd> solve_pose(const kinematics::RobotModel& robot, const Eigen::Isometry3d& T_goal,
                                                 Eigen::VectorXd joints) {
  for (int it = 0; it < 200; ++it) {
    const Eigen::Isometry3d T = kinematics::flange_pose(robot, joints);
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = T_goal.translation() - T.translation();
    e.tail<3>() = kinematics::rotation_vector(T_goal.linear() * T.linear().transpose());
    if (e.head<3>().norm() < 1e-10 && e.tail<3>().norm() < 1e-13) return joints;
    const kinematics::Matrix6X J = kinematics::geometric_jacobian(robot, joints);
    const double lambda2 = it < 20 ? 1e-2 : 1e-8;
    const Eigen::Matrix<double, 6, 6> A = J * J.transpose() + lambda2 * Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::VectorXd step = J.transpose() * A.ldlt().solve(e);
    if (step.norm() > 0.3) step *= 0.3 / step.norm();
    joints += step;
  }
  return std::nullopt;
}

/// Noise of the generated session.
struct GeneratorNoise {
  double joint_rad = 1e-5;   ///< 1-sigma of each reported joint reading
  double psd_mm = 0.002;     ///< 1-sigma of each PSD coordinate
  double landing_rad = 0.0;  ///< 1-sigma of where the arm really lands about the aligned pose
};

/// The true crossings of `target` at true joint angles `theta` (= q + delta).
inline int true_crossings(const TrueWorld& world, const kinematics::Target& target, const Eigen::VectorXd& theta,
                          std::vector<Eigen::Vector2d>& readings) {
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(world.robot, theta);
  kinematics::Ray<double> ray{T_base_flange * world.laser.origin_flange_mm,
                              T_base_flange.linear() * world.laser.direction_flange.normalized()};
  std::vector<Eigen::Isometry3d> T_base_psd;
  for (const auto& id : target.chain)
    T_base_psd.push_back(world.T_base_fixture * world.fixture.psds[world.fixture.psd_index(id)].T_fixture_psd);
  readings.assign(target.chain.size(), Eigen::Vector2d::Zero());
  std::vector<Eigen::Vector3d> points(target.chain.size());
  return kinematics::trace_chain<double>(ray, T_base_psd, readings, points);
}

/// Aligned, noisy records of `specs` in `world`, record ids 0, 1, ...
/// Throws when a pose is unreachable or the chain is not met exactly. The
/// inverse kinematics starts from `start_theta`, by default a posture
/// pointing the IRB 120's flange down in front of its base (other arms pass
/// their own).
inline std::vector<records::Record> aligned_records(const TrueWorld& world, const std::vector<PoseSpec>& specs,
                                                  const GeneratorNoise& noise, unsigned seed,
                                                  std::vector<Eigen::VectorXd>* true_theta = nullptr,
                                                  std::optional<Eigen::VectorXd> start_theta = std::nullopt) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  const int n = world.robot.joint_count();
  Eigen::VectorXd seed_theta = Eigen::VectorXd::Zero(n);
  if (n == 6) seed_theta << 0.0, 0.3, 0.2, 0.0, 1.0, 0.0;
  if (start_theta) seed_theta = *start_theta;
  std::vector<records::Record> records;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const PoseSpec& spec = specs[i];
    const int t = world.fixture.target_index(spec.target);
    if (t < 0) throw std::invalid_argument("unknown target " + spec.target);
    const kinematics::Target& target = world.fixture.targets[t];
    const kinematics::Ray<double> line_fixture =
        kinematics::ideal_beam_fixture(world.fixture, target, spec.direction_fixture);
    const kinematics::Ray<double> line_base{world.T_base_fixture * line_fixture.origin,
                                            world.T_base_fixture.linear() * line_fixture.direction};
    const Eigen::Isometry3d T_goal =
        kinematics::flange_pose_on_line(world.laser, line_base, spec.distance_mm, spec.roll_rad);
    std::optional<Eigen::VectorXd> theta = solve_pose(world.robot, T_goal, seed_theta);
    if (!theta) throw std::runtime_error("aligned_records: pose " + std::to_string(i) + " unreachable");
    std::vector<Eigen::Vector2d> crossings;
    if (true_crossings(world, target, *theta, crossings) != static_cast<int>(target.chain.size()))
      throw std::runtime_error("aligned_records: chain not traced at pose " + std::to_string(i));
    for (const auto& c : crossings)
      if (c.norm() > 1e-7) throw std::runtime_error("aligned_records: pose " + std::to_string(i) + " not aligned");
    Eigen::VectorXd landed = *theta;
    for (int j = 0; j < n; ++j) landed[j] += noise.landing_rad * unit(rng);
    true_crossings(world, target, landed, crossings);
    records::Record r;
    r.id = static_cast<int>(i);
    r.target = spec.target;
    r.joints.resize(n);
    for (int j = 0; j < n; ++j) r.joints[j] = landed[j] - world.delta_rad[j] - noise.joint_rad * unit(rng);
    for (std::size_t k = 0; k < target.chain.size(); ++k) {
      records::PsdReading reading;
      reading.x_mm = crossings[k].x() + noise.psd_mm * unit(rng);
      reading.y_mm = crossings[k].y() + noise.psd_mm * unit(rng);
      reading.intensity = 1.0;
      r.psd[target.chain[k]] = reading;
    }
    if (true_theta) true_theta->push_back(landed);
    records.push_back(r);
  }
  return records;
}

/// `drawing` with each PSD's electrical centre moved in its plane and its
/// normal tilted, each coordinate drawn from N(0, its tolerance) (seeded).
inline kinematics::Fixture perturbed_fixture(const kinematics::Fixture& drawing, unsigned seed, double scale = 1.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  kinematics::Fixture f = drawing;
  for (auto& psd : f.psds) {
    if (!psd.tolerance) continue;
    const double p = scale * psd.tolerance->position_mm, a = scale * psd.tolerance->angle_rad;
    Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
    D.translation() = Eigen::Vector3d(p * unit(rng), p * unit(rng), 0);
    D.linear() = (Eigen::AngleAxisd(a * unit(rng), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(a * unit(rng), Eigen::Vector3d::UnitY())).toRotationMatrix();
    psd.T_fixture_psd = psd.T_fixture_psd * D;
  }
  return f;
}

/// The default cell (IRB 120, V fixture, default laser) with true offsets
/// drawn uniformly in +-2 mrad (seeded); geometry as drawn.
inline TrueWorld default_world(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> offset(-2e-3, 2e-3);
  TrueWorld w{irb120(), Eigen::VectorXd::Zero(6), default_T_base_fixture(), dual_psd_fixture(), default_laser()};
  for (int i = 0; i < 6; ++i) w.delta_rad[i] = offset(rng);
  return w;
}

}  // namespace pointcal::test
