#pragma once
/// The residual of one aligned record (issue 6): for each lit PSD of the
/// record's target chain, the predicted crossing of the beam minus the
/// reading, in that PSD's frame (mm), whitened by a constant square-root
/// information matrix. Auto-diffed step by step (Evaluate, chain_cost.cpp;
/// operator() through Ceres' dynamic auto-diff, chain_autodiff.cpp, is the
/// second implementation), except the arm: its forward kinematics runs in double
/// and enters through the joint twists (exact).
///
/// Parameter blocks, in this order (n = joint count, m = chain length used):
///   [0, n)       delta_i            zero offset of joint i (rad), size 1 each
///   n            q_base_fixture     rotation of T_base_fixture, Eigen order x y z w, size 4
///   n + 1        t_base_fixture     translation of T_base_fixture (mm), size 3
///   n + 2 + k    psd deviation of chain[k], size 4: centre offset (x, y) in the
///                PSD's drawn plane (mm), tilt about the drawn x and y axes (rad):
///                T_fixture_psd = T_fixture_psd_drawn * Trans(x, y, 0) * Rot([tx, ty, 0])
///   n + 2 + m    laser mount deviation, size 4: origin moved along e1, e2 (mm),
///                direction rotated about e1, e2 (rad), with (e1, e2, d) = laser_mount_basis(d)
///   n + 3 + m    (`--model full` only) the origin errors of every joint, size 5 n:
///                joint i's x, y, z (mm), tilt_u, tilt_v (rad) at 5 i (link_errors.hpp),
///                E_i = origin_correction(...); the arm is with_origin_corrections(robot, E)

#include <memory>
#include <optional>
#include <span>
#include <type_traits>
#include <vector>

#include <ceres/cost_function.h>
#include <ceres/jet.h>
#include <ceres/rotation.h>
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/jacobian.hpp"
#include "pointcal/kinematics/laser_beam.hpp"
#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/solver/link_errors.hpp"

namespace pointcal::solver {

/// Columns e1, e2, d: an orthonormal frame about the unit laser direction d,
/// e1 from the flange axis least aligned with d. The mount's 4 dof live in it.
inline Eigen::Matrix3d laser_mount_basis(const Eigen::Vector3d& direction_flange) {
  const Eigen::Vector3d d = direction_flange.normalized();
  Eigen::Index axis = 0;
  d.cwiseAbs().minCoeff(&axis);
  Eigen::Vector3d e1 = Eigen::Vector3d::Unit(axis);
  e1 = (e1 - e1.dot(d) * d).normalized();
  Eigen::Matrix3d B;
  B << e1, d.cross(e1), d;
  return B;
}

/// A PSD frame moved by a 4-dof deviation block (see the file comment).
template <typename T>
kinematics::Isometry3<T> deviated_psd(const Eigen::Isometry3d& T_fixture_psd_drawn, const T* deviation) {
  const T angle_axis[3] = {deviation[2], deviation[3], T(0)};
  kinematics::Isometry3<T> D = kinematics::Isometry3<T>::Identity();
  kinematics::Matrix3<T> R;
  ceres::AngleAxisToRotationMatrix(angle_axis, R.data());  // column-major, as Eigen's default
  D.linear() = R;
  D.translation() = kinematics::Vector3<T>(deviation[0], deviation[1], T(0));
  return kinematics::cast_isometry<T>(T_fixture_psd_drawn) * D;
}

/// The laser line in the flange frame moved by a 4-dof mount deviation.
template <typename T>
kinematics::Ray<T> deviated_laser(const kinematics::LaserBeam& nominal, const Eigen::Matrix3d& basis,
                                  const T* deviation) {
  const Eigen::Vector3d e1 = basis.col(0), e2 = basis.col(1), d = basis.col(2);
  kinematics::Ray<T> ray;
  ray.origin = nominal.origin_flange_mm.cast<T>() + deviation[0] * e1.cast<T>() + deviation[1] * e2.cast<T>();
  const kinematics::Vector3<T> axis = deviation[2] * e1.cast<T>() + deviation[3] * e2.cast<T>();
  const kinematics::Vector3<T> d_nominal = d.cast<T>();
  ceres::AngleAxisRotatePoint(axis.data(), d_nominal.data(), ray.direction.data());
  return ray;
}

/// The value of a scalar: itself for double, the real part of a Jet.
inline double value_of(double x) { return x; }
template <typename T, int N> double value_of(const ceres::Jet<T, N>& x) { return x.a; }

/// One record's chain residual. Holds its measurement and constants only.
class ChainResidual {
 public:
  static constexpr int kStride = 8;  ///< Jet width of the dynamic auto-diff

  /// `T_fixture_psd_drawn[k]` (rigid: orthonormal rotations, as the file
  /// readers make them) are the drawn frames of the chain's PSDs up to
  /// the last lit one; `lit[k]` says which have a reading; `readings_mm`
  /// holds the lit ones in chain order; `joints_q_rad` the joint readings;
  /// `sqrt_information` (2 * lit count square) multiplies the raw residual.
  /// `link_tilt_axes` (link_errors.hpp, one pair per joint) adds the block of
  /// the origin errors (`--model full`); empty: the offsets model. With
  /// them, `general_chain` is `kinematics::to_general_chain(*robot)` where
  /// the caller has it (one for many records), else made here.
  ChainResidual(std::shared_ptr<const kinematics::RobotModel> robot, const kinematics::LaserBeam& laser,
                std::vector<Eigen::Isometry3d> T_fixture_psd_drawn, std::vector<bool> lit,
                Eigen::VectorXd joints_q_rad, std::vector<Eigen::Vector2d> readings_mm,
                Eigen::MatrixXd sqrt_information,
                std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> link_tilt_axes = {},
                std::shared_ptr<const kinematics::RobotModel> general_chain = nullptr)
      : robot_(std::move(robot)),
        tilt_axes_(std::move(link_tilt_axes)),
        laser_(laser),
        laser_basis_(laser_mount_basis(laser.direction_flange)),
        T_fixture_psd_drawn_(std::move(T_fixture_psd_drawn)),
        lit_(std::move(lit)),
        q_(std::move(joints_q_rad)),
        readings_(std::move(readings_mm)),
        sqrt_information_(std::move(sqrt_information)) {
    if (with_links())
      general_ = general_chain ? std::move(general_chain)
                               : std::make_shared<const kinematics::RobotModel>(kinematics::to_general_chain(*robot_));
    block_sizes_.assign(static_cast<std::size_t>(joint_count()), 1);
    block_sizes_.push_back(4);
    block_sizes_.push_back(3);
    for (int k = 0; k < chain_length(); ++k) block_sizes_.push_back(4);
    block_sizes_.push_back(4);
    if (with_links()) block_sizes_.push_back(kLinkComponents * joint_count());
  }

  int joint_count() const { return robot_->joint_count(); }
  int chain_length() const { return static_cast<int>(T_fixture_psd_drawn_.size()); }
  int residual_count() const { return 2 * static_cast<int>(readings_.size()); }
  bool with_links() const { return !tilt_axes_.empty(); }

  /// The parameter block sizes in order (see the file comment).
  const std::vector<int>& block_sizes() const { return block_sizes_; }

  /// The residual on Ceres' Jets, for its dynamic auto-diff (CreateAutoDiff,
  /// the only caller). Defined in chain_autodiff.cpp, the one translation
  /// unit that instantiates it: its Jets would cost every file including
  /// this header several seconds of compile time.
  template <typename T> bool operator()(T const* const* parameters, T* residuals) const;

  /// The cost function of this residual (caller owns it), the one the solver
  /// uses: `Evaluate` below.
  static ceres::CostFunction* Create(const ChainResidual& residual);

  /// The same residual through Ceres' dynamic auto-diff of operator() (caller
  /// owns it): a second implementation of the Jacobian, which the tests
  /// compare `Create`'s with.
  static ceres::CostFunction* CreateAutoDiff(const ChainResidual& residual);

  /// The residual and, where `jacobians` and `jacobians[b]` are non-null,
  /// the Jacobian blocks (row-major), as ceres::CostFunction::Evaluate. The
  /// arm in double with its twists, as operator(); the rest by the chain
  /// rule through small fixed-size Jets, one step at a time (chain_cost.cpp):
  /// the laser mount (4), the beam into the fixture frame (the pose's 7),
  /// each PSD's crossing and reflection (the incoming ray's 6 and the PSD's
  /// 4). The PSDs are traced in the fixture frame, operator() traces them in
  /// the base frame: the same residual to rounding (about 1e-13 mm).
  /// The last evaluation with derivatives is kept (its values, residuals
  /// and every block's Jacobian) and returned again for a call with
  /// derivatives at the same values: the solver asks for the Jacobian where
  /// it already has it (the start of a solve after the gauge check, the
  /// analysis after a solve's last step, the weights after the analysis).
  /// A call without derivatives is always evaluated.
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const;

 private:
  /// The arm at one evaluation's values: joints q + delta and (full model)
  /// the origin errors' values; its flange pose and, for Jet evaluations,
  /// the geometric Jacobian and the link frames.
  struct ArmState {
    Eigen::VectorXd joints;
    std::vector<double> links;
    std::optional<kinematics::RobotModel> corrected;  ///< with links: the corrected general chain
    Eigen::Isometry3d T_base_flange = Eigen::Isometry3d::Identity();
    kinematics::Matrix6X J;
    std::vector<Eigen::Isometry3d> frames;  ///< for Jet evaluations: kinematics::link_frames
    bool with_derivatives = false;
    bool valid = false;
  };

  /// The arm at `parameters`' values, computed again only when they differ
  /// from the last evaluation's (Ceres evaluates an accepted step again with
  /// derivatives; dynamic auto-diff calls operator() once per Jet stride
  /// with the same values). Not for concurrent use: every
  /// residual block gets a cost function of its own (Create), never shared
  /// between blocks, and the solver runs Ceres with num_threads = 1.
  template <typename T> const ArmState& arm_at(T const* const* parameters, bool derivatives) const {
    const int n = joint_count(), m = chain_length();
    const int link_count = with_links() ? kLinkComponents * n : 0;
    const T* links = with_links() ? parameters[n + 3 + m] : nullptr;
    ArmState& a = arm_;
    // Compared in place: no allocation on the evaluations that find the arm unchanged.
    bool same_arm = a.valid && a.joints.size() == n && static_cast<int>(a.links.size()) == link_count;
    for (int i = 0; same_arm && i < n; ++i) same_arm = a.joints[i] == q_[i] + value_of(parameters[i][0]);
    for (int k = 0; same_arm && k < link_count; ++k) same_arm = a.links[static_cast<std::size_t>(k)] == value_of(links[k]);
    if (same_arm && (a.with_derivatives || !derivatives)) return a;
    a.valid = false;  // until the arm below is complete (a throw leaves no half-updated state behind)
    if (!same_arm) {  // else only the derivatives are missing (a solver's step is evaluated without, then with them)
      a.joints.resize(n);
      for (int i = 0; i < n; ++i) a.joints[i] = q_[i] + value_of(parameters[i][0]);
      a.links.resize(static_cast<std::size_t>(link_count));
      for (int k = 0; k < link_count; ++k) a.links[static_cast<std::size_t>(k)] = value_of(links[k]);
      a.corrected.reset();
      if (with_links()) a.corrected = corrected_arm(a.links);
    }
    const kinematics::RobotModel& model = a.corrected ? *a.corrected : *robot_;
    if (derivatives) {  // one pass of forward kinematics for the pose and the twists
      kinematics::link_frames(model, a.joints, a.frames);
      a.T_base_flange = a.frames.back() * model.T_linkN_flange;
      kinematics::geometric_jacobian(model, a.frames, a.J);
    } else {
      a.T_base_flange = kinematics::flange_pose(model, a.joints);
    }
    a.with_derivatives = derivatives;
    a.valid = true;
    return a;
  }

  /// The nominal arm with the origin errors of `links` (their values).
  kinematics::RobotModel corrected_arm(const std::vector<double>& links) const {
    std::vector<Eigen::Isometry3d> E;
    for (int i = 0; i < joint_count(); ++i)
      E.push_back(origin_correction(&links[static_cast<std::size_t>(kLinkComponents * i)], tilt_axes_[static_cast<std::size_t>(i)]));
    return kinematics::with_origin_corrections(*general_, E);  // the general chain once, not per evaluation
  }

  /// The beam's derivative with respect to each origin error: joint i's
  /// corrected origin frame O_i' = O_i E_i (base frame R', o'), E_i =
  /// Trans(t) Rot(r). A translation t_k moves every point by R_Oi e_k
  /// (R_Oi = R' R_E^T, the frame before E); a tilt moves it by the rotation
  /// R' J_r(r) u (or v) about o' (J_r the right Jacobian of SO(3)): exact.
  /// `add_twist(v, w, p, c)` is called with the twist of origin error c
  /// (kLinkComponents i + component) at the arm's values.
  template <typename AddTwist> void add_link_twists(const ArmState& arm, AddTwist& add_twist) const {
    for (int i = 0; i < joint_count(); ++i) {
      const kinematics::JointDh& j = arm.corrected->joints[static_cast<std::size_t>(i)];
      const Eigen::Matrix3d R = arm.frames[static_cast<std::size_t>(i)].linear() * j.origin_rotation;
      const Eigen::Vector3d o = arm.frames[static_cast<std::size_t>(i)] * j.origin_translation_mm;
      const auto& [u, v] = tilt_axes_[static_cast<std::size_t>(i)];
      const int first = kLinkComponents * i;
      const double* x = arm.links.data() + first;
      const Eigen::Vector3d r = x[3] * u + x[4] * v;
      const Eigen::Matrix3d R_E = r.norm() > 0 ? Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix()
                                               : Eigen::Matrix3d::Identity();
      const Eigen::Matrix3d R_before = R * R_E.transpose();
      const Eigen::Matrix3d J_r = so3_right_jacobian(r);
      for (int k = 0; k < 3; ++k) add_twist(R_before.col(k), Eigen::Vector3d::Zero(), o, first + k);
      add_twist(Eigen::Vector3d::Zero(), R * J_r * u, o, first + 3);
      add_twist(Eigen::Vector3d::Zero(), R * J_r * v, o, first + 4);
    }
  }

  std::shared_ptr<const kinematics::RobotModel> robot_;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> tilt_axes_;
  kinematics::LaserBeam laser_;
  Eigen::Matrix3d laser_basis_;
  std::vector<Eigen::Isometry3d> T_fixture_psd_drawn_;
  std::vector<bool> lit_;
  Eigen::VectorXd q_;
  std::vector<Eigen::Vector2d> readings_;
  Eigen::MatrixXd sqrt_information_;
  std::shared_ptr<const kinematics::RobotModel> general_;  // with links: the arm as a general chain
  std::vector<int> block_sizes_;
  /// Evaluate with (D) or without the Jacobian (chain_cost.cpp), in steps:
  /// the beam into the fixture frame, trace_psds along the chain (raw_ and,
  /// with D, the readings' derivatives), write_jacobians.
  template <bool D> bool evaluate(double const* const* parameters, double* residuals, double** jacobians) const;
  template <bool D> bool trace_psds(double const* const* parameters, kinematics::Ray<double> entering) const;
  /// The beam entering the fixture frame and its derivatives (rows: origin, direction).
  struct EnteringRay {
    kinematics::Ray<double> base;              ///< the beam in the base frame
    Eigen::Matrix3d R_fixture_base;            ///< the fixture pose's rotation, inverted
    Eigen::Matrix<double, 6, 4> by_mount;      ///< d(base beam) / d(laser mount deviation)
    Eigen::Matrix<double, 6, 4> by_rotation;   ///< d(entering ray) / d(the pose's quaternion)
    Eigen::Matrix<double, 6, 3> by_translation;  ///< d(entering ray) / d(the pose's translation)
  };
  void write_jacobians(const ArmState& arm, const EnteringRay& entering, double** jacobians) const;

  mutable ArmState arm_;                                    // the last evaluation's arm (arm_at)
  /// Evaluate's last evaluation with derivatives (see Evaluate). A copy
  /// starts empty: `pointers` point into the storage of the one copied.
  struct Evaluated {
    Evaluated() = default;
    Evaluated(const Evaluated&) {}
    Evaluated& operator=(const Evaluated&) {
      *this = Evaluated();
      return *this;
    }
    Evaluated(Evaluated&&) = default;
    Evaluated& operator=(Evaluated&&) = default;
    std::vector<double> values;                 ///< every block's values, in order
    std::vector<double> residuals;
    std::vector<std::vector<double>> jacobians;  ///< every block's, row-major
    std::vector<double*> pointers;               ///< to each of `jacobians`
    bool valid = false;
  };
  bool at_evaluated(double const* const* parameters) const;  // whether `parameters` are last_'s values
  mutable Evaluated last_;
  mutable Eigen::MatrixXd raw_derivative_, whitened_;  // Evaluate's, sized once
  mutable Eigen::MatrixXd w_by_entry_, w_by_base_, w_by_deviation_;  // write_jacobians', sized once
  mutable Eigen::VectorXd raw_;
  mutable std::vector<Eigen::Matrix<double, 6, 4>> deviation_scratch_;
};

}  // namespace pointcal::solver
