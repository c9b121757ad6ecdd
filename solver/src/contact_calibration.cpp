// Contact (ball-in-socket) calibration, `--model offsets`: see
// contact_calibration.hpp for the model, the weighting and the gauges. The
// problem is small (n offsets, 3 ball-centre and 3 per socket unknowns), so
// it is solved here by a dense Levenberg-Marquardt on the whitened residuals
// with the analytic Jacobian (the arm's geometric Jacobian), and analysed by
// the SVD of the same Jacobian.
#include "pointcal/solver/contact_calibration.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "pointcal/solver/parameters.hpp"

namespace pointcal::solver {
namespace {

using LinkFree = std::vector<std::array<bool, kLinkComponents>>;  // per joint; empty: offsets model

struct State {
  Eigen::VectorXd delta_rad;
  Eigen::Vector3d tool_tip_mm;
  std::vector<Eigen::Vector3d> sockets_base_mm;
  std::vector<Eigen::Isometry3d> corrections;  // per joint E_i; empty: the offsets model
};

// The model the state stands for: the robot, or its general chain with the origin corrections.
kinematics::RobotModel model_of(const ContactProblem& problem, const State& state) {
  return state.corrections.empty() ? problem.robot : kinematics::with_origin_corrections(problem.robot, state.corrections);
}

// Which unknowns are free and where they sit in the parameter vector.
struct Layout {
  std::vector<int> offset_col;  // per joint, -1 when held
  std::vector<std::array<int, kLinkComponents>> link_col;  // per joint (full model), -1 when held
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> tilt_axes;  // per joint u, v (full model)
  int tool_col = -1;            // first of 3, -1 when the ball centre is exact
  int socket_col = 0;           // first of 3 * socket count
  int size = 0;
  std::vector<std::string> names;
};

Layout make_layout(const ContactProblem& problem, const std::vector<bool>& offset_free, const LinkFree& link_free = {}) {
  Layout layout;
  const int n = problem.robot.joint_count();
  layout.offset_col.assign(static_cast<std::size_t>(n), -1);
  for (int i = 0; i < n; ++i) {
    if (!offset_free[i]) continue;
    layout.offset_col[i] = layout.size++;
    layout.names.push_back(offset_label(i));
  }
  if (!link_free.empty()) {
    layout.tilt_axes = link_tilt_axes(problem.robot);
    for (int i = 0; i < n; ++i) {
      std::array<int, kLinkComponents> cols;
      for (int k = 0; k < kLinkComponents; ++k) {
        cols[k] = link_free[i][k] ? layout.size++ : -1;
        if (cols[k] >= 0) layout.names.push_back(link_parameter_name(i, k));
      }
      layout.link_col.push_back(cols);
    }
  }
  if (problem.tool_tolerance_mm) {
    layout.tool_col = layout.size;
    layout.size += 3;
    for (const char* axis : {"x", "y", "z"}) layout.names.push_back(std::string("tool_point.") + axis);
  }
  layout.socket_col = layout.size;
  for (const std::string& socket : problem.socket_names) {
    for (const char* axis : {"x", "y", "z"}) layout.names.push_back("socket[" + socket + "]." + axis);
    layout.size += 3;
  }
  return layout;
}

void apply_step(const Layout& layout, const Eigen::VectorXd& dx, State& state) {
  for (std::size_t i = 0; i < layout.offset_col.size(); ++i)
    if (layout.offset_col[i] >= 0) state.delta_rad[static_cast<Eigen::Index>(i)] += dx[layout.offset_col[i]];
  for (std::size_t i = 0; i < layout.link_col.size(); ++i) {
    const auto& cols = layout.link_col[i];
    Eigen::Vector3d dt = Eigen::Vector3d::Zero(), dw = Eigen::Vector3d::Zero();
    for (int k = 0; k < 3; ++k)
      if (cols[k] >= 0) dt[k] = dx[cols[k]];
    if (cols[3] >= 0) dw += dx[cols[3]] * layout.tilt_axes[i].first;
    if (cols[4] >= 0) dw += dx[cols[4]] * layout.tilt_axes[i].second;
    Eigen::Isometry3d& E = state.corrections[i];  // E <- E * (rotation dw, translation dt)
    E.translation() += E.linear() * dt;
    if (dw.norm() > 0) E.linear() = E.linear() * Eigen::AngleAxisd(dw.norm(), dw.normalized()).toRotationMatrix();
  }
  if (layout.tool_col >= 0) state.tool_tip_mm += dx.segment<3>(layout.tool_col);
  for (std::size_t k = 0; k < state.sockets_base_mm.size(); ++k)
    state.sockets_base_mm[k] += dx.segment<3>(layout.socket_col + 3 * static_cast<int>(k));
}

// The ball in the base frame and its derivative with respect to theta (3 x n).
struct BallAt {
  Eigen::Vector3d position_mm;
  Eigen::Matrix3d R_base_tip;
  Eigen::MatrixXd d_position_d_theta;
  Eigen::MatrixXd d_position_d_link;  // 3 x 5n (full model): right increments of each E_i
};

BallAt ball_at(const kinematics::RobotModel& robot, const Eigen::VectorXd& joints, const Eigen::Vector3d& tool_tip_mm);

// d(ball)/d(E_i increments) of a general chain: joint i's origin frame O_i in
// the base frame moves the ball by R_Oi dt (translation) and (R_Oi w) x (p - o_Oi).
Eigen::MatrixXd link_derivatives(const kinematics::RobotModel& general, const Eigen::VectorXd& joints,
                                 const Eigen::Vector3d& ball_mm, const Layout& layout) {
  const std::vector<Eigen::Isometry3d> frames = kinematics::link_frames(general, joints);
  Eigen::MatrixXd d(3, kLinkComponents * general.joint_count());
  for (int i = 0; i < general.joint_count(); ++i) {
    const kinematics::JointDh& j = general.joints[static_cast<std::size_t>(i)];
    const Eigen::Matrix3d R = frames[static_cast<std::size_t>(i)].linear() * j.origin_rotation;
    const Eigen::Vector3d o = frames[static_cast<std::size_t>(i)] * j.origin_translation_mm;
    d.block<3, 3>(0, kLinkComponents * i) = R;
    d.col(kLinkComponents * i + 3) = (R * layout.tilt_axes[static_cast<std::size_t>(i)].first).cross(ball_mm - o);
    d.col(kLinkComponents * i + 4) = (R * layout.tilt_axes[static_cast<std::size_t>(i)].second).cross(ball_mm - o);
  }
  return d;
}

BallAt ball_at(const kinematics::RobotModel& robot, const Eigen::VectorXd& joints, const Eigen::Vector3d& tool_tip_mm) {
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(robot, joints);
  const kinematics::Matrix6X J = kinematics::geometric_jacobian(robot, joints);
  BallAt ball;
  ball.position_mm = T_base_flange * tool_tip_mm;
  ball.R_base_tip = T_base_flange.linear();
  const Eigen::Vector3d lever = ball.position_mm - T_base_flange.translation();
  ball.d_position_d_theta.resize(3, robot.joint_count());
  for (int i = 0; i < robot.joint_count(); ++i)
    ball.d_position_d_theta.col(i) = J.col(i).head<3>() + J.col(i).tail<3>().cross(lever);
  return ball;
}

// Square-root information of each record: errors in variables, at `state`.
std::vector<Eigen::Matrix3d> record_weights(const ContactProblem& problem, const State& state) {
  std::vector<Eigen::Matrix3d> weights;
  weights.reserve(problem.records.size());
  const double s_q2 = problem.joint_noise_rad * problem.joint_noise_rad;
  const double s_c2 = problem.contact_noise_mm * problem.contact_noise_mm;
  const kinematics::RobotModel model = model_of(problem, state);
  for (const ContactRecord& record : problem.records) {
    const BallAt ball = ball_at(model, record.joints_q_rad + state.delta_rad, state.tool_tip_mm);
    const Eigen::Matrix3d covariance =
        s_c2 * Eigen::Matrix3d::Identity() + s_q2 * ball.d_position_d_theta * ball.d_position_d_theta.transpose();
    weights.push_back(Eigen::LLT<Eigen::Matrix3d>(covariance.inverse()).matrixL().transpose());
  }
  return weights;
}

struct Linearised {
  Eigen::VectorXd residual;
  Eigen::MatrixXd jacobian;
  double cost() const { return 0.5 * residual.squaredNorm(); }
};

// The free link parameters that carry a prior (a tolerance was given for their kind).
int link_prior_rows(const ContactProblem& problem, const Layout& layout) {
  int rows = 0;
  for (const auto& cols : layout.link_col)
    for (int k = 0; k < kLinkComponents; ++k)
      if (cols[k] >= 0 && (k < 3 ? problem.link_tolerance_mm : problem.link_tolerance_rad)) ++rows;
  return rows;
}

int row_count(const ContactProblem& problem, const Layout& layout, bool priors) {
  return 3 * static_cast<int>(problem.records.size()) + static_cast<int>(problem.distances.size()) +
         (priors && problem.tool_tolerance_mm ? 3 : 0) + (priors ? link_prior_rows(problem, layout) : 0);
}

// The link priors: (E_i's translation component, or its tilt) / tolerance.
void add_link_priors(const ContactProblem& problem, const Layout& layout, const State& state, int row, Linearised& out) {
  for (std::size_t i = 0; i < layout.link_col.size(); ++i) {
    const auto& cols = layout.link_col[i];
    const Eigen::Isometry3d& E = state.corrections[i];
    const Eigen::AngleAxisd turn(E.linear());
    const Eigen::Vector3d w = turn.angle() * turn.axis();
    for (int k = 0; k < kLinkComponents; ++k) {
      const std::optional<double>& tolerance = k < 3 ? problem.link_tolerance_mm : problem.link_tolerance_rad;
      if (cols[k] < 0 || !tolerance) continue;
      if (k < 3) {
        out.residual[row] = E.translation()[k] / *tolerance;
        for (int m = 0; m < 3; ++m)  // d t / d(increment) = R_E
          if (cols[m] >= 0) out.jacobian(row, cols[m]) = E.linear()(k, m) / *tolerance;
      } else {
        const Eigen::Vector3d& axis = k == 3 ? layout.tilt_axes[i].first : layout.tilt_axes[i].second;
        out.residual[row] = w.dot(axis) / *tolerance;
        out.jacobian(row, cols[k]) = 1.0 / *tolerance;  // first order at small tilts
      }
      ++row;
    }
  }
}

// Whitened residuals and their Jacobian in the free parameters; without
// `priors` the ball-centre prior rows are left out (the data alone).
Linearised linearise(const ContactProblem& problem, const Layout& layout, const State& state,
                     const std::vector<Eigen::Matrix3d>& weights, bool priors) {
  Linearised out;
  out.residual = Eigen::VectorXd::Zero(row_count(problem, layout, priors));
  out.jacobian = Eigen::MatrixXd::Zero(out.residual.size(), layout.size);
  const int n = problem.robot.joint_count();
  const kinematics::RobotModel model = model_of(problem, state);
  int row = 0;
  for (std::size_t r = 0; r < problem.records.size(); ++r) {
    const ContactRecord& record = problem.records[r];
    const Eigen::VectorXd joints = record.joints_q_rad + state.delta_rad;
    const BallAt ball = ball_at(model, joints, state.tool_tip_mm);
    const Eigen::Matrix3d& W = weights[r];
    out.residual.segment<3>(row) = W * (state.sockets_base_mm[record.socket] - ball.position_mm);
    for (int i = 0; i < n; ++i)
      if (layout.offset_col[i] >= 0) out.jacobian.block<3, 1>(row, layout.offset_col[i]) = -W * ball.d_position_d_theta.col(i);
    if (!layout.link_col.empty()) {
      const Eigen::MatrixXd d_link = link_derivatives(model, joints, ball.position_mm, layout);
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < kLinkComponents; ++k)
          if (const int c = layout.link_col[i][k]; c >= 0)
            out.jacobian.block<3, 1>(row, c) = -W * d_link.col(kLinkComponents * i + k);
    }
    if (layout.tool_col >= 0) out.jacobian.block<3, 3>(row, layout.tool_col) = -W * ball.R_base_tip;
    out.jacobian.block<3, 3>(row, layout.socket_col + 3 * record.socket) = W;
    row += 3;
  }
  for (const ContactDistance& distance : problem.distances) {
    const Eigen::Vector3d between = state.sockets_base_mm[distance.socket_a] - state.sockets_base_mm[distance.socket_b];
    const double length = between.norm();
    const Eigen::Vector3d unit = length > 0 ? Eigen::Vector3d(between / length) : Eigen::Vector3d::UnitX();
    out.residual[row] = (length - distance.distance_mm) / problem.distance_sigma_mm;
    out.jacobian.block<1, 3>(row, layout.socket_col + 3 * distance.socket_a) = unit.transpose() / problem.distance_sigma_mm;
    out.jacobian.block<1, 3>(row, layout.socket_col + 3 * distance.socket_b) = -unit.transpose() / problem.distance_sigma_mm;
    ++row;
  }
  if (priors && problem.tool_tolerance_mm) {
    out.residual.segment<3>(row) = (state.tool_tip_mm - problem.tool_point_tip_mm) / *problem.tool_tolerance_mm;
    if (layout.tool_col >= 0)
      out.jacobian.block<3, 3>(row, layout.tool_col) = Eigen::Matrix3d::Identity() / *problem.tool_tolerance_mm;
    row += 3;
  }
  if (priors) add_link_priors(problem, layout, state, row, out);
  return out;
}

struct SolveOutcome {
  bool converged = false;
  int iterations = 0;
};

// Levenberg-Marquardt (Marquardt's diagonal scaling) at fixed weights.
SolveOutcome levenberg_marquardt(const ContactProblem& problem, const Layout& layout, State& state,
                                 const std::vector<Eigen::Matrix3d>& weights, int max_iterations) {
  SolveOutcome outcome;
  double lambda = 1e-3;
  Linearised current = linearise(problem, layout, state, weights, true);
  for (int it = 0; it < max_iterations; ++it) {
    ++outcome.iterations;
    const Eigen::MatrixXd A = current.jacobian.transpose() * current.jacobian;
    const Eigen::VectorXd g = current.jacobian.transpose() * current.residual;
    Eigen::MatrixXd damped = A;
    damped.diagonal() += lambda * A.diagonal().cwiseMax(1e-12);
    const Eigen::VectorXd dx = damped.ldlt().solve(-g);
    // What the linear model promises: below rounding of the cost, done.
    const double predicted = -g.dot(dx) - 0.5 * dx.dot(A * dx);
    if (!(predicted > 1e-12 * (1.0 + current.cost()))) {
      outcome.converged = std::isfinite(predicted);
      break;
    }
    State trial = state;
    apply_step(layout, dx, trial);
    const Linearised next = linearise(problem, layout, trial, weights, true);
    if (next.cost() <= current.cost()) {
      const double decrease = current.cost() - next.cost();
      state = trial;
      current = next;
      lambda = std::max(lambda / 10.0, 1e-12);
      if (decrease <= 1e-10 * (1.0 + current.cost())) {
        outcome.converged = true;
        break;
      }
    } else {
      lambda *= 10.0;
      if (lambda > 1e12) break;
    }
  }
  return outcome;
}

struct ScaledSvd {
  Eigen::VectorXd singular_values;
  Eigen::MatrixXd V;  // in scaled parameters
};

ScaledSvd scaled_svd(const Eigen::MatrixXd& J) {
  Eigen::VectorXd scale = J.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < scale.size(); ++c)
    if (!(scale[c] > 0)) scale[c] = 1.0;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J * scale.cwiseInverse().asDiagonal(), Eigen::ComputeThinV);
  return {svd.singularValues(), svd.matrixV()};
}

std::string describe_direction(const Eigen::VectorXd& v, const std::vector<std::string>& names) {
  std::vector<std::pair<double, std::size_t>> parts;
  for (Eigen::Index c = 0; c < v.size(); ++c)
    if (std::abs(v[c]) > 0.1) parts.push_back({v[c], static_cast<std::size_t>(c)});
  std::sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return std::abs(a.first) > std::abs(b.first); });
  std::ostringstream out;
  out.precision(2);
  for (std::size_t k = 0; k < parts.size() && k < 6; ++k)
    out << (k ? (parts[k].first < 0 ? " - " : " + ") : (parts[k].first < 0 ? "-" : "")) << std::fixed
        << std::abs(parts[k].first) << " " << names[parts[k].second];
  if (parts.size() > 6) out << " ...";
  return out.str();
}

// The problem with every record's reading moved (min-norm Newton steps) to
// the nearest one that puts the ball exactly in its socket at `state`. The
// gauges are exact null directions only where the records agree (a turn
// about the base z axis moves the ball by z x (p - o), which differs between
// postures of one socket by z x (p_r - p_r')): at the records' own readings
// a noisy fit shows them as merely weak (relative singular value of the
// order residual / reach), at these readings as null.
ContactProblem consistent_problem(const ContactProblem& problem, const State& state) {
  ContactProblem consistent = problem;
  const kinematics::RobotModel model = model_of(problem, state);
  for (ContactRecord& record : consistent.records) {
    Eigen::VectorXd theta = record.joints_q_rad + state.delta_rad;
    for (int it = 0; it < 8; ++it) {
      const BallAt ball = ball_at(model, theta, state.tool_tip_mm);
      const Eigen::Vector3d error = state.sockets_base_mm[record.socket] - ball.position_mm;
      if (error.norm() < 1e-12) break;
      const Eigen::MatrixXd& J = ball.d_position_d_theta;
      theta += J.transpose() * (J * J.transpose()).ldlt().solve(error);
    }
    record.joints_q_rad = theta - state.delta_rad;
  }
  return consistent;
}

// Holds the free offset most aligned with a null direction of the data
// Jacobian; false when the data determine every free offset.
bool hold_one_gauge(const ContactProblem& problem, const ContactOptions& options, const State& state,
                    std::vector<bool>& offset_free, ContactResult& result) {
  const Layout layout = make_layout(problem, offset_free);
  const ContactProblem consistent = consistent_problem(problem, state);
  const Linearised data = linearise(consistent, layout, state, record_weights(consistent, state), false);
  const ScaledSvd svd = scaled_svd(data.jacobian);
  const double smax = svd.singular_values.size() ? svd.singular_values[0] : 0.0;
  int chosen = -1;
  double best = 0.0;
  Eigen::VectorXd direction;
  for (Eigen::Index k = svd.singular_values.size() - 1; k >= 0; --k) {
    if (svd.singular_values[k] > options.null_tolerance * smax) break;
    for (std::size_t i = 0; i < layout.offset_col.size(); ++i) {
      const int c = layout.offset_col[i];
      if (c >= 0 && std::abs(svd.V(c, k)) >= 0.05 && std::abs(svd.V(c, k)) > best) {
        best = std::abs(svd.V(c, k));
        chosen = static_cast<int>(i);
        direction = svd.V.col(k);
      }
    }
  }
  if (chosen < 0) return false;
  offset_free[chosen] = false;
  const std::string name = offset_label(chosen);
  result.gauges.push_back(name);
  result.identifiability[chosen] = "gauge: the data cannot tell it from the other parameters of the null direction " +
                                   describe_direction(direction, layout.names) + "; held at 0";
  return true;
}

void check_problem(const ContactProblem& problem) {
  const int n = problem.robot.joint_count();
  if (problem.records.empty()) throw std::invalid_argument("contact calibration: no records");
  if (!(problem.contact_noise_mm > 0.0) || !std::isfinite(problem.contact_noise_mm))
    throw std::invalid_argument("contact calibration: contact noise must be a finite number > 0 mm");
  if (!(problem.joint_noise_rad >= 0.0) || !std::isfinite(problem.joint_noise_rad))
    throw std::invalid_argument("contact calibration: joint noise must be a finite number >= 0 rad");
  if (!problem.distances.empty() && !(problem.distance_sigma_mm > 0.0 && std::isfinite(problem.distance_sigma_mm)))
    throw std::invalid_argument("contact calibration: distance sigma must be a finite number > 0 mm");
  std::vector<int> count(problem.socket_names.size(), 0);
  for (const ContactRecord& record : problem.records) {
    const std::string where = "contact calibration: record " + std::to_string(record.record_id);
    if (record.joints_q_rad.size() != n || !record.joints_q_rad.allFinite())
      throw std::invalid_argument(where + ": expected " + std::to_string(n) + " finite joint readings");
    if (record.socket < 0 || record.socket >= static_cast<int>(count.size()))
      throw std::invalid_argument(where + ": socket index out of range");
    ++count[record.socket];
  }
  for (std::size_t k = 0; k < count.size(); ++k)
    if (count[k] == 0)
      throw std::invalid_argument("contact calibration: socket '" + problem.socket_names[k] +
                                  "' has no record (its position cannot be estimated)");
  for (const ContactDistance& d : problem.distances)
    if (d.socket_a < 0 || d.socket_b < 0 || d.socket_a >= static_cast<int>(count.size()) ||
        d.socket_b >= static_cast<int>(count.size()) || d.socket_a == d.socket_b)
      throw std::invalid_argument("contact calibration: a distance names an unknown socket or one socket twice");
}

State initial_state(const ContactProblem& problem) {
  State state;
  state.delta_rad = Eigen::VectorXd::Zero(problem.robot.joint_count());
  state.tool_tip_mm = problem.tool_point_tip_mm;
  state.sockets_base_mm.assign(problem.socket_names.size(), Eigen::Vector3d::Zero());
  std::vector<int> count(problem.socket_names.size(), 0);
  for (const ContactRecord& record : problem.records) {
    state.sockets_base_mm[record.socket] += ball_position(problem.robot, record.joints_q_rad, state.delta_rad,
                                                          state.tool_tip_mm);
    ++count[record.socket];
  }
  for (std::size_t k = 0; k < count.size(); ++k) state.sockets_base_mm[k] /= count[k];
  return state;
}

// Residuals, scatter and distance errors at the solution.
void summarise_fit(const ContactProblem& problem, const State& state, ContactResult& result) {
  const std::size_t sockets = problem.socket_names.size();
  std::vector<std::vector<Eigen::Vector3d>> balls(sockets);
  double sum_squares = 0.0;
  const kinematics::RobotModel model = model_of(problem, state);
  for (const ContactRecord& record : problem.records) {
    const Eigen::Vector3d ball = kinematics::flange_pose(model, record.joints_q_rad, state.delta_rad) * state.tool_tip_mm;
    result.record_residuals_mm.push_back(ball - state.sockets_base_mm[record.socket]);
    sum_squares += result.record_residuals_mm.back().squaredNorm();
    balls[record.socket].push_back(ball);
  }
  result.residual_rms_mm = std::sqrt(sum_squares / static_cast<double>(problem.records.size()));
  for (std::size_t k = 0; k < sockets; ++k) {
    SocketScatter scatter;
    scatter.socket = problem.socket_names[k];
    scatter.records = static_cast<int>(balls[k].size());
    scatter.position_base_mm = state.sockets_base_mm[k];
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (const auto& b : balls[k]) mean += b;
    mean /= static_cast<double>(balls[k].size());
    double rms = 0.0;
    for (const auto& b : balls[k]) {
      scatter.mean_distance_mm += (b - mean).norm() / static_cast<double>(balls[k].size());
      rms += (b - state.sockets_base_mm[k]).squaredNorm() / static_cast<double>(balls[k].size());
    }
    scatter.rms_residual_mm = std::sqrt(rms);
    result.sockets.push_back(scatter);
  }
  for (const ContactDistance& d : problem.distances)
    result.distances.push_back({problem.socket_names[d.socket_a], problem.socket_names[d.socket_b], d.distance_mm,
                                (state.sockets_base_mm[d.socket_a] - state.sockets_base_mm[d.socket_b]).norm()});
}

// SVD, covariance and identifiability at the solution.
void analyse_solution(const ContactProblem& problem, const ContactOptions& options, const Layout& layout,
                      const State& state, const std::vector<Eigen::Matrix3d>& weights, ContactResult& result) {
  const Linearised full = linearise(problem, layout, state, weights, true);
  result.chi2 = full.residual.squaredNorm();
  for (std::size_t r = 0; r < problem.records.size(); ++r)
    result.record_chi2.push_back(full.residual.segment<3>(3 * static_cast<Eigen::Index>(r)).squaredNorm());
  result.dof = static_cast<int>(full.residual.size()) - layout.size;
  result.reduced_chi2 = result.dof > 0 ? result.chi2 / result.dof : 0.0;
  result.parameter_names = layout.names;
  const ContactProblem consistent = consistent_problem(problem, state);
  const ScaledSvd data_svd = scaled_svd(linearise(consistent, layout, state, weights, false).jacobian);
  result.singular_values = data_svd.singular_values;
  const double smax = data_svd.singular_values.size() ? data_svd.singular_values[0] : 0.0;
  std::vector<std::string> weak_column(static_cast<std::size_t>(layout.size));  // per column, empty: well determined
  for (Eigen::Index k = data_svd.singular_values.size() - 1; k >= 0; --k) {
    const double relative = smax > 0 ? data_svd.singular_values[k] / smax : 0.0;
    if (relative >= options.weak_tolerance) break;
    const std::string text = describe_direction(data_svd.V.col(k), layout.names);
    result.warnings.push_back("weak direction (relative singular value " + std::to_string(relative) + "): " + text);
    for (int c = 0; c < layout.size; ++c)
      if (std::abs(data_svd.V(c, k)) > 0.3)
        weak_column[c] = "weakly determined by the data (relative singular value " + std::to_string(relative) + " along " + text + ")";
  }
  std::vector<std::string> weak(problem.robot.joint_count());
  for (std::size_t i = 0; i < layout.offset_col.size(); ++i)
    if (layout.offset_col[i] >= 0) weak[i] = weak_column[layout.offset_col[i]];
  const Eigen::MatrixXd normal = full.jacobian.transpose() * full.jacobian;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(normal, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const bool full_rank = svd.singularValues().size() == 0 ||
                         svd.singularValues().minCoeff() > 1e-14 * svd.singularValues().maxCoeff();
  if (!full_rank) result.warnings.push_back("covariance not computed: the whitened Jacobian is rank deficient");
  if (full_rank) result.covariance = svd.solve(Eigen::MatrixXd::Identity(layout.size, layout.size));
  for (std::size_t i = 0; i < layout.offset_col.size(); ++i) {
    const int c = layout.offset_col[i];
    if (c < 0) continue;
    if (full_rank) result.offsets_sigma_rad[i] = std::sqrt(result.covariance(c, c));
    result.identifiable[i] = full_rank && weak[i].empty();
    result.identifiability[i] = !full_rank ? "covariance failed (rank deficient)" : weak[i].empty() ? "identified" : weak[i];
  }
  if (full_rank && layout.tool_col >= 0)
    result.tool_point_sigma_mm = result.covariance.diagonal().segment<3>(layout.tool_col).cwiseSqrt();
  if (full_rank)
    for (std::size_t k = 0; k < result.sockets.size(); ++k)
      result.sockets[k].position_sigma_mm =
          result.covariance.diagonal().segment<3>(layout.socket_col + 3 * static_cast<int>(k)).cwiseSqrt();
  for (LinkParameter& p : result.link_parameters) {
    const int c = layout.link_col[static_cast<std::size_t>(p.joint)][p.component];
    if (c < 0) continue;
    const std::string& w = weak_column[c];
    if (full_rank) p.sigma = std::sqrt(result.covariance(c, c));
    p.identifiable = full_rank && w.empty();
    p.identifiability = !full_rank ? "covariance failed (rank deficient)" : w.empty() ? "identified" : w;
    // A sigma close to its prior's: the estimate is the prior's, not the data's.
    const std::optional<double>& prior = p.component < 3 ? problem.link_tolerance_mm : problem.link_tolerance_rad;
    if (p.identifiable && prior && *p.sigma > 0.7 * *prior) {
      p.identifiable = false;
      char text[160];
      std::snprintf(text, sizeof text, "mostly its prior: sigma %.3g against the prior's %.3g (the data say little)",
                    *p.sigma, *prior);
      p.identifiability = text;
    }
  }
  if (result.reduced_chi2 > 4.0)
    result.warnings.push_back("reduced chi2 " + std::to_string(result.reduced_chi2) + ": the model (" +
                              (layout.link_col.empty() ? "offsets and ball centre" : "offsets, link errors and ball centre") +
                              ") or the stated noise does not explain the data; sigma is the stated noise's and too small");
}

// Full model: which parameters the data determine. The columns of the
// column-scaled data Jacobian (at the consistent postures, priors excluded)
// are taken in order -- socket positions, ball centre, offsets, then each
// joint's origin errors -- and a column is kept when it lies farther than
// dependence_tolerance from the span of the columns kept before it: an
// ordered QR whose kept columns are the base parameters, preferring the
// offsets to the link errors that could stand in for them. The rest are held
// at 0, each named with the kept parameters it is a combination of.
void select_full_model(const ContactProblem& problem, const ContactOptions& options, const State& state,
                       std::vector<bool>& offset_free, LinkFree& link_free, ContactResult& result) {
  const int n = problem.robot.joint_count();
  const Layout all = make_layout(problem, offset_free, link_free);
  const ContactProblem consistent = consistent_problem(problem, state);
  const Eigen::MatrixXd J = linearise(consistent, all, state, record_weights(consistent, state), false).jacobian;
  std::vector<int> order;
  for (int c = all.socket_col; c < all.size; ++c) order.push_back(c);
  if (all.tool_col >= 0)
    for (int c = all.tool_col; c < all.tool_col + 3; ++c) order.push_back(c);
  for (int c : all.offset_col)
    if (c >= 0) order.push_back(c);
  for (const auto& cols : all.link_col)
    for (int c : cols) order.push_back(c);
  const BaseParameterSelection selection = select_base_parameters(J, order, options.dependence_tolerance);
  for (std::size_t h = 0; h < selection.held.size(); ++h) {
    const int c = selection.held[h];
    const std::string text = describe_direction(selection.null_directions[h], all.names);
    if (c >= all.socket_col || (all.tool_col >= 0 && c >= all.tool_col && c < all.tool_col + 3))
      result.warnings.push_back("the data cannot determine " + all.names[static_cast<std::size_t>(c)] +
                                " (null direction " + text + "): vary the tool's orientation in each socket more");
    for (int i = 0; i < n; ++i) {
      if (all.offset_col[i] == c) {
        offset_free[i] = false;
        result.gauges.push_back(offset_label(i));
        result.identifiability[i] = "gauge: the data cannot tell it from the other parameters of the null direction " +
                                    text + "; held at 0";
      }
      for (int k = 0; k < kLinkComponents; ++k)
        if (all.link_col[i][k] == c) {
          link_free[i][k] = false;
          LinkParameter& p = result.link_parameters[static_cast<std::size_t>(kLinkComponents * i + k)];
          p.held = true;
          p.identifiability = "not determined by the data (null direction " + text + "); held at 0";
        }
    }
  }
}

// A turn about joint i's own axis left in E_i (second order in its tilts) is
// the joint offset: moved there (exact: E Rot(a, -phi) Rot(a, theta + phi) =
// E Rot(a, theta)), so that E_i holds translation and tilt only. Not for a
// held offset, which stays 0.
void move_twists_into_offsets(const kinematics::RobotModel& robot, const std::vector<bool>& offset_free, State& state) {
  const kinematics::RobotModel general = kinematics::to_general_chain(robot);
  for (std::size_t i = 0; i < state.corrections.size(); ++i) {
    if (!offset_free[i]) continue;
    const Eigen::Vector3d& a = general.joints[i].axis;
    const Eigen::Quaterniond q(state.corrections[i].linear());
    const double phi = 2.0 * std::atan2(q.vec().dot(a), q.w());
    state.corrections[i].linear() = state.corrections[i].linear() * Eigen::AngleAxisd(-phi, a).toRotationMatrix();
    state.delta_rad[static_cast<Eigen::Index>(i)] += phi;
  }
}

// The values of the origin errors at the solution (translation; tilt = the rotation vector on u, v).
void fill_link_values(const Layout& layout, const State& state, ContactResult& result) {
  for (LinkParameter& p : result.link_parameters) {
    const Eigen::Isometry3d& E = state.corrections[static_cast<std::size_t>(p.joint)];
    if (p.component < 3) {
      p.value = E.translation()[p.component];
      continue;
    }
    const Eigen::AngleAxisd turn(E.linear());
    const auto& axes = layout.tilt_axes[static_cast<std::size_t>(p.joint)];
    p.value = (turn.angle() * turn.axis()).dot(p.component == 3 ? axes.first : axes.second);
  }
}

}  // namespace

Eigen::Vector3d ball_position(const kinematics::RobotModel& robot, const Eigen::VectorXd& q,
                              const Eigen::VectorXd& delta, const Eigen::Vector3d& tool_point_tip_mm) {
  return kinematics::flange_pose(robot, q, delta) * tool_point_tip_mm;
}

ContactResult calibrate_contacts(const ContactProblem& problem, const ContactOptions& options) {
  check_problem(problem);
  const int n = problem.robot.joint_count();
  ContactResult result;
  result.offsets_sigma_rad.assign(static_cast<std::size_t>(n), std::nullopt);
  result.identifiable.assign(static_cast<std::size_t>(n), false);
  result.identifiability.assign(static_cast<std::size_t>(n), "");
  std::vector<bool> offset_free(static_cast<std::size_t>(n), true);
  for (int j : options.fixed_joints) {
    if (j < 0 || j >= n) throw std::invalid_argument("contact calibration: fixed joint index out of range");
    offset_free[j] = false;
    result.identifiability[j] = "held at 0 (asked)";
  }
  State state = initial_state(problem);
  LinkFree link_free;
  if (options.full_model) {
    state.corrections.assign(static_cast<std::size_t>(n), Eigen::Isometry3d::Identity());
    link_free.assign(static_cast<std::size_t>(n), {true, true, true, true, true});
    result.link_parameters = link_parameter_list(n);
    select_full_model(problem, options, state, offset_free, link_free, result);
  } else {
    for (int round = 0; round < n && hold_one_gauge(problem, options, state, offset_free, result); ++round) {
    }
  }
  const Layout layout = make_layout(problem, offset_free, link_free);
  std::vector<Eigen::Matrix3d> weights;
  SolveOutcome outcome;
  if (options.full_model) {  // start the full model from the offsets' solution, not from the drawing
    const Layout offsets_only = make_layout(problem, offset_free, LinkFree(link_free.size(), {false, false, false, false, false}));
    result.iterations += levenberg_marquardt(problem, offsets_only, state, record_weights(problem, state), options.max_iterations).iterations;
  }
  for (int pass = 0; pass < std::max(1, options.weight_updates); ++pass) {
    weights = record_weights(problem, state);
    outcome = levenberg_marquardt(problem, layout, state, weights, options.max_iterations);
    result.iterations += outcome.iterations;
  }
  result.converged = outcome.converged;
  result.status = outcome.converged ? "converged" : "not converged within the iteration limit";
  if (options.full_model) move_twists_into_offsets(problem.robot, offset_free, state);
  result.offsets_rad = state.delta_rad;
  result.tool_point_tip_mm = state.tool_tip_mm;
  result.origin_corrections =
      options.full_model ? state.corrections : std::vector<Eigen::Isometry3d>(static_cast<std::size_t>(n), Eigen::Isometry3d::Identity());
  summarise_fit(problem, state, result);
  analyse_solution(problem, options, layout, state, weights, result);
  if (options.full_model) fill_link_values(layout, state, result);
  return result;
}

kinematics::RobotModel calibrated_model(const kinematics::RobotModel& robot, const ContactResult& result) {
  if (result.link_parameters.empty()) return robot;
  return kinematics::with_origin_corrections(robot, result.origin_corrections);
}

}  // namespace pointcal::solver
