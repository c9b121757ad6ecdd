#pragma once
/// Contact (ball-in-socket) calibration, `--model offsets` (CONTRACT.md §5b,
/// issue 19): every record is a posture with the ball in one fixed socket.
///
/// Unknowns: the joint zero offsets delta (rad), the ball centre c in the tip
/// frame (the robot model's `flange`, mm; estimated with a prior of
/// `tool_tolerance_mm` per axis, exact when absent) and every socket's
/// position s_k in the base frame (mm, no prior).
///
/// Residuals (all whitened, so the solution is the maximum-likelihood one
/// under the stated noise):
///  - per record r with the ball in socket k: e_r = s_k - T_base_flange(q_r + delta) c
///    (3 rows, base frame), weighted by the errors-in-variables covariance
///    C_r = sigma_c^2 I + sigma_q^2 J_r J_r^T, where J_r = d(ball)/d(theta) at
///    the estimate (3 x n), sigma_q the joint reading noise and sigma_c the
///    ball's play in the socket; C_r is recomputed at the estimate between
///    passes, as the PSD records' whitening is (calibration.cpp);
///  - per known distance: (|s_a - s_b| - L) / sigma_L, a residual with a stated
///    sigma (the block's manufacturing tolerance, default 0.05 mm) rather
///    than a hard constraint, so a block printed 0.1 mm off shows up in the
///    distance errors and chi2 instead of bending the offsets without limit;
///  - the ball-centre prior (c - c_nominal) / tool_tolerance_mm (3 rows).
///
/// Identifiability: the SVD of the column-scaled whitened Jacobian of the
/// records and distances alone (priors excluded, as for the PSD solve). Each
/// null direction is a gauge: the free offset with the largest component
/// in it is held at 0 and named, with its partners. Structurally, delta_1
/// (a turn about the base z axis moves every socket the same way, and the
/// unknown sockets absorb it) and, with the ball centre free, delta_N (a turn
/// about the last axis moves the ball centre in the tip frame) are gauges on
/// any arm whose first and last joints are revolute about fixed axes.
///
/// Sigma: the inverse of the whitened normal matrix at the solution (a
/// priori noise; `reduced_chi2` says whether that noise fits: far above 1
/// means the model or the noise figures do not explain the data).

#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/solver/link_errors.hpp"

namespace pointcal::solver {

/// One posture: the ball in socket `socket` at joint readings `joints_q_rad`.
struct ContactRecord {
  int record_id = 0;
  int socket = 0;               ///< index into ContactProblem::socket_names
  Eigen::VectorXd joints_q_rad;  ///< readings q, one per joint
};

/// A known centre-to-centre distance between sockets a and b (indices), mm.
struct ContactDistance {
  int socket_a = 0;
  int socket_b = 0;
  double distance_mm = 0.0;
};

struct ContactProblem {
  kinematics::RobotModel robot;  ///< nominal kinematics; the tip frame is its flange
  Eigen::Vector3d tool_point_tip_mm = Eigen::Vector3d::Zero();  ///< nominal ball centre
  std::optional<double> tool_tolerance_mm;  ///< prior 1-sigma per axis; absent: exact
  std::vector<std::string> socket_names;
  /// Per socket its placement (the block it belongs to), or empty: unknown.
  std::vector<std::string> socket_groups;
  std::vector<ContactRecord> records;
  std::vector<ContactDistance> distances;
  double joint_noise_rad = 1.0e-4;      ///< 1-sigma per joint reading, > 0 or 0
  double contact_noise_mm = 0.05;       ///< ball play in the socket, 1-sigma per axis, > 0
  double distance_sigma_mm = 0.05;      ///< 1-sigma of every known distance, > 0
  /// `--model full` only: 1-sigma priors of each joint origin's error, per
  /// translation component (mm) and per tilt of the axis (rad); absent: no
  /// prior (the data alone decide, the parameters they cannot determine held).
  std::optional<double> link_tolerance_mm;
  std::optional<double> link_tolerance_rad;
};

struct ContactOptions {
  std::vector<int> fixed_joints;  ///< 0-based joints held at 0 besides the gauges found
  int weight_updates = 2;         ///< whitening recomputed at the estimate this many times (>= 1)
  int max_iterations = 100;       ///< Levenberg-Marquardt iterations per pass
  double null_tolerance = 1e-8;   ///< relative singular value below which a direction is null
  double weak_tolerance = 1e-4;   ///< relative singular value below which it is reported weak
  /// `--model full`: besides the offsets, every joint origin's error (three
  /// translations and two tilts of the axis, in that joint's frame), the ones
  /// the data determine (see select_full_model in the source) free.
  bool full_model = false;
  /// Full model: a parameter whose scaled data-Jacobian column lies within
  /// this (relative) distance of the span of the columns kept before it is
  /// not determined by the data and held at 0.
  double dependence_tolerance = 1e-6;
};

/// How well one socket's postures agree at the solution.
struct SocketScatter {
  std::string socket;
  int records = 0;
  Eigen::Vector3d position_base_mm = Eigen::Vector3d::Zero();  ///< estimated s_k
  std::optional<Eigen::Vector3d> position_sigma_mm;            ///< per axis
  double mean_distance_mm = 0.0;  ///< mean |ball - mean of the socket's balls| (the README metric)
  double rms_residual_mm = 0.0;   ///< RMS of |ball - s_k|
};

struct DistanceError {
  std::string socket_a, socket_b;
  double nominal_mm = 0.0;
  double estimated_mm = 0.0;  ///< |s_a - s_b| at the solution
};

struct ContactResult {
  bool converged = false;
  std::string status;
  int iterations = 0;
  Eigen::VectorXd offsets_rad;                           ///< 0 where held
  std::vector<std::optional<double>> offsets_sigma_rad;  ///< nullopt where held
  std::vector<bool> identifiable;
  std::vector<std::string> identifiability;  ///< per joint, in words
  std::vector<std::string> gauges;           ///< offsets held because the SVD found them null
  Eigen::Vector3d tool_point_tip_mm = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> tool_point_sigma_mm;  ///< absent when the ball centre is exact
  std::vector<SocketScatter> sockets;
  std::vector<DistanceError> distances;
  std::vector<Eigen::Vector3d> record_residuals_mm;  ///< ball - s_k per record, base frame
  std::vector<double> record_chi2;                   ///< per record |W (s_k - ball)|^2 (3 coordinates)
  double residual_rms_mm = 0.0;  ///< RMS over records of |ball - s_k|
  double chi2 = 0.0;             ///< whitened, data and priors
  int dof = 0;
  double reduced_chi2 = 0.0;
  std::vector<std::string> parameter_names;  ///< free parameters, columns of the covariance
  Eigen::MatrixXd covariance;                ///< of the free parameters
  Eigen::VectorXd singular_values;           ///< column-scaled whitened data Jacobian, descending
  std::vector<std::string> warnings;
  /// Full model only (empty otherwise): every joint origin's five errors.
  std::vector<LinkParameter> link_parameters;
  /// Per joint E_i (identity for `--model offsets`), so that the calibrated
  /// FK is kinematics::with_origin_corrections(robot, E) at q + offsets.
  std::vector<Eigen::Isometry3d> origin_corrections;
};

/// Solves the problem. Throws std::invalid_argument for misuse: no records,
/// a record's joint count or socket index wrong, non-finite readings, a
/// socket without records, a noise <= 0 (joint noise may be 0).
ContactResult calibrate_contacts(const ContactProblem& problem, const ContactOptions& options = {});

/// The ball centre in the base frame at readings q with offsets delta and
/// ball centre `tool_point_tip_mm` (the offsets model).
Eigen::Vector3d ball_position(const kinematics::RobotModel& robot, const Eigen::VectorXd& q,
                              const Eigen::VectorXd& delta, const Eigen::Vector3d& tool_point_tip_mm);

/// The calibrated model of a result: the robot with the result's origin
/// corrections (a general chain for `--model full`, the robot itself for
/// `--model offsets`), to be evaluated at q + result.offsets_rad.
kinematics::RobotModel calibrated_model(const kinematics::RobotModel& robot, const ContactResult& result);

}  // namespace pointcal::solver
