#pragma once
/// Fine alignment on PSD feedback, in ViSP's task shape: an error (the
/// stacked readings of a target's chain, 2 per PSD, mm; aligned = all zero),
/// a Jacobian d(readings)/dq from the model, corrected by Broyden's update
/// from the observed motion so a wrong fixture estimate or laser mount still
/// converges, a damped least-squares step scaled by a fixed or adaptive gain,
/// saturated to a maximum joint step and kept inside the joint limits.
/// The chain has 2 or 4 rows and the arm 6 joints: the minimum-norm step
/// leaves the slide along the beam and the roll about it untouched to first
/// order (null space), or a secondary task holds them explicitly.
///
/// Units: readings mm, joints rad, Jacobian mm/rad.

#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/servo/cell_model.hpp"

namespace pointcal::servo {

/// What the controller knows about the plant: predicted readings and their
/// Jacobian at joint readings q.
class ReadingModel {
 public:
  virtual ~ReadingModel() = default;
  virtual int rows() const = 0;
  /// Predicted readings (rows()), or nullopt where the model cannot trace them.
  virtual std::optional<Eigen::VectorXd> predict(const Eigen::VectorXd& q) const = 0;
  /// d predict / dq (rows() x N, mm/rad), or nullopt where predict fails nearby.
  virtual std::optional<Eigen::MatrixXd> jacobian(const Eigen::VectorXd& q) const = 0;
  /// Secondary quantities to hold in the null space (for a beam: distance
  /// along it and roll about it), or an empty vector when there are none.
  virtual Eigen::VectorXd secondary(const Eigen::VectorXd& /*q*/) const { return {}; }
};

/// The chain readings under the nominal robot and laser and a fixture
/// estimate: the beam traced through the chain (kinematics::trace_chain);
/// derivatives by central differences. Secondary: the laser origin's
/// distance before chain[0]'s centre (mm) and the roll of the laser's
/// reference axis about the beam (rad, relative to its value at `q_reference`).
class ChainModel final : public ReadingModel {
 public:
  /// Throws std::invalid_argument for an unknown PSD id in the chain.
  ChainModel(const CellModel& model, const kinematics::Target& target, const Eigen::Isometry3d& T_base_fixture,
             const Eigen::VectorXd& q_reference, double difference_step_rad = 1e-6);
  int rows() const override { return 2 * static_cast<int>(T_base_psd_.size()); }
  std::optional<Eigen::VectorXd> predict(const Eigen::VectorXd& q) const override;
  std::optional<Eigen::MatrixXd> jacobian(const Eigen::VectorXd& q) const override;
  Eigen::VectorXd secondary(const Eigen::VectorXd& q) const override;

 private:
  kinematics::RobotModel robot_;
  kinematics::LaserBeam laser_;
  std::vector<Eigen::Isometry3d> T_base_psd_;
  Eigen::Vector3d reference_axis_flange_ = Eigen::Vector3d::UnitX();
  Eigen::Vector3d roll_zero_base_ = Eigen::Vector3d::UnitX();
  double step_rad_;
};

/// ViSP's adaptive gain: lambda(x) = (l0 - linf) exp(-slope0 x / (l0 - linf)) + linf
/// with x the error norm (mm): l0 near the goal, linf far from it, slope0 = -dlambda/dx at 0.
struct AdaptiveGain {
  double at_zero = 1.0;
  double at_infinity = 0.7;
  double slope_at_zero_per_mm = 0.1;
  double operator()(double error_norm_mm) const;
};

enum class NullSpaceTask {
  minimum_motion,  ///< minimum-norm step: no motion in the null space
  hold_line,       ///< secondary task: hold the distance along the beam and the roll about it
};

/// What a FineAlignment controller aligns (FineAlignmentOptions::stage).
enum class AlignmentStage {
  /// The chain's PSD readings to their centres: converged within
  /// `tolerance_mm`, stopped when the error diverges, each lit PSD's light
  /// moved at most `max_reading_step_mm` per step.
  fine,
  /// A camera's estimate of where the spot crosses the first PSD, steered
  /// towards its centre until the caller sees light on the PSD: the
  /// controller never converges on the estimate, makes no divergence test
  /// (the estimate jumps as the tags' view changes) and no reading-step
  /// limit (there is no light on a PSD to lose). coarse_controller_options
  /// (coarse_alignment.hpp) makes this configuration.
  coarse,
};

struct FineAlignmentOptions {
  AlignmentStage stage = AlignmentStage::fine;
  /// Every reading coordinate within this of the centre. The solver uses
  /// the readings wherever they are, so centring need not be tight; it must
  /// not be: each landing scatters the crossings by a few um (the joints'
  /// repeatability), and a tolerance near that scatter keeps re-landing
  /// until a lucky one, a selection the noise model does not know (closed-
  /// loop sigma 1.4-2x too large at 5 um; 50 um, 0.5 % of a 10 mm PSD, is
  /// well inside its linear centre and takes about a quarter of the moves;
  /// docs/MONTECARLO.md).
  double tolerance_mm = 0.05;
  /// Consecutive observations within tolerance to stop. An observation is
  /// expected to be an average of several reads (the session's), so one
  /// within tolerance is a reading within tolerance as measured.
  int stable_readings = 1;
  /// The known noise (0: none modelled). The arm lands with its true joints
  /// scattered by `joint_noise_rad` (1-sigma per joint, drawn afresh per
  /// move, invisible in the readings) and an observation carries
  /// `reading_noise_mm` (1-sigma per coordinate). Near the goal the error
  /// at the commanded joints is then estimated by a Kalman filter over the
  /// landings (the motion between them predicted by the Jacobian), and the
  /// step corrects that estimate instead of one landing's scatter, which
  /// the next move redraws: correcting it would double its variance.
  double joint_noise_rad = 0.0;
  double reading_noise_mm = 0.0;
  /// 1-sigma relative error of the predicted motion J dq between two
  /// observations (the Jacobian's error); it decides how much a far move
  /// forgets of the earlier landings.
  double motion_model_error = 0.1;
  /// Largest predicted change of a lit PSD's reading in one step (mm), so a
  /// step taken on a poor Jacobian cannot carry the light off the active
  /// area; infinity: no limit.
  double max_reading_step_mm = 2.5;
  double max_joint_step_rad = 0.02;  ///< largest change of any joint in one step
  double joint_limit_margin_rad = 0.0;  ///< steps stay this far inside the limits
  bool adaptive = true;          ///< adaptive gain; false: `gain`
  double gain = 1.0;
  AdaptiveGain adaptive_gain;
  double damping = 1e-3;         ///< DLS damping, relative to the largest singular value
  double rank_tolerance = 1e-6;  ///< singular values below this times the largest do not count
  bool broyden = true;           ///< correct the model Jacobian from observed motion
  /// No update unless the model predicts the observed move to change the
  /// readings by at least this (mm): smaller moves are lost in the landing
  /// scatter of the arm's repeatability and PSD noise, and would corrupt J.
  double broyden_min_motion_mm = 0.5;
  NullSpaceTask null_space = NullSpaceTask::minimum_motion;
  double secondary_gain = 0.5;
  /// A chain PSD still dark when the model says the light is on its centre
  /// is searched for: its predicted crossing is steered over a spiral of
  /// rings `search_ring_mm` apart (6 more points per ring) until it lights.
  double search_ring_mm = 3.5;
  int search_rings = 3;
  double search_reached_mm = 0.5;  ///< a search point counts as visited within this
  int max_iterations = 40;       ///< steps before giving up
  double divergence_ratio = 4.0; ///< error norm above this times its best so far ...
  double divergence_floor_mm = 0.05;  ///< ... and above this (and 8 sigma of the known noise): diverged
};

enum class FineStatus {
  stepping,         ///< command `next_joints()`, then call update again
  settling,         ///< within tolerance: read again without moving
  converged,
  diverged,
  iteration_limit,
  joint_limit,      ///< the step is blocked by a joint limit
  lost,             ///< a PSD of the chain that was lit is dark: back off and re-acquire
  model_failed,     ///< the model cannot trace the chain (no Jacobian)
};
const char* to_string(FineStatus status);

class FineAlignment {
 public:
  /// `joint_limits` per joint [min, max] (rad). Throws std::invalid_argument
  /// for options out of range or a limit table of the wrong size.
  FineAlignment(std::shared_ptr<const ReadingModel> model, std::vector<std::pair<double, double>> joint_limits,
                FineAlignmentOptions options = {});

  /// One observation: settled joint readings and the chain's readings
  /// (chain order; nullopt for a PSD not lit). A dark PSD that has never
  /// been lit takes the model's prediction, so the step still steers the
  /// light toward it. Returns what to do next.
  FineStatus update(const Eigen::VectorXd& q, const std::vector<std::optional<Eigen::Vector2d>>& readings);

  /// Resets the stop and divergence state after a back-off; the Broyden
  /// correction and the iteration count are kept. `gain_scale` scales
  /// further steps (halve it after a loss).
  void restart(double gain_scale);

  FineStatus status() const { return status_; }
  const Eigen::VectorXd& next_joints() const { return next_q_; }
  const Eigen::VectorXd& error() const { return error_; }       ///< last stacked readings, mm
  double error_norm() const { return error_.size() ? error_.norm() : 0.0; }
  /// The filtered error at the commanded joints (what the step corrects), mm;
  /// equal to error() without a noise model or away from the goal.
  const Eigen::VectorXd& aim_error() const { return aim_; }
  /// Its covariance (mm^2); empty before the first fully lit observation.
  const Eigen::MatrixXd& aim_covariance() const { return aim_covariance_; }
  /// Covariance of one observation about the error at the commanded joints:
  /// landing scatter J (sigma_q^2 I) J^T plus reading noise (mm^2).
  Eigen::MatrixXd observation_covariance(const Eigen::MatrixXd& J) const;
  bool error_measured() const { return measured_; }             ///< false: some rows were predicted
  double gain() const { return gain_; }                          ///< gain of the last step
  const Eigen::VectorXd& last_step() const { return step_; }     ///< rad
  double last_step_norm() const { return step_.size() ? step_.norm() : 0.0; }
  int rank() const { return rank_; }
  const Eigen::VectorXd& singular_values() const { return singular_values_; }
  /// The Jacobian used for the last step (model + Broyden correction), mm/rad.
  const Eigen::MatrixXd& jacobian() const { return jacobian_; }
  const Eigen::MatrixXd& broyden_correction() const { return correction_; }
  int iterations() const { return iterations_; }
  /// Error norm (mm) at each observation, in order: the alignment log.
  const std::vector<double>& error_history() const { return history_; }
  const std::string& message() const { return message_; }
  /// The last joints at which every PSD lit so far was lit: where to back off to.
  const std::optional<Eigen::VectorXd>& last_good_joints() const { return previous_q_; }

 private:
  FineStatus stop(FineStatus status, std::string message);
  // Steps of update: the stacked error (a status when it stops) and the step from q.
  std::optional<FineStatus> stack_error(const Eigen::VectorXd& q,
                                        const std::vector<std::optional<Eigen::Vector2d>>& readings, Eigen::VectorXd& e,
                                        bool& all_lit);
  FineStatus take_step(const Eigen::VectorXd& q, const std::vector<std::optional<Eigen::Vector2d>>& readings,
                       double norm);

  std::shared_ptr<const ReadingModel> model_;
  std::vector<std::pair<double, double>> limits_;
  FineAlignmentOptions options_;

  FineStatus status_ = FineStatus::stepping;
  Eigen::VectorXd next_q_, error_, step_, singular_values_, secondary_target_, aim_;
  Eigen::MatrixXd jacobian_, correction_, aim_covariance_;
  std::optional<Eigen::VectorXd> aim_q_;  // joints of the last fully lit observation
  std::optional<Eigen::VectorXd> previous_q_, previous_error_;
  std::vector<bool> ever_lit_;
  bool all_lit_before_ = false;
  bool measured_ = false;
  double gain_ = 0.0, gain_scale_ = 1.0, best_norm_ = 0.0;
  int rank_ = 0, iterations_ = 0, within_count_ = 0;
  std::vector<double> history_;
  std::vector<Eigen::Vector2d> search_points_;
  std::size_t search_index_ = 0;
  std::string message_;
};

/// The damped least-squares step -gain * J^+ e with J^+ = V diag(s / (s^2 + l^2)) U^T,
/// l = damping * s_max; fills rank and singular values when given.
Eigen::VectorXd damped_step(const Eigen::MatrixXd& J, const Eigen::VectorXd& e, double gain, double damping,
                            double rank_tolerance, int* rank = nullptr, Eigen::VectorXd* singular_values = nullptr);

/// Scales `step` so that no joint changes by more than `max_step_rad` and
/// q + step stays inside [min + margin, max - margin]; returns the scale (0..1].
/// A scale of 0 means q already sits on a limit the step pushes against.
double saturate_step(const Eigen::VectorXd& q, Eigen::VectorXd& step, double max_step_rad,
                     const std::vector<std::pair<double, double>>& limits, double margin_rad);

}  // namespace pointcal::servo
