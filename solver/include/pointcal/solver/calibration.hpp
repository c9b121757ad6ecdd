#pragma once
/// Joint zero offsets from aligned records (issue 6): one Ceres problem,
/// whitened by the full per-record noise, with identifiability and
/// covariance. A problem description goes in, a result value comes out; no
/// I/O. The online session and `pointcal calibrate` call the same function.
///
/// Units mm and rad; T_a_b maps b to a (CONTRACT.md §1). Joint indices in
/// this interface are 0-based; names in messages are 1-based (delta_1 ...).

#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/solver/link_errors.hpp"
#include "pointcal/solver/parameters.hpp"
#include "pointcal/records/record.hpp"

namespace pointcal::solver {

/// A Gaussian prior on the fixture pose about CalibrationProblem::T_base_fixture_guess:
/// 1-sigma of each translation component (mm) and of the rotation about each
/// base axis (rad; the pose's rotation is exp([w]) R_guess).
struct FixturePosePrior {
  double translation_mm = 0.0;
  double rotation_rad = 0.0;
};

/// What the solver is told: the nominal cell, the records and the noise.
struct CalibrationProblem {
  kinematics::RobotModel robot;        ///< nominal kinematics (any joint count)
  kinematics::LaserBeam laser;         ///< nominal mount; its tolerance is the prior when freed
  kinematics::Fixture fixture;         ///< the drawing; PSD tolerances are priors when freed
  std::vector<records::Record> records;  ///< aligned poses; readings of the target chain's PSDs
  records::HardwareNoise noise;          ///< 1-sigma joint (rad) and PSD (mm) noise
  std::optional<Eigen::Isometry3d> T_base_fixture_guess;  ///< e.g. from vision; tried first, then the closed-form starts
  /// What is known of the fixture pose beyond the records (the servo's
  /// refinement from the few beams aligned so far: the camera's estimate).
  /// Needs T_base_fixture_guess, which is then the only start. Absent: the
  /// records alone place the fixture. The fixture pose's parameters carry no
  /// prior_sigma (their values are not deviations); the prior's rows count in
  /// chi2 and dof.
  std::optional<FixturePosePrior> fixture_prior;
  /// A Gaussian prior at 0 on every free joint offset, 1-sigma in rad (the
  /// servo's refinement: a few beams do not determine them). Absent: none.
  std::optional<double> offset_prior_rad;
  /// `--model full` only: 1-sigma priors of each joint origin's error per
  /// translation component (mm) and per tilt of the axis (rad); absent or 0:
  /// no prior (the data alone decide; what they cannot determine is held).
  std::optional<double> link_tolerance_mm;
  std::optional<double> link_tolerance_rad;
};

enum class RobustLoss { none, huber, cauchy };

struct SolverOptions {
  bool free_psd_geometry = false;   ///< estimate PSD centre (2) and tilt (2) where the PSD has a tolerance
  bool free_laser_mount = false;    ///< estimate the mount's 4 dof when the laser has a tolerance
  std::vector<int> fixed_joints;    ///< 0-based joints whose offset is held at 0
  std::optional<double> offset_bound_rad;  ///< |delta_i| <= bound (e.g. 0.0785); active -> warning
  RobustLoss loss = RobustLoss::none;
  double loss_scale = 3.0;          ///< in whitened units (sigmas)
  bool joint_noise_in_weights = true;  ///< false: weight by PSD noise only (to show what that does)
  int weight_updates = 2;           ///< whitening recomputed at the estimate this many times (>= 1; not re-solved when unchanged)
  int max_iterations = 200;         ///< per Ceres solve
  double null_tolerance = 1e-8;     ///< relative singular value below which a direction is null
  double weak_tolerance = 1e-4;     ///< relative singular value below which it is reported as weak
  double correlation_threshold = 0.9;
  bool analyse = true;              ///< SVD, gauges and covariance (off: estimate only, for benchmarks)
  /// Records (by id) that see a second, independent fixture pose: the model
  /// of a fixture knocked during the session, which the verdict's diagnosis
  /// tries (labels T_base_fixture_2.*). Empty: one pose for every record.
  std::set<int> second_fixture_records;
  /// Distinct fixture minima of the first stage (from the given estimate and
  /// every closed-form candidate) solved to the end; the least chi^2 is kept.
  int max_starts = 3;
  /// Another solution with offsets more than 1 sigma away and chi^2 within
  /// this many units (times the reduced chi^2 when above 1) of the best earns
  /// a warning: 9 is what moving one parameter by 3 sigma costs, a difference
  /// the noise can produce.
  double close_minimum_chi2 = 9.0;
  /// `--model full` (link_errors.hpp): besides the offsets, the errors of
  /// every joint's origin (three translations, two tilts of the axis) that
  /// the records determine. Which: the columns of the column-scaled whitened
  /// data Jacobian at the start of the full solve, taken in the order fixture
  /// pose, PSD and laser deviations, offsets, origin errors joint by joint; a
  /// column within `dependence_tolerance` of the span of those kept before
  /// it is held at 0 and named with its null direction.
  bool full_model = false;
  double dependence_tolerance = 1e-6;
};

/// One free scalar parameter at the solution.
struct NamedParameter {
  std::string name;                   ///< parameter_label(id, fixture)
  double value = 0.0;                 ///< rotations of T_base_fixture: 0, the tangent at the estimate
  std::optional<double> sigma;        ///< 1-sigma; absent when the covariance failed
  std::optional<double> prior_sigma;  ///< its prior's 1-sigma: a tolerance, or offset_prior_rad (none for the fixture pose)
  ParameterId id;                     ///< what it is (parameters.hpp)
};

struct PsdResidual {
  std::string psd;
  Eigen::Vector2d residual_mm = Eigen::Vector2d::Zero();  ///< predicted minus read, PSD frame
};

struct RecordResidual {
  int record_id = 0;
  std::string target;
  std::vector<PsdResidual> psds;
  double whitened_norm = 0.0;  ///< |W r|, in sigmas of the record's full noise
  double loss_weight = 1.0;    ///< rho'(|W r|^2) of the robust loss; 1 without one
};

struct Correlation {
  std::string first, second;
  double rho = 0.0;
};

/// A (near-)null direction of the column-scaled whitened Jacobian.
struct WeakDirection {
  double relative_singular_value = 0.0;
  std::vector<std::pair<std::string, double>> components;  ///< |component| > 0.1, largest first
  std::string description;                                 ///< "0.71 delta_1 - 0.70 T_base_fixture.rot_z ..."
};

struct CalibrationResult {
  std::string method = "full";
  bool converged = false;
  std::string status;                      ///< Ceres' report or why it failed
  /// 0.5 |whitened residual|^2 (incl. priors; through the robust loss, if
  /// any), every record: at the start of the full solve (the fitted fixture
  /// pose, the offsets at 0) and at the end
  double initial_cost = 0.0, final_cost = 0.0;
  int iterations = 0;                      ///< over all stages
  Eigen::VectorXd offsets_rad;             ///< 0 where held fixed
  std::vector<std::optional<double>> offsets_sigma_rad;  ///< nullopt where not estimated
  std::vector<bool> identifiable;
  std::vector<std::string> identifiability;  ///< per joint: why (not) identifiable
  std::vector<std::string> gauges;           ///< offsets held fixed because the SVD found them null
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  /// The second fixture pose, when SolverOptions::second_fixture_records asked for one.
  std::optional<Eigen::Isometry3d> T_base_fixture_2;
  std::vector<NamedParameter> parameters;  ///< every free parameter in label order
  /// The laser mount's deviation from its nominal line (deviated_laser in chain_residual.hpp:
  /// origin moved along e1, e2 in mm, direction turned about e1, e2 in rad); 0 where held.
  Deviation laser_deviation{0.0, 0.0, 0.0, 0.0};
  /// Per fixture PSD (the fixture's order) its deviation from the drawing
  /// (deviated_psd: centre x, y in mm, tilt x, y in rad); 0
  /// where held. Empty: every PSD as drawn.
  std::vector<Deviation> psd_deviations;
  double residual_rms_mm = 0.0;            ///< raw PSD residuals, RMS over coordinates
  std::vector<RecordResidual> records;
  int records_used = 0;
  double chi2 = 0.0;                       ///< sum of squared whitened residuals (data and priors)
  int dof = 0;                             ///< residual count minus free parameters
  double reduced_chi2 = 0.0;               ///< chi2 / dof; ~1 when the noise model fits
  std::vector<std::string> warnings;
  std::vector<int> downweighted_records;   ///< record ids with loss weight < 0.5
  Eigen::MatrixXd offset_correlation;      ///< joints x joints; NaN where not estimated
  /// Covariance of `parameters` (their order; a rotation in the tangent of
  /// Ceres' EigenQuaternionManifold at the estimate: exp of a half angle,
  /// left-multiplied in the base frame); empty when not computed.
  Eigen::MatrixXd parameter_covariance;
  std::vector<Correlation> strong_correlations;  ///< |rho| above the threshold, any parameters
  std::vector<std::string> parameter_names;      ///< columns of the Jacobian analysed
  Eigen::VectorXd singular_values;         ///< of the column-scaled whitened Jacobian, descending
  double condition_number = 0.0;           ///< largest / smallest singular value
  std::vector<WeakDirection> weak_directions;
  /// `--model full` only (empty otherwise): every joint origin's five errors,
  /// held or free, with sigma and identifiability (a free one whose sigma is
  /// above 0.7 of its prior is "mostly its prior" and not identifiable).
  std::vector<LinkParameter> link_parameters;
  /// Per joint E_i (empty for the offsets model): the calibrated FK is
  /// kinematics::with_origin_corrections(robot, E) at q + offsets_rad.
  std::vector<Eigen::Isometry3d> origin_corrections;
};

/// PSD k's deviation in `result` (fixture order); zeros where it was held at
/// the drawing (an empty `psd_deviations`, or k beyond it).
Deviation psd_deviation(const CalibrationResult& result, std::size_t k);

/// The laser mount and the fixture drawing moved by the result's deviations
/// (deviated_laser and deviated_psd of chain_residual.hpp): the cell as the
/// solution sees it; the nominal ones where held.
kinematics::LaserBeam calibrated_laser(const kinematics::LaserBeam& nominal, const CalibrationResult& result);
kinematics::Fixture calibrated_fixture(const kinematics::Fixture& drawing, const CalibrationResult& result);

/// Solves the offsets. Throws std::invalid_argument naming the record for
/// misuse (unknown target, wrong joint count, non-finite numbers, no lit
/// PSD of the chain) and a prior that cannot be used (a fixture prior
/// without a guess, a sigma not positive and finite); numerical outcomes (not converged, rank deficient,
/// covariance failed) are in the result's status and warnings.
CalibrationResult calibrate(const CalibrationProblem& problem, const SolverOptions& options = {});

/// The calibrated arm of a result, to be evaluated at q + offsets_rad: the
/// robot itself for the offsets model; for the full model its general chain
/// with the origin errors of `result.parameters` (by id, so that a moved
/// copy moves the model) or, where absent (held), of `result.link_parameters`.
kinematics::RobotModel calibrated_model(const kinematics::RobotModel& robot, const CalibrationResult& result);

/// The fixture poses (T_base_fixture) the closed-form start proposes from the
/// chain geometry at zero offsets (nominal arm and laser), no estimate needed.
/// Each record whose chain[0] is lit is a beam line (base frame) that
/// crosses chain[0] where its reading says (fixture frame); where chain[1] is
/// lit too, the reflection from that crossing to chain[1]'s gives the
/// incoming direction in the fixture frame (the normal is the bisector of the
/// incoming and reflected rays). The rotation is Wahba's solution over every
/// direction known in both frames: incoming directions, the vector between
/// parallel beams through different points (the V fixture's targets A and B)
/// and differences of PSDs located by least-squares intersection of beams
/// through them (one-PSD targets); the translation the least-squares fit of
/// the crossings onto their beams. With exact records at zero offsets the
/// pose is exact. One direction only (a single two-PSD target) leaves the
/// rotation about the beam free: then a ring of 12 rotations about it. Where
/// all beams are parallel, the position along them is free too: the nearest
/// crossing is put 100 mm beyond its laser origin. Empty when no record has
/// chain[0] lit or nothing fixes a direction. Exposed for tests and the servo
/// planner.
std::vector<Eigen::Isometry3d> fixture_pose_candidates(const CalibrationProblem& problem);

}  // namespace pointcal::solver
