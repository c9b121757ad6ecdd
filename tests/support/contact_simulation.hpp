#pragma once
// A simulated contact (ball-in-socket) session for the tests: a known arm
// with known zero offsets and ball centre, sockets at known points (pairs a
// known distance apart, one pair per placement), postures drawn at random
// around a posture that puts the ball in the socket and pulled onto the
// socket by Newton steps on the TRUE model (finite-difference Jacobian, not
// the solver's), then the ball's play and the joint reading noise added.
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/contact_calibration.hpp"

namespace pointcal::test {

struct ContactTruth {
  Eigen::VectorXd offsets_rad;
  Eigen::Vector3d tool_point_tip_mm;
  std::vector<Eigen::Vector3d> sockets_base_mm;
};

struct SimulatedContacts {
  solver::ContactProblem problem;
  ContactTruth truth;
};

// The ball on the true model at joint angles theta (theta = reading + delta).
inline Eigen::Vector3d true_ball(const kinematics::RobotModel& robot, const Eigen::VectorXd& theta,
                                 const Eigen::Vector3d& tool_tip_mm) {
  return kinematics::flange_pose(robot, theta) * tool_tip_mm;
}

// Joint angles near `theta` that put the true ball at `target` (min-norm Newton).
inline Eigen::VectorXd pull_onto(const kinematics::RobotModel& robot, Eigen::VectorXd theta,
                                 const Eigen::Vector3d& tool_tip_mm, const Eigen::Vector3d& target) {
  for (int it = 0; it < 50; ++it) {
    const Eigen::Vector3d error = target - true_ball(robot, theta, tool_tip_mm);
    if (error.norm() < 1e-10) break;
    Eigen::MatrixXd J(3, theta.size());
    for (Eigen::Index i = 0; i < theta.size(); ++i) {
      Eigen::VectorXd plus = theta, minus = theta;
      plus[i] += 1e-6;
      minus[i] -= 1e-6;
      J.col(i) = (true_ball(robot, plus, tool_tip_mm) - true_ball(robot, minus, tool_tip_mm)) / 2e-6;
    }
    theta += J.transpose() * (J * J.transpose()).ldlt().solve(error);
  }
  return theta;
}

struct ContactSimulationOptions {
  int placements = 3;
  int postures_per_socket = 30;
  double socket_distance_mm = 50.0;
  double spread_rad = 0.3;         // 1-sigma of the posture draws about the placement's posture
  double offset_sigma_rad = 2e-3;  // true offsets drawn with this 1-sigma
  double tool_sigma_mm = 2.0;      // true ball centre about the nominal
};

/// `base_postures` picks each placement's central reading (cycled).
inline SimulatedContacts simulate_contacts(const kinematics::RobotModel& robot, const Eigen::Vector3d& tool_nominal_mm,
                                           double joint_noise_rad, double contact_noise_mm, double distance_sigma_mm,
                                           const std::vector<Eigen::VectorXd>& base_postures, unsigned seed,
                                           const ContactSimulationOptions& o = {}) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> unit(0.0, 1.0);
  const int n = robot.joint_count();
  SimulatedContacts sim;
  sim.truth.offsets_rad = Eigen::VectorXd(n);
  for (int i = 0; i < n; ++i) sim.truth.offsets_rad[i] = o.offset_sigma_rad * unit(rng);
  sim.truth.tool_point_tip_mm = tool_nominal_mm + o.tool_sigma_mm * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
  solver::ContactProblem& p = sim.problem;
  p.robot = robot;
  p.tool_point_tip_mm = tool_nominal_mm;
  p.joint_noise_rad = joint_noise_rad;
  p.contact_noise_mm = contact_noise_mm;
  p.distance_sigma_mm = distance_sigma_mm;
  int id = 0;
  for (int placement = 0; placement < o.placements; ++placement) {
    const Eigen::VectorXd theta0 = base_postures[placement % base_postures.size()] + sim.truth.offsets_rad;
    const Eigen::Vector3d s0 = true_ball(robot, theta0, sim.truth.tool_point_tip_mm);
    const double heading = 6.283185307179586 * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
    const double length = o.socket_distance_mm + distance_sigma_mm * unit(rng);  // the block as printed
    const Eigen::Vector3d s1 = s0 + length * Eigen::Vector3d(std::cos(heading), std::sin(heading), 0.0);
    const int first = static_cast<int>(p.socket_names.size());
    for (int k = 0; k < 2; ++k) {
      p.socket_names.push_back("p" + std::to_string(placement) + "." + std::to_string(k));
      sim.truth.sockets_base_mm.push_back(k == 0 ? s0 : s1);
    }
    p.distances.push_back({first, first + 1, o.socket_distance_mm});
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector3d socket = sim.truth.sockets_base_mm[first + k];
      for (int r = 0; r < o.postures_per_socket; ++r) {
        Eigen::VectorXd theta;
        // A draw the Newton steps cannot pull onto the socket (near a
        // singularity, out of reach) is drawn again: a posture of this
        // session must put the ball there.
        for (int attempt = 0;; ++attempt) {
          theta = theta0;
          for (int i = 0; i < n; ++i) theta[i] += o.spread_rad * unit(rng);
          const Eigen::Vector3d play = contact_noise_mm * Eigen::Vector3d(unit(rng), unit(rng), unit(rng));
          theta = pull_onto(robot, theta, sim.truth.tool_point_tip_mm, socket + play);
          if ((true_ball(robot, theta, sim.truth.tool_point_tip_mm) - socket - play).norm() < 1e-6) break;
          if (attempt == 50) throw std::runtime_error("simulate_contacts: no posture reaches socket " + p.socket_names[first + k]);
        }
        Eigen::VectorXd reading = theta - sim.truth.offsets_rad;
        for (int i = 0; i < n; ++i) reading[i] += joint_noise_rad * unit(rng);
        p.records.push_back({id++, first + k, reading});
      }
    }
  }
  return sim;
}

}  // namespace pointcal::test
