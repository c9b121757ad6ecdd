#include "pointcal/kinematics/inverse_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "pointcal/kinematics/transform.hpp"

namespace pointcal::kinematics {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kTwoPi = 2.0 * kPi;
// Structure tests are exact up to rounding of the numbers in a model file.
constexpr double kStructureTolerance = 1e-12;
// A trigonometric argument this far beyond [-1, 1] is rounding, not unreachability.
constexpr double kUnitSlack = 1e-12;

using Vector6d = Eigen::Matrix<double, 6, 1>;

void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument("inverse_kinematics: " + message);
}

void validate_inputs(const RobotModel& model, const Eigen::Isometry3d& T_base_flange, const Eigen::VectorXd& delta,
                     const Eigen::VectorXd& seed_q, const IkOptions& options) {
  model.validate();
  const std::string robot = "robot '" + model.name + "' has " + std::to_string(model.joint_count()) + " joints";
  require(delta.size() == model.joint_count(), "delta has " + std::to_string(delta.size()) + " values, " + robot);
  require(seed_q.size() == model.joint_count(), "seed_q has " + std::to_string(seed_q.size()) + " values, " + robot);
  require(delta.allFinite(), "delta is not finite");
  require(seed_q.allFinite(), "seed_q is not finite");
  require(T_base_flange.matrix().allFinite(), "T_base_flange is not finite");
  require(options.position_tolerance_mm > 0 && options.orientation_tolerance_rad > 0,
          "tolerances must be positive");
  require(options.max_iterations >= 1, "max_iterations must be at least 1");
  require(options.restarts >= 0, "restarts must not be negative");
  require(options.damping > 0 && std::isfinite(options.damping), "damping must be positive");
  require(options.max_step_rad > 0 && std::isfinite(options.max_step_rad), "max_step_rad must be positive");
  require(options.distinct_tolerance_rad >= 0, "distinct_tolerance_rad must not be negative");
}

/// What the numeric IK matches: a point fixed in the flange frame (the flange
/// origin for a pose, the laser origin for a beam) and the orientation, all
/// of it or (with `free_axis`) all but the turn about that flange-frame axis.
struct IkTask {
  Eigen::Vector3d point_flange = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> free_axis_flange;  ///< unit; the roll about it is left free
};

/// [position error of the task point (mm); orientation error as a rotation
/// vector (rad): of the whole frame, or with a free axis the turn that takes
/// the current axis onto the target's], both in the base frame.
Vector6d pose_error(const Eigen::Isometry3d& T_target, const Eigen::Isometry3d& T_current, const IkTask& task = {}) {
  Vector6d e;
  e.head<3>() = T_target * task.point_flange - T_current * task.point_flange;
  if (!task.free_axis_flange) {
    e.tail<3>() = rotation_vector(T_target.linear() * T_current.linear().transpose());
    return e;
  }
  // The shortest turn of the current axis onto the target's: the roll about
  // it does not enter, however large it is.
  const Eigen::Vector3d from = T_current.linear() * *task.free_axis_flange;
  const Eigen::Vector3d to = T_target.linear() * *task.free_axis_flange;
  Eigen::Vector3d axis = from.cross(to);
  const double sine = axis.norm();
  if (sine > 0) {
    axis /= sine;
  } else {  // parallel or opposite: any axis perpendicular to `from`
    axis = from.unitOrthogonal();
  }
  e.tail<3>() = std::atan2(sine, from.dot(to)) * axis;
  return e;
}

bool within_tolerance(const Vector6d& e, const IkOptions& options) {
  return e.head<3>().norm() <= options.position_tolerance_mm && e.tail<3>().norm() <= options.orientation_tolerance_rad;
}

bool reproduces(const RobotModel& model, const Eigen::Isometry3d& T_target, const Eigen::VectorXd& q,
                const Eigen::VectorXd& delta, const IkOptions& options, const IkTask& task = {}) {
  if (!q.allFinite()) return false;
  return within_tolerance(pose_error(T_target, flange_pose(model, q, delta), task), options);
}

double wrap_to_pi(double angle_rad) {
  double a = std::remainder(angle_rad, kTwoPi);  // in [-pi, pi]
  if (a <= -kPi) a += kTwoPi;
  return a;
}

// ---------------------------------------------------------------------------
// Damped least squares (Levenberg–Marquardt) on the 6-D pose error.

/// Pose and geometric Jacobian (base frame, at the task's point; with a free
/// axis the angular rows lose their component along it, as pose_error's does) of
/// a standard-DH model in one pass over the chain.
void pose_and_jacobian(const RobotModel& std_model, const Eigen::VectorXd& joints, Eigen::Isometry3d& T_base_flange,
                       Matrix6X& J, const IkTask& task = {}) {
  const int n = std_model.joint_count();
  J.resize(6, n);
  Eigen::Isometry3d T = std_model.T_base_link0;
  for (int i = 0; i < n; ++i) {
    const JointDh& joint = std_model.joints[static_cast<std::size_t>(i)];
    // Standard DH turns joint i about z of frame i-1; store axis and origin for now.
    J.block<3, 1>(3, i) = T.linear().col(2);
    J.block<3, 1>(0, i) = T.translation();
    T = T * link_transform<double>(DhConvention::standard, joint, joints[i] + joint.theta_offset_rad);
  }
  T_base_flange = T * std_model.T_linkN_flange;
  const Eigen::Vector3d p = T_base_flange * task.point_flange;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d z = J.block<3, 1>(3, i), o = J.block<3, 1>(0, i);
    J.block<3, 1>(0, i) = z.cross(p - o);
  }
  if (task.free_axis_flange) {  // a turn about the current axis does not move it
    const Eigen::Vector3d a = T_base_flange.linear() * *task.free_axis_flange;
    J.bottomRows<3>() = (Eigen::Matrix3d::Identity() - a * a.transpose()) * J.bottomRows<3>();
  }
}

/// A length (mm) that makes one radian of orientation error weigh like a
/// position error across the arm: the sum of the chain's lengths.
double arm_length_scale_mm(const RobotModel& model) {
  double length = model.T_linkN_flange.translation().norm();
  for (const JointDh& j : model.joints) length += std::abs(j.a_mm) + std::abs(j.d_mm);
  return std::max(length, 1.0);
}

void project_onto_limits(const RobotModel& model, Eigen::VectorXd& q) {
  for (int i = 0; i < q.size(); ++i) {
    const JointDh& j = model.joints[static_cast<std::size_t>(i)];
    q[i] = std::clamp(q[i], j.min_rad, j.max_rad);
  }
}

/// Runs LM from `q` (readings) for at most `max_iterations`; true when the
/// final q reproduces the target within the tolerances. q stays finite.
bool damped_least_squares(const RobotModel& std_model, const Eigen::Isometry3d& T_target, const Eigen::VectorXd& delta,
                          const IkOptions& options, int max_iterations, Eigen::VectorXd& q, const IkTask& task = {}) {
  const int n = std_model.joint_count();
  const double length_mm = arm_length_scale_mm(std_model);
  Vector6d weight;
  weight << 1, 1, 1, length_mm, length_mm, length_mm;

  Eigen::Isometry3d T;
  Matrix6X J;
  pose_and_jacobian(std_model, q + delta, T, J, task);
  Vector6d e = pose_error(T_target, T, task);
  double cost = e.cwiseProduct(weight).squaredNorm();
  double lambda = -1;  // set from J^T J on the first iteration
  int polish_steps = 0;
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    if (within_tolerance(e, options)) {
      // One more step once converged: Gauss–Newton then lands at rounding level.
      if (polish_steps++ >= 1) break;
    }
    const Matrix6X Jw = weight.asDiagonal() * J;
    const Vector6d ew = e.cwiseProduct(weight);
    if (lambda < 0) lambda = options.damping * std::max(Jw.colwise().squaredNorm().mean(), 1e-300);
    // The smaller normal system: N x N for N <= 6, the 6 x 6 dual form for redundant arms.
    Eigen::VectorXd step;
    if (n <= 6) {
      Eigen::MatrixXd A = Jw.transpose() * Jw;
      A.diagonal().array() += lambda;
      step = A.ldlt().solve(Jw.transpose() * ew);
    } else {
      Eigen::Matrix<double, 6, 6> A = Jw * Jw.transpose();
      A.diagonal().array() += lambda;
      step = Jw.transpose() * A.ldlt().solve(ew);
    }
    if (!step.allFinite()) return false;
    const double largest = step.cwiseAbs().maxCoeff();
    if (largest > options.max_step_rad) step *= options.max_step_rad / largest;

    Eigen::VectorXd q_new = q + step;
    if (options.enforce_limits) project_onto_limits(std_model, q_new);
    Eigen::Isometry3d T_new;
    Matrix6X J_new;
    pose_and_jacobian(std_model, q_new + delta, T_new, J_new, task);
    const Vector6d e_new = pose_error(T_target, T_new, task);
    const double cost_new = e_new.cwiseProduct(weight).squaredNorm();
    if (std::isfinite(cost_new) && cost_new <= cost) {
      q = q_new;
      e = e_new;
      J = J_new;
      const bool stalled = cost - cost_new <= 1e-30 * std::max(cost, 1e-300) && cost_new > 0;
      cost = cost_new;
      lambda = std::max(lambda * 0.2, 1e-15);
      if (stalled && !within_tolerance(e, options)) break;
    } else {
      if (polish_steps > 0) break;  // already converged; the polish did not help
      lambda *= 8.0;
      if (lambda > 1e12 * length_mm * length_mm) break;  // a local minimum away from the target
    }
  }
  return within_tolerance(e, options);
}

/// The i-th prime (i = 0 gives 2): the bases of the Halton sequence.
int nth_prime(int i) {
  int candidate = 1;
  for (int found = -1; found < i;) {
    ++candidate;
    bool prime = true;
    for (int d = 2; d * d <= candidate; ++d) prime = prime && candidate % d != 0;
    if (prime) ++found;
  }
  return candidate;
}

/// Deterministic spread of starts: a Halton sequence over each joint's range,
/// restricted to one turn about the range's middle.
Eigen::VectorXd restart_point(const RobotModel& model, int index) {
  const int n = model.joint_count();
  Eigen::VectorXd q(n);
  for (int i = 0; i < n; ++i) {
    const int base = nth_prime(i);
    double f = 1.0, r = 0.0;
    for (int k = index + 1; k > 0; k /= base) {
      f /= base;
      r += f * (k % base);
    }
    const JointDh& j = model.joints[static_cast<std::size_t>(i)];
    const double middle = 0.5 * (j.min_rad + j.max_rad);
    const double lo = std::max(j.min_rad, middle - kPi), hi = std::min(j.max_rad, middle + kPi);
    q[i] = lo + r * (hi - lo);
  }
  return q;
}

void add_distinct(std::vector<Eigen::VectorXd>& solutions, const Eigen::VectorXd& q, double tolerance_rad) {
  for (const Eigen::VectorXd& s : solutions) {
    if ((s - q).cwiseAbs().maxCoeff() <= tolerance_rad) return;
  }
  solutions.push_back(q);
}

ReachBound standard_reach_bound(const RobotModel& std_model, const Eigen::Vector3d& point_flange_mm) {
  ReachBound bound;
  bound.centre_base = std_model.T_base_link0.translation();
  bound.radius_mm = (std_model.T_linkN_flange * point_flange_mm).norm();
  for (const JointDh& j : std_model.joints) bound.radius_mm += std::hypot(j.a_mm, j.d_mm);
  return bound;
}

std::vector<Eigen::VectorXd> numeric_ik(const RobotModel& model, const Eigen::Isometry3d& T_target,
                                        const Eigen::VectorXd& delta, const Eigen::VectorXd& seed_q,
                                        const IkOptions& options, const IkTask& task = {}) {
  const RobotModel std_model = to_standard_dh(model);  // exact, and one axis rule for the Jacobian
  std::vector<Eigen::VectorXd> solutions;
  // Out of reach whatever the readings: no start can succeed. The slack
  // (rounding of the bound's sum, and the accepted position error) keeps a
  // target at full stretch.
  const ReachBound reach = standard_reach_bound(std_model, task.point_flange);
  if (!reach.contains(T_target * task.point_flange, 1e-9 * reach.radius_mm + options.position_tolerance_mm))
    return solutions;
  for (int start = -1; start < options.restarts; ++start) {
    Eigen::VectorXd q = start < 0 ? seed_q : restart_point(model, start);
    if (options.enforce_limits) project_onto_limits(model, q);
    if (!damped_least_squares(std_model, T_target, delta, options, options.max_iterations, q, task)) continue;
    if (options.enforce_limits && !model.within_limits(q)) continue;
    if (!reproduces(model, T_target, q, delta, options, task)) continue;  // the check on the caller's own model
    add_distinct(solutions, q, options.distinct_tolerance_rad);
  }
  return solutions;
}

// ---------------------------------------------------------------------------
// Closed form for a spherical wrist behind a shoulder–elbow pair with parallel
// axes, in standard DH (the model is re-expressed first).

struct ClosedFormStructure {
  bool ok = false;
  double sigma2 = 1.0;  // cos(alpha2) = +-1
  double L_mm = 0.0;    // forearm length from axis 3 to the wrist centre, in the plane of axes 2, 3
  double phi_rad = 0.0;  // its angle from x3 in that plane
};

ClosedFormStructure closed_form_structure(const RobotModel& std_model) {
  ClosedFormStructure s;
  if (std_model.joint_count() != 6 || std_model.convention != DhConvention::standard) return s;
  const auto& j = std_model.joints;
  const auto zero = [](double v) { return std::abs(v) <= kStructureTolerance; };
  const auto length_zero = [](double v) { return std::abs(v) <= 1e-9; };  // mm
  if (!length_zero(j[3].a_mm) || !length_zero(j[4].a_mm) || !length_zero(j[5].a_mm) || !length_zero(j[4].d_mm)) {
    return s;
  }
  if (!zero(std::sin(j[1].alpha_rad)) || zero(std::sin(j[0].alpha_rad))) return s;
  if (zero(std::sin(j[3].alpha_rad)) || zero(std::sin(j[4].alpha_rad))) return s;
  const double forearm_y = -j[3].d_mm * std::sin(j[2].alpha_rad);
  s.L_mm = std::hypot(j[2].a_mm, forearm_y);
  if (length_zero(j[1].a_mm) || length_zero(s.L_mm)) return s;
  s.sigma2 = std::cos(j[1].alpha_rad) > 0 ? 1.0 : -1.0;
  s.phi_rad = std::atan2(forearm_y, j[2].a_mm);
  s.ok = true;
  return s;
}

/// Angles x with a*sin(x) + b*cos(x) = c: none, one or two.
std::vector<double> solve_sin_cos(double a, double b, double c) {
  const double r = std::hypot(a, b);
  if (r == 0.0) return {};
  double ratio = c / r;
  if (std::abs(ratio) > 1.0 + kUnitSlack) return {};
  ratio = std::clamp(ratio, -1.0, 1.0);
  const double psi = std::atan2(b, a);  // a sin x + b cos x = r sin(x + psi)
  const double s = std::asin(ratio);
  if (std::abs(ratio) == 1.0) return {s - psi};
  return {s - psi, kPi - s - psi};
}

/// Both x with cos(x) = c (one when |c| = 1), none when |c| > 1.
std::vector<double> solve_cos(double c) {
  if (!std::isfinite(c) || std::abs(c) > 1.0 + kUnitSlack) return {};
  c = std::clamp(c, -1.0, 1.0);
  const double x = std::acos(c);
  if (x == 0.0 || x == kPi) return {x};
  return {x, -x};
}

/// DH angles theta (offsets and delta included) of every branch; `seed_theta`
/// supplies the free angle at a singularity.
std::vector<Eigen::Matrix<double, 6, 1>> closed_form_thetas(const RobotModel& std_model, const ClosedFormStructure& s,
                                                            const Eigen::Isometry3d& T_base_flange,
                                                            const Eigen::VectorXd& seed_theta) {
  using Vector6 = Eigen::Matrix<double, 6, 1>;
  const auto& j = std_model.joints;
  const Eigen::Isometry3d T_06 = std_model.T_base_link0.inverse() * T_base_flange * std_model.T_linkN_flange.inverse();
  const Eigen::Matrix3d R_06 = T_06.linear();
  // Flange origin = wrist centre + d6 * z5, and z5 = R_06 Rx(-alpha6) e_z.
  const Eigen::Vector3d z5_in_6(0.0, std::sin(j[5].alpha_rad), std::cos(j[5].alpha_rad));
  const Eigen::Vector3d p_w = T_06.translation() - j[5].d_mm * (R_06 * z5_in_6);

  std::vector<Vector6> out;
  // q1: the wrist centre's z in frame 1 is fixed by the arm, d2 + cos(alpha2) (d3 + d4 cos(alpha3)).
  const double s1 = std::sin(j[0].alpha_rad), c1 = std::cos(j[0].alpha_rad);
  const double z1_required = j[1].d_mm + s.sigma2 * (j[2].d_mm + j[3].d_mm * std::cos(j[2].alpha_rad));
  const double A = s1 * p_w.x(), B = -s1 * p_w.y(), C = z1_required - c1 * (p_w.z() - j[0].d_mm);
  std::vector<double> theta1s;
  if (std::hypot(A, B) <= 1e-9 * arm_length_scale_mm(std_model)) {
    if (std::abs(C) <= 1e-9 * arm_length_scale_mm(std_model)) theta1s = {seed_theta[0]};  // wrist centre on axis 1
  } else {
    theta1s = solve_sin_cos(A, B, C);
  }
  for (const double t1 : theta1s) {
    const double ct = std::cos(t1), st = std::sin(t1);
    const double ux = ct * p_w.x() + st * p_w.y(), uy = -st * p_w.x() + ct * p_w.y();
    const double px = ux - j[0].a_mm, py = c1 * uy + s1 * (p_w.z() - j[0].d_mm);
    // q2, q3: planar two-link with lengths a2 and L in frame 1's xy plane.
    const double a2 = j[1].a_mm;
    const double cos_beta = (px * px + py * py - a2 * a2 - s.L_mm * s.L_mm) / (2.0 * a2 * s.L_mm);
    for (const double beta : solve_cos(cos_beta)) {
      const double t2 = std::atan2(py, px) - std::atan2(s.L_mm * std::sin(beta), a2 + s.L_mm * std::cos(beta));
      const double t3 = s.sigma2 * beta - s.phi_rad;
      const Eigen::Matrix3d R_03 = (link_transform<double>(DhConvention::standard, j[0], t1) *
                                    link_transform<double>(DhConvention::standard, j[1], t2) *
                                    link_transform<double>(DhConvention::standard, j[2], t3))
                                       .linear();
      // Wrist: Rz(t4) Rx(a4) Rz(t5) Rx(a5) Rz(t6) = M; its third column fixes t5 then t4 (subproblem 2).
      const Eigen::Matrix3d M = R_03.transpose() * R_06 * rotation_x(-j[5].alpha_rad);
      const Eigen::Vector3d t = M.col(2);
      const double s4 = std::sin(j[3].alpha_rad), c4 = std::cos(j[3].alpha_rad);
      const double s5 = std::sin(j[4].alpha_rad), c5 = std::cos(j[4].alpha_rad);
      for (const double t5 : solve_cos((c4 * c5 - t.z()) / (s4 * s5))) {
        const Eigen::Vector3d v = rotation_x(j[3].alpha_rad) * rotation_z(t5) * Eigen::Vector3d(0.0, -s5, c5);
        const bool wrist_singular = std::hypot(v.x(), v.y()) <= 1e-12;  // axes 4 and 6 aligned
        const double t4 = wrist_singular ? seed_theta[3] : std::atan2(t.y(), t.x()) - std::atan2(v.y(), v.x());
        const Eigen::Matrix3d N =
            (rotation_z(t4) * rotation_x(j[3].alpha_rad) * rotation_z(t5) * rotation_x(j[4].alpha_rad)).transpose() * M;
        const double t6 = std::atan2(N(1, 0), N(0, 0));
        Vector6 theta;
        theta << t1, t2, t3, t4, t5, t6;
        out.push_back(theta);
      }
    }
  }
  return out;
}

/// Every copy of q shifted by multiples of 2 pi per joint that lies within the limits.
void append_wrapped_copies(const RobotModel& model, const Eigen::VectorXd& q, std::vector<Eigen::VectorXd>& out) {
  const int n = model.joint_count();
  std::vector<std::vector<double>> choices(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) {
    const JointDh& j = model.joints[static_cast<std::size_t>(i)];
    const double base = wrap_to_pi(q[i]);
    for (double k = std::ceil((j.min_rad - base) / kTwoPi); base + k * kTwoPi <= j.max_rad; k += 1.0) {
      const double value = base + k * kTwoPi;
      if (value >= j.min_rad) choices[static_cast<std::size_t>(i)].push_back(value);
    }
    if (choices[static_cast<std::size_t>(i)].empty()) return;
  }
  std::vector<std::size_t> index(static_cast<std::size_t>(n), 0);
  while (true) {
    Eigen::VectorXd copy(n);
    for (int i = 0; i < n; ++i) copy[i] = choices[static_cast<std::size_t>(i)][index[static_cast<std::size_t>(i)]];
    out.push_back(copy);
    int i = 0;
    for (; i < n; ++i) {
      auto& k = index[static_cast<std::size_t>(i)];
      if (++k < choices[static_cast<std::size_t>(i)].size()) break;
      k = 0;
    }
    if (i == n) return;
  }
}

std::vector<Eigen::VectorXd> closed_form_ik(const RobotModel& model, const RobotModel& std_model,
                                            const ClosedFormStructure& structure, const Eigen::Isometry3d& T_target,
                                            const Eigen::VectorXd& delta, const Eigen::VectorXd& seed_q,
                                            const IkOptions& options) {
  Eigen::VectorXd offsets(6);
  for (int i = 0; i < 6; ++i) offsets[i] = std_model.joints[static_cast<std::size_t>(i)].theta_offset_rad + delta[i];
  const Eigen::VectorXd seed_theta = seed_q + offsets;
  std::vector<Eigen::VectorXd> solutions;
  for (const auto& theta : closed_form_thetas(std_model, structure, T_target, seed_theta)) {
    Eigen::VectorXd q = theta - offsets;
    if (!q.allFinite()) continue;
    if (!reproduces(model, T_target, q, delta, options)) {
      // Near a singularity the closed form loses digits; a few damped steps recover them.
      IkOptions polish = options;
      polish.enforce_limits = false;
      if (!damped_least_squares(std_model, T_target, delta, polish, 10, q)) continue;
      if (!reproduces(model, T_target, q, delta, options)) continue;
    }
    if (options.enforce_limits) {
      std::vector<Eigen::VectorXd> copies;
      append_wrapped_copies(model, q, copies);
      for (const Eigen::VectorXd& c : copies) add_distinct(solutions, c, options.distinct_tolerance_rad);
    } else {
      add_distinct(solutions, q.unaryExpr([](double a) { return wrap_to_pi(a); }), options.distinct_tolerance_rad);
    }
  }
  return solutions;
}

/// Nearest `seed_q` first (stable: equally near solutions keep their order).
std::vector<Eigen::VectorXd> sorted_by_distance(std::vector<Eigen::VectorXd> solutions, const Eigen::VectorXd& seed_q) {
  std::stable_sort(solutions.begin(), solutions.end(), [&](const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
    return (a - seed_q).squaredNorm() < (b - seed_q).squaredNorm();
  });
  return solutions;
}

}  // namespace

ReachBound reach_bound(const RobotModel& model, const Eigen::Vector3d& point_flange_mm) {
  return standard_reach_bound(to_standard_dh(model), point_flange_mm);
}

bool has_closed_form_ik(const RobotModel& model) {
  if (model.joint_count() != 6) return false;
  return closed_form_structure(to_standard_dh(model)).ok;
}

std::vector<Eigen::VectorXd> inverse_kinematics(const RobotModel& model, const Eigen::Isometry3d& T_base_flange,
                                                const Eigen::VectorXd& delta, const Eigen::VectorXd& seed_q,
                                                const IkOptions& options) {
  validate_inputs(model, T_base_flange, delta, seed_q, options);
  std::vector<Eigen::VectorXd> solutions;
  if (model.joint_count() == 6) {
    const RobotModel std_model = to_standard_dh(model);
    const ClosedFormStructure structure = closed_form_structure(std_model);
    if (structure.ok) solutions = closed_form_ik(model, std_model, structure, T_base_flange, delta, seed_q, options);
    else solutions = numeric_ik(model, T_base_flange, delta, seed_q, options);
  } else {
    solutions = numeric_ik(model, T_base_flange, delta, seed_q, options);
  }
  return sorted_by_distance(std::move(solutions), seed_q);
}

std::vector<Eigen::VectorXd> beam_inverse_kinematics(const RobotModel& model, const LaserBeam& laser,
                                                     const Ray<double>& line_base, double distance_mm,
                                                     const Eigen::VectorXd& delta, const Eigen::VectorXd& seed_q,
                                                     const IkOptions& options) {
  require(std::isfinite(distance_mm), "distance_mm is not finite");
  // Directions as the files give them (unit within their 1e-6), used normalised.
  const auto usable = [](const Eigen::Vector3d& v) { return v.allFinite() && v.norm() > 0.5 && v.norm() < 1.5; };
  require(laser.origin_flange_mm.allFinite() && usable(laser.direction_flange),
          "the laser's origin must be finite and its direction a unit vector");
  require(line_base.origin.allFinite() && usable(line_base.direction),
          "the line's origin must be finite and its direction a unit vector");
  // Any flange pose on the line will do as the target: its roll is left free.
  const Eigen::Isometry3d T_target = flange_pose_on_line(laser, line_base, distance_mm, 0.0);
  validate_inputs(model, T_target, delta, seed_q, options);
  const IkTask task{laser.origin_flange_mm, laser.direction_flange.normalized()};
  return sorted_by_distance(numeric_ik(model, T_target, delta, seed_q, options, task), seed_q);
}

std::optional<Eigen::VectorXd> nearest_inverse_kinematics(const RobotModel& model,
                                                          const Eigen::Isometry3d& T_base_flange,
                                                          const Eigen::VectorXd& delta,
                                                          const Eigen::VectorXd& seed_q, const IkOptions& options) {
  std::vector<Eigen::VectorXd> solutions = inverse_kinematics(model, T_base_flange, delta, seed_q, options);
  if (solutions.empty()) return std::nullopt;
  return solutions.front();
}

}  // namespace pointcal::kinematics
