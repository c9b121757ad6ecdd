#include "pointcal/servo/fine_alignment.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/SVD>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

namespace pointcal::servo {

// ---------------------------------------------------------------- ChainModel

ChainModel::ChainModel(const CellModel& model, const kinematics::Target& target, const Eigen::Isometry3d& T_base_fixture,
                       const Eigen::VectorXd& q_reference, double difference_step_rad)
    : robot_(model.robot), laser_(model.laser), T_base_psd_(chain_psd_frames_base(model, target, T_base_fixture)),
      step_rad_(difference_step_rad) {
  laser_.direction_flange.normalize();
  Eigen::Index axis = 0;
  laser_.direction_flange.cwiseAbs().minCoeff(&axis);
  reference_axis_flange_ = Eigen::Vector3d::Unit(axis);
  const Eigen::Isometry3d T = kinematics::flange_pose(robot_, q_reference);
  const Eigen::Vector3d u = T.linear() * laser_.direction_flange;
  const Eigen::Vector3d r = T.linear() * reference_axis_flange_;
  roll_zero_base_ = (r - r.dot(u) * u).normalized();
}

std::optional<Eigen::VectorXd> ChainModel::predict(const Eigen::VectorXd& q) const {
  const Eigen::Isometry3d T = kinematics::flange_pose(robot_, q);
  const kinematics::Ray<double> ray{T * laser_.origin_flange_mm, T.linear() * laser_.direction_flange};
  std::vector<Eigen::Vector2d> readings(T_base_psd_.size());
  std::vector<Eigen::Vector3d> points(T_base_psd_.size());
  if (kinematics::trace_chain<double>(ray, T_base_psd_, readings, points) != static_cast<int>(T_base_psd_.size()))
    return std::nullopt;
  Eigen::VectorXd e(rows());
  for (std::size_t k = 0; k < readings.size(); ++k) e.segment<2>(2 * static_cast<Eigen::Index>(k)) = readings[k];
  return e;
}

std::optional<Eigen::MatrixXd> ChainModel::jacobian(const Eigen::VectorXd& q) const {
  Eigen::MatrixXd J(rows(), q.size());
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    Eigen::VectorXd qp = q, qm = q;
    qp[i] += step_rad_;
    qm[i] -= step_rad_;
    const auto ep = predict(qp), em = predict(qm);
    if (!ep || !em) return std::nullopt;
    J.col(i) = (*ep - *em) / (2 * step_rad_);
  }
  return J;
}

Eigen::VectorXd ChainModel::secondary(const Eigen::VectorXd& q) const {
  const Eigen::Isometry3d T = kinematics::flange_pose(robot_, q);
  const Eigen::Vector3d o = T * laser_.origin_flange_mm;
  const Eigen::Vector3d u = T.linear() * laser_.direction_flange;
  Eigen::Vector3d r = T.linear() * reference_axis_flange_;
  r = (r - r.dot(u) * u).normalized();
  Eigen::VectorXd s(2);
  s[0] = (T_base_psd_[0].translation() - o).dot(u);
  s[1] = std::atan2(roll_zero_base_.cross(r).dot(u), roll_zero_base_.dot(r));
  return s;
}

// ------------------------------------------------------------------- helpers

double AdaptiveGain::operator()(double x) const {
  const double span = at_zero - at_infinity;
  if (std::abs(span) < 1e-12) return at_zero;
  return span * std::exp(-slope_at_zero_per_mm * x / span) + at_infinity;
}

const char* to_string(FineStatus status) {
  switch (status) {
    case FineStatus::stepping: return "stepping";
    case FineStatus::settling: return "settling";
    case FineStatus::converged: return "converged";
    case FineStatus::diverged: return "diverged";
    case FineStatus::iteration_limit: return "iteration limit";
    case FineStatus::joint_limit: return "joint limit";
    case FineStatus::lost: return "PSD lost";
    case FineStatus::model_failed: return "model cannot trace the chain";
  }
  return "?";
}

Eigen::VectorXd damped_step(const Eigen::MatrixXd& J, const Eigen::VectorXd& e, double gain, double damping,
                            double rank_tolerance, int* rank, Eigen::VectorXd* singular_values) {
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  const double s_max = s.size() ? s[0] : 0.0;
  const double lambda = damping * s_max;
  Eigen::VectorXd inverse(s.size());
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    const bool counts = s[i] > rank_tolerance * s_max && s[i] > 0;
    r += counts;
    inverse[i] = counts ? s[i] / (s[i] * s[i] + lambda * lambda) : 0.0;
  }
  if (rank) *rank = r;
  if (singular_values) *singular_values = s;
  return -gain * (svd.matrixV() * inverse.asDiagonal() * (svd.matrixU().transpose() * e));
}

double saturate_step(const Eigen::VectorXd& q, Eigen::VectorXd& step, double max_step_rad,
                     const std::vector<std::pair<double, double>>& limits, double margin_rad) {
  double scale = 1.0;
  const double largest = step.cwiseAbs().maxCoeff();
  if (largest > max_step_rad) scale = max_step_rad / largest;
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    const double lo = limits[static_cast<std::size_t>(i)].first + margin_rad;
    const double hi = limits[static_cast<std::size_t>(i)].second - margin_rad;
    const double d = scale * step[i];
    if (q[i] + d > hi) scale = d > 0 ? std::max(0.0, std::min(scale, scale * (hi - q[i]) / d)) : scale;
    if (q[i] + d < lo) scale = d < 0 ? std::max(0.0, std::min(scale, scale * (lo - q[i]) / d)) : scale;
  }
  step *= scale;
  return scale;
}

// ------------------------------------------------------------ update's steps

namespace {

using ChainReadings = std::vector<std::optional<Eigen::Vector2d>>;

// Argument check: one joint per limit and two model rows per reading of the chain.
void check_update_sizes(const Eigen::VectorXd& q, const ChainReadings& readings,
                        const std::vector<std::pair<double, double>>& limits, const ReadingModel& model) {
  if (q.size() != static_cast<Eigen::Index>(limits.size()))
    throw std::invalid_argument("FineAlignment::update: " + std::to_string(q.size()) + " joints, limits for " +
                                std::to_string(limits.size()));
  if (static_cast<int>(readings.size()) * 2 != model.rows())
    throw std::invalid_argument("FineAlignment::update: " + std::to_string(readings.size()) + " readings for a chain of " +
                                std::to_string(model.rows() / 2));
}

// Search spiral: the centre, then `rings` rings `ring_mm` apart with 6 more points per ring.
void build_spiral(std::vector<Eigen::Vector2d>& points, int rings, double ring_mm) {
  points.push_back(Eigen::Vector2d::Zero());
  for (int ring = 1; ring <= rings; ++ring)
    for (int k = 0; k < 6 * ring; ++k) {
      const double a = 2 * 3.141592653589793 * k / (6 * ring);
      points.push_back(ring * ring_mm * Eigen::Vector2d(std::cos(a), std::sin(a)));
    }
}

// Spiral search for the dark PSDs: moves on to the next point once it is reached and offsets the dark rows of `e`
// by it; false when the spiral is exhausted.
bool steer_search(const ChainReadings& readings, const FineAlignmentOptions& options,
                  std::vector<Eigen::Vector2d>& points, std::size_t& index, Eigen::VectorXd& e) {
  const std::size_t chain = readings.size();
  if (points.empty()) build_spiral(points, options.search_rings, options.search_ring_mm);
  bool reached = true;
  for (std::size_t k = 0; k < chain; ++k) {
    if (readings[k]) continue;
    const Eigen::Index row = 2 * static_cast<Eigen::Index>(k);
    reached = reached && (e.segment<2>(row) - points[index]).norm() <= options.search_reached_mm;
  }
  for (std::size_t k = 0; k < chain && reached; ++k)
    if (readings[k]) reached = e.segment<2>(2 * static_cast<Eigen::Index>(k)).norm() <= options.search_reached_mm;
  if (reached && ++index >= points.size()) return false;
  for (std::size_t k = 0; k < chain; ++k)
    if (!readings[k]) e.segment<2>(2 * static_cast<Eigen::Index>(k)) -= points[index];
  return true;
}

// Broyden update: corrects the Jacobian J so that it reproduces the observed motion from (q_before, e_before).
void broyden_update(const Eigen::MatrixXd& J, const Eigen::VectorXd& q, const Eigen::VectorXd& q_before,
                    const Eigen::VectorXd& e, const Eigen::VectorXd& e_before, double min_motion_mm,
                    Eigen::MatrixXd& correction) {
  const Eigen::VectorXd dq = q - q_before;
  if ((J * dq).norm() >= min_motion_mm) {
    const Eigen::VectorXd mismatch = (e - e_before) - J * dq;
    correction += mismatch * dq.transpose() / dq.squaredNorm();
  }
}

// Kalman update of the aim (the error at the commanded joints) by a landing `e` at q with covariance R.
void filter_aim(const Eigen::VectorXd& e, const Eigen::VectorXd& q, const Eigen::MatrixXd& R, const Eigen::MatrixXd& J,
                const Eigen::VectorXd& aim_q, double motion_model_error, Eigen::VectorXd& aim,
                Eigen::MatrixXd& aim_covariance) {
  const Eigen::VectorXd motion = J * (q - aim_q);
  const Eigen::VectorXd predicted_aim = aim + motion;
  const double model_sigma = motion_model_error * motion.norm();
  const Eigen::MatrixXd P = aim_covariance + model_sigma * model_sigma * Eigen::MatrixXd::Identity(R.rows(), R.rows());
  const Eigen::MatrixXd K = (P + R).ldlt().solve(P.transpose()).transpose();  // P (P + R)^-1, P and R symmetric
  aim = predicted_aim + K * (e - predicted_aim);
  aim_covariance = (Eigen::MatrixXd::Identity(R.rows(), R.rows()) - K) * P;
}

// Secondary task: adds to `step` the null-space motion that holds the model's secondary quantities at `target`
// (their first values).
void hold_secondary(const ReadingModel& model, const Eigen::VectorXd& q, const Eigen::MatrixXd& J,
                    double secondary_gain, Eigen::VectorXd& target, Eigen::VectorXd& step) {
  const Eigen::VectorXd s = model.secondary(q);
  if (!s.size()) return;
  if (target.size() != s.size()) target = s;
  Eigen::MatrixXd J2(s.size(), q.size());
  for (Eigen::Index i = 0; i < q.size(); ++i) {
    Eigen::VectorXd qp = q, qm = q;
    qp[i] += 1e-6;
    qm[i] -= 1e-6;
    J2.col(i) = (model.secondary(qp) - model.secondary(qm)) / 2e-6;
  }
  const Eigen::MatrixXd J_pinv = J.completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::MatrixXd P = Eigen::MatrixXd::Identity(q.size(), q.size()) - J_pinv * J;
  const Eigen::MatrixXd J2P = J2 * P;
  const Eigen::VectorXd e2 = s - target;
  step += J2P.completeOrthogonalDecomposition().pseudoInverse() * (-secondary_gain * e2 - J2 * step);
}

// Reading-step limit: scales `step` so no lit PSD's light moves more than max_mm (as J predicts).
void limit_reading_step(const Eigen::MatrixXd& J, const ChainReadings& readings, double max_mm, Eigen::VectorXd& step) {
  const Eigen::VectorXd motion = J * step;
  double largest = 0.0;
  for (std::size_t k = 0; k < readings.size(); ++k)
    if (readings[k]) largest = std::max(largest, motion.segment<2>(2 * static_cast<Eigen::Index>(k)).norm());
  if (largest > max_mm) step *= max_mm / largest;
}

// The first joint (1-based) at a limit less the margin, or 0 when none is.
int joint_at_limit(const Eigen::VectorXd& q, const std::vector<std::pair<double, double>>& limits, double margin_rad) {
  for (std::size_t i = 0; i < limits.size(); ++i)
    if (q[static_cast<Eigen::Index>(i)] <= limits[i].first + margin_rad + 1e-9 ||
        q[static_cast<Eigen::Index>(i)] >= limits[i].second - margin_rad - 1e-9)
      return static_cast<int>(i) + 1;
  return 0;
}

}  // namespace

// ------------------------------------------------------------- FineAlignment

FineAlignment::FineAlignment(std::shared_ptr<const ReadingModel> model,
                             std::vector<std::pair<double, double>> joint_limits, FineAlignmentOptions options)
    : model_(std::move(model)), limits_(std::move(joint_limits)), options_(options) {
  auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("FineAlignment: ") + what);
  };
  require(model_ != nullptr, "no reading model");
  require(options_.tolerance_mm > 0, "tolerance_mm must be positive");
  require(options_.stable_readings >= 1, "stable_readings must be at least 1");
  require(options_.max_joint_step_rad > 0 && std::isfinite(options_.max_joint_step_rad),
          "max_joint_step_rad must be positive and finite");
  require(options_.gain > 0 && options_.adaptive_gain.at_zero > 0 && options_.adaptive_gain.at_infinity > 0,
          "gains must be positive");
  require(options_.damping >= 0 && options_.rank_tolerance >= 0, "damping and rank_tolerance must not be negative");
  require(options_.max_iterations >= 1, "max_iterations must be at least 1");
  require(options_.divergence_ratio > 1, "divergence_ratio must exceed 1");
  require(options_.joint_noise_rad >= 0 && std::isfinite(options_.joint_noise_rad) && options_.reading_noise_mm >= 0 &&
              std::isfinite(options_.reading_noise_mm),
          "joint_noise_rad and reading_noise_mm must be finite and not negative");
  require(options_.motion_model_error >= 0 && std::isfinite(options_.motion_model_error),
          "motion_model_error must be finite and not negative");
  require(options_.max_reading_step_mm > 0, "max_reading_step_mm must be positive");
  for (const auto& [lo, hi] : limits_) require(lo <= hi && std::isfinite(lo) && std::isfinite(hi), "bad joint limits");
  ever_lit_.assign(static_cast<std::size_t>(model_->rows() / 2), false);
}

FineStatus FineAlignment::stop(FineStatus status, std::string message) {
  status_ = status;
  message_ = std::move(message);
  step_ = Eigen::VectorXd::Zero(next_q_.size());
  return status_;
}

Eigen::MatrixXd FineAlignment::observation_covariance(const Eigen::MatrixXd& J) const {
  const double sq = options_.joint_noise_rad * options_.joint_noise_rad;
  const double sr = options_.reading_noise_mm * options_.reading_noise_mm;
  return sq * J * J.transpose() + sr * Eigen::MatrixXd::Identity(J.rows(), J.rows());
}

void FineAlignment::restart(double gain_scale) {
  gain_scale_ *= gain_scale;
  aim_q_.reset();
  status_ = FineStatus::stepping;
  within_count_ = 0;
  best_norm_ = 0.0;
  message_.clear();
}

// The observation's stacked error: the lit readings, the model's prediction for the dark PSDs (offset by the search
// point); a status when it stops the alignment.
std::optional<FineStatus> FineAlignment::stack_error(const Eigen::VectorXd& q,
                                                     const std::vector<std::optional<Eigen::Vector2d>>& readings,
                                                     Eigen::VectorXd& e, bool& all_lit) {
  const std::size_t chain = readings.size();
  all_lit = true;
  for (std::size_t k = 0; k < chain; ++k) {
    if (!readings[k] && ever_lit_[k])
      return stop(FineStatus::lost, "PSD " + std::to_string(k + 1) + " of the chain went dark");
    all_lit = all_lit && readings[k].has_value();
  }
  std::optional<Eigen::VectorXd> predicted;
  if (!all_lit) predicted = model_->predict(q);
  e.resize(model_->rows());
  for (std::size_t k = 0; k < chain; ++k) {
    const Eigen::Index row = 2 * static_cast<Eigen::Index>(k);
    if (readings[k]) {
      if (!readings[k]->allFinite()) throw std::invalid_argument("FineAlignment::update: non-finite PSD reading");
      e.segment<2>(row) = *readings[k];
      ever_lit_[k] = true;
    } else {
      if (!predicted) return stop(FineStatus::model_failed, "the model cannot predict the dark PSDs");
      e.segment<2>(row) = predicted->segment<2>(row);
    }
  }
  // Dark PSDs: once the model puts the light where the search point is and
  // the PSD is still dark, move on to the next point of the spiral.
  if (!all_lit && !steer_search(readings, options_, search_points_, search_index_, e))
    return stop(FineStatus::lost, "the search did not light every PSD of the chain");
  return std::nullopt;
}

// The step from q on the current Jacobian: damped least squares, the secondary task, the reading and joint step
// limits; stops when a joint limit blocks it.
FineStatus FineAlignment::take_step(const Eigen::VectorXd& q,
                                    const std::vector<std::optional<Eigen::Vector2d>>& readings, double norm) {
  gain_ = gain_scale_ * (options_.adaptive ? options_.adaptive_gain(norm) : options_.gain);
  Eigen::VectorXd step =
      damped_step(jacobian_, aim_, gain_, options_.damping, options_.rank_tolerance, &rank_, &singular_values_);

  if (options_.null_space == NullSpaceTask::hold_line)
    hold_secondary(*model_, q, jacobian_, options_.secondary_gain, secondary_target_, step);

  // A lit PSD's light moves at most max_reading_step_mm (predicted) per step.
  if (options_.stage == AlignmentStage::fine && std::isfinite(options_.max_reading_step_mm))
    limit_reading_step(jacobian_, readings, options_.max_reading_step_mm, step);
  // Blocked: a limit cuts the step to a hundredth of what the step limit allows
  // (an arm a quantum inside its limit would otherwise creep on forever).
  const double largest = step.cwiseAbs().maxCoeff();
  const double step_scale = largest > options_.max_joint_step_rad ? options_.max_joint_step_rad / largest : 1.0;
  const double scale = saturate_step(q, step, options_.max_joint_step_rad, limits_, options_.joint_limit_margin_rad);
  if (scale < 0.01 * step_scale) {
    const int joint = joint_at_limit(q, limits_, options_.joint_limit_margin_rad);
    return stop(FineStatus::joint_limit, "the step is blocked by a joint limit" +
                                             (joint ? " (joint " + std::to_string(joint) + ")" : std::string()));
  }
  step_ = step;
  next_q_ = q + step;
  ++iterations_;
  return status_ = FineStatus::stepping;
}

FineStatus FineAlignment::update(const Eigen::VectorXd& q, const std::vector<std::optional<Eigen::Vector2d>>& readings) {
  check_update_sizes(q, readings, limits_, *model_);
  next_q_ = q;
  Eigen::VectorXd e;
  bool all_lit = true;
  if (const auto stopped = stack_error(q, readings, e, all_lit)) return *stopped;
  // A PSD lighting up swaps predicted rows for measured ones: the jump is
  // the model's error, not motion, so it neither updates J nor counts as divergence.
  const bool lit_set_changed = all_lit != all_lit_before_;
  all_lit_before_ = all_lit;
  if (lit_set_changed) best_norm_ = 0.0;
  error_ = e;
  measured_ = all_lit;
  history_.push_back(e.norm());

  // Broyden: make the Jacobian reproduce the observed motion.
  // Predicted rows carry no news about the plant (and a search point that
  // moved would look like motion): only fully measured pairs update J.
  if (options_.broyden && previous_q_ && jacobian_.size() && !lit_set_changed && all_lit)
    broyden_update(jacobian_, q, *previous_q_, e, *previous_error_, options_.broyden_min_motion_mm, correction_);
  // Only an observation with every PSD lit so far is a place to come back to.
  previous_q_ = q;
  previous_error_ = e;

  const auto J_model = model_->jacobian(q);
  Eigen::MatrixXd J_here;
  if (J_model) {
    if (correction_.size() == 0) correction_ = Eigen::MatrixXd::Zero(J_model->rows(), J_model->cols());
    J_here = *J_model + correction_;
  }
  // The error at the commanded joints: each landing scatters about it, so
  // near the goal the landings are averaged (the motion between them
  // predicted by the Jacobian of the step, with its relative error).
  const bool noise_model = options_.joint_noise_rad > 0 || options_.reading_noise_mm > 0;
  double noise_norm_mm = 0.0;
  if (all_lit && J_here.size() && noise_model) {
    const Eigen::MatrixXd R = observation_covariance(J_here);
    noise_norm_mm = std::sqrt(R.trace());
    if (!aim_q_ || lit_set_changed || aim_covariance_.rows() != R.rows() || jacobian_.size() == 0) {
      aim_ = e;
      aim_covariance_ = R;
    } else {
      filter_aim(e, q, R, jacobian_, *aim_q_, options_.motion_model_error, aim_, aim_covariance_);
    }
    aim_q_ = q;
  } else {
    aim_ = e;
    aim_covariance_.resize(0, 0);
    aim_q_.reset();
  }

  const bool fine = options_.stage == AlignmentStage::fine;
  if (fine && all_lit && e.cwiseAbs().maxCoeff() <= options_.tolerance_mm) {
    if (++within_count_ >= options_.stable_readings) return stop(FineStatus::converged, "");
    step_ = Eigen::VectorXd::Zero(q.size());
    return status_ = FineStatus::settling;
  }
  within_count_ = 0;
  const double norm = e.norm();
  if (best_norm_ == 0.0 || norm < best_norm_) best_norm_ = norm;
  // While searching for a dark PSD the error is relative to a moving point:
  // no divergence test; near the goal the noise alone moves the error by a few sigma.
  const double floor_mm = std::max(options_.divergence_floor_mm, 8.0 * noise_norm_mm);
  if (fine && all_lit && iterations_ >= 2 && norm > options_.divergence_ratio * best_norm_ && norm > floor_mm)
    return stop(FineStatus::diverged, "error grew from " + std::to_string(best_norm_) + " to " + std::to_string(norm) + " mm");
  if (iterations_ >= options_.max_iterations)
    return stop(FineStatus::iteration_limit, std::to_string(iterations_) + " steps, error " + std::to_string(norm) + " mm");

  if (!J_model) return stop(FineStatus::model_failed, "the model cannot trace the chain at these joints");
  jacobian_ = J_here;
  return take_step(q, readings, norm);
}

}  // namespace pointcal::servo
