// The full model of issue 6. Stages: a fixture pose start (given or closed
// form), the fixture alone with offsets at zero, then everything; whitening
// recomputed at the estimate; gauges found from the SVD and held fixed;
// covariance on the whitened problem.
#include "pointcal/solver/calibration.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "pointcal/solver/chain_residual.hpp"
#include "parameter_layout.hpp"
#include "prepared_records.hpp"

namespace pointcal::solver {

namespace {

using detail::PreparedRecord;

/// Gaussian prior on a 4-dof deviation: residual_i = value_i / sigma_i.
struct DeviationPrior {
  std::array<double, 4> inverse_sigma;
  template <typename T> bool operator()(const T* deviation, T* residual) const {
    for (int i = 0; i < 4; ++i) residual[i] = deviation[i] * inverse_sigma[i];
    return true;
  }
  static ceres::CostFunction* Create(const std::array<double, 4>& sigma) {
    DeviationPrior prior;
    for (int i = 0; i < 4; ++i) prior.inverse_sigma[i] = 1.0 / sigma[i];
    return new ceres::AutoDiffCostFunction<DeviationPrior, 4, 4>(new DeviationPrior(prior));
  }
};

/// Gaussian prior on one scalar at 0: residual = value / sigma (a joint offset).
struct ScalarPrior {
  double inverse_sigma;
  template <typename T> bool operator()(const T* value, T* residual) const {
    residual[0] = value[0] * inverse_sigma;
    return true;
  }
  static ceres::CostFunction* Create(double sigma) {
    return new ceres::AutoDiffCostFunction<ScalarPrior, 1, 1>(new ScalarPrior{1.0 / sigma});
  }
};

/// Gaussian prior on the fixture pose about a guess (FixturePosePrior):
/// residuals w / sigma_rad with exp([w]) = R R_guess^T, then (t - t_guess) / sigma_mm.
/// The quaternion block is Eigen's order (x y z w), as State stores it.
struct FixturePrior {
  Eigen::Quaterniond guess_inverse;
  Eigen::Vector3d guess_translation;
  double inverse_mm, inverse_rad;
  template <typename T> bool operator()(const T* q, const T* t, T* residual) const {
    const Eigen::Quaternion<T> relative = Eigen::Quaternion<T>(q[3], q[0], q[1], q[2]) * guess_inverse.cast<T>();
    const T wxyz[4] = {relative.w(), relative.x(), relative.y(), relative.z()};
    T w[3];
    ceres::QuaternionToAngleAxis(wxyz, w);  // exact derivatives at the guess itself (Taylor branch)
    for (int i = 0; i < 3; ++i) {
      residual[i] = w[i] * inverse_rad;
      residual[3 + i] = (t[i] - guess_translation[i]) * inverse_mm;
    }
    return true;
  }
  static ceres::CostFunction* Create(const Eigen::Isometry3d& guess, const FixturePosePrior& sigma) {
    auto* prior = new FixturePrior{Eigen::Quaterniond(guess.linear()).normalized().inverse(), guess.translation(),
                                   1.0 / sigma.translation_mm, 1.0 / sigma.rotation_rad};
    return new ceres::AutoDiffCostFunction<FixturePrior, 6, 4, 3>(prior);
  }
};

/// Gaussian prior on the free origin errors (`--model full`): residual k =
/// x[index_k] / sigma_k over the one block of all 5 n of them.
class LinkPrior : public ceres::CostFunction {
 public:
  LinkPrior(int size, std::vector<int> index, std::vector<double> sigma)
      : size_(size), index_(std::move(index)), sigma_(std::move(sigma)) {
    set_num_residuals(static_cast<int>(index_.size()));
    mutable_parameter_block_sizes()->push_back(size);
  }
  bool Evaluate(double const* const* x, double* residuals, double** jacobians) const override {
    for (std::size_t k = 0; k < index_.size(); ++k) residuals[k] = x[0][index_[k]] / sigma_[k];
    if (jacobians && jacobians[0]) {
      std::fill(jacobians[0], jacobians[0] + index_.size() * static_cast<std::size_t>(size_), 0.0);
      for (std::size_t k = 0; k < index_.size(); ++k) jacobians[0][k * static_cast<std::size_t>(size_) + index_[k]] = 1.0 / sigma_[k];
    }
    return true;
  }

 private:
  int size_;
  std::vector<int> index_;
  std::vector<double> sigma_;
};

/// Every estimated quantity, in storage that outlives each ceres::Problem.
struct State {
  std::vector<double> offsets;                 // one block of 1 per joint
  std::array<double, 4> q_base_fixture{0, 0, 0, 1};  // x y z w
  std::array<double, 3> t_base_fixture{0, 0, 0};
  std::array<double, 4> q_base_fixture_2{0, 0, 0, 1};  // SolverOptions::second_fixture_records
  std::array<double, 3> t_base_fixture_2{0, 0, 0};
  std::vector<std::array<double, 4>> psd_deviation;  // per fixture PSD
  std::array<double, 4> laser_deviation{0, 0, 0, 0};
  std::vector<double> link;  // `--model full`: 5 n origin errors (link_errors.hpp); empty otherwise

  Eigen::Isometry3d T_base_fixture() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(q_base_fixture[3], q_base_fixture[0], q_base_fixture[1], q_base_fixture[2])
                     .normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(t_base_fixture[0], t_base_fixture[1], t_base_fixture[2]);
    return T;
  }
  Eigen::Isometry3d T_base_fixture_2() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::Quaterniond(q_base_fixture_2[3], q_base_fixture_2[0], q_base_fixture_2[1], q_base_fixture_2[2])
                     .normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(t_base_fixture_2[0], t_base_fixture_2[1], t_base_fixture_2[2]);
    return T;
  }
  void set_T_base_fixture(const Eigen::Isometry3d& T) {
    const Eigen::Quaterniond q(T.linear());
    q_base_fixture = {q.x(), q.y(), q.z(), q.w()};
    t_base_fixture = {T.translation().x(), T.translation().y(), T.translation().z()};
    q_base_fixture_2 = q_base_fixture;
    t_base_fixture_2 = t_base_fixture;
  }
};

/// Which blocks are free in a stage.
struct Freedom {
  std::vector<bool> offset;  // per joint
  bool fixture = true;
  std::vector<bool> psd;     // per fixture PSD
  bool laser = false;
  std::vector<bool> link;    // per origin error (5 n, `--model full`); empty otherwise
};

/// A cost function that evaluates another it does not own: the problem
/// built for each solve owns this small forwarder, FullModel keeps the
/// record's cost (and its cached arm) from one problem to the next.
class ForwardedCost final : public ceres::CostFunction {
 public:
  explicit ForwardedCost(const ceres::CostFunction& cost) : cost_(cost) {
    set_num_residuals(cost.num_residuals());
    *mutable_parameter_block_sizes() = cost.parameter_block_sizes();
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    return cost_.Evaluate(parameters, residuals, jacobians);
  }

 private:
  const ceres::CostFunction& cost_;
};

struct Svd {
  Eigen::VectorXd singular_values;  // descending, of the column-scaled Jacobian
  Eigen::MatrixXd V;
  Eigen::VectorXd scale;            // the column norms the Jacobian was divided by (1 for a zero column)
  double condition = 0;
};

struct Built {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<ceres::ResidualBlockId> data_blocks;  // one per record
  std::vector<ceres::ResidualBlockId> prior_blocks;
  std::vector<double*> free_blocks;                  // label order
  std::vector<std::string> labels;                   // one per tangent coordinate: parameter_label(ids[k])
  std::vector<ParameterId> ids;                      // one per tangent coordinate
  std::vector<std::optional<double>> prior_sigma;    // one per tangent coordinate
  std::vector<int> link_free;                        // free origin errors, in their labels' order
  int offset_columns = 0;                            // the first labels are the free offsets'
  int link_first_column = -1;                        // where the origin errors' labels start (-1: none)
  int data_residuals = 0;
  Eigen::MatrixXd jacobian;  // whitened_jacobian's, at the values of the last solve
  bool jacobian_current = false;
  std::optional<Svd> analysis;  // analyse(jacobian), while jacobian_current (analysis_at)
};

/// One more free tangent coordinate of `b`: what it is, its label and its prior.
void add_column(Built& b, const ParameterId& id, const std::optional<double>& prior_sigma,
                const kinematics::Fixture& fixture) {
  b.ids.push_back(id);
  b.labels.push_back(parameter_label(id, fixture));
  b.prior_sigma.push_back(prior_sigma);
}

/// Ends a solve at the first step whose change of the cost is within its
/// rounding (kRoundingCost of the cost, accepted or not): the cost can no
/// longer tell the two points apart, and every step after it would chase
/// rounding. Measured on 1024 records: the second weight pass took 11
/// iterations, the last 8 of them such steps, 7 rejected.
class StopAtRounding final : public ceres::IterationCallback {
 public:
  static constexpr double kRoundingCost = 1e-12;
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (s.iteration > 0 && std::abs(s.cost_change) <= kRoundingCost * s.cost) return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    return ceres::SOLVER_CONTINUE;
  }
};

/// A solve that ended by its tolerances or at rounding (StopAtRounding).
bool converged(const ceres::Solver::Summary& s) {
  return s.IsSolutionUsable() && (s.termination_type == ceres::CONVERGENCE || s.termination_type == ceres::USER_SUCCESS);
}

class FullModel {
 public:
  FullModel(const CalibrationProblem& problem, const SolverOptions& options, std::vector<PreparedRecord> records)
      : problem_(problem),
        options_(options),
        robot_(std::make_shared<const kinematics::RobotModel>(problem.robot)),
        records_(std::move(records)),
        layout_(detail::parameter_layout(problem, options, records_)),
        sqrt_information_(records_.size()) {
    if (options.full_model) {
      tilt_axes_ = link_tilt_axes(problem.robot);
      general_ = std::make_shared<const kinematics::RobotModel>(kinematics::to_general_chain(problem.robot));
    }
  }

  const std::vector<PreparedRecord>& records() const { return records_; }

  /// The records the fixture-alone stage fits (fit_fixture): all of them up
  /// to kFixtureStageRecords; beyond, about that many spread evenly over
  /// each group of records that share a target and a fixture pose, each
  /// group its share and at least min(its size, 8) (so more than 64 where
  /// there are many small groups). Seven pose coordinates need far fewer
  /// records than a calibration; the full solve that follows starts from
  /// the fitted pose with every record, and a pose at which any record's
  /// beam misses its PSDs is no start.
  static constexpr std::size_t kFixtureStageRecords = 64;
  std::vector<std::size_t> fixture_stage_records() const {
    std::map<std::pair<std::string, bool>, std::vector<std::size_t>> by_group;
    for (std::size_t r = 0; r < records_.size(); ++r)
      by_group[{records_[r].target, options_.second_fixture_records.count(records_[r].record_id) > 0}].push_back(r);
    std::vector<std::vector<std::size_t>> groups;
    for (auto& [key, members] : by_group) groups.push_back(std::move(members));
    std::vector<std::size_t> out = detail::spread_over_groups(groups, kFixtureStageRecords);
    std::sort(out.begin(), out.end());
    return out;
  }
  const detail::ParameterLayout& layout() const { return layout_; }

  /// A residual of record r with the given whitening (identity for raw residuals).
  ChainResidual residual(std::size_t r, const Eigen::MatrixXd& W) const {
    const PreparedRecord& rec = records_[r];
    std::vector<Eigen::Isometry3d> drawn;
    for (int psd : rec.chain_psd) drawn.push_back(problem_.fixture.psds[static_cast<std::size_t>(psd)].T_fixture_psd);
    return ChainResidual(robot_, problem_.laser, drawn, rec.lit, rec.joints_q_rad, rec.readings_mm, W, tilt_axes_,
                         general_);
  }

  std::vector<double*> blocks_of(std::size_t r, State& s) const {
    std::vector<double*> blocks;
    for (double& d : s.offsets) blocks.push_back(&d);
    const bool second = options_.second_fixture_records.count(records_[r].record_id) > 0;
    blocks.push_back(second ? s.q_base_fixture_2.data() : s.q_base_fixture.data());
    blocks.push_back(second ? s.t_base_fixture_2.data() : s.t_base_fixture.data());
    for (int psd : records_[r].chain_psd) blocks.push_back(s.psd_deviation[static_cast<std::size_t>(psd)].data());
    blocks.push_back(s.laser_deviation.data());
    if (!tilt_axes_.empty()) blocks.push_back(s.link.data());
    return blocks;
  }

  /// Raw residual (mm) of record r and its Jacobian with respect to the
  /// readings q (= with respect to the offsets, since theta = q + delta).
  bool raw_residual(std::size_t r, State& s, Eigen::VectorXd& e, Eigen::MatrixXd* J_q) const {
    return evaluate_offsets(kept_cost(raw_costs_, r, nullptr), r, s, e, J_q);
  }

  /// The raw residual's Jacobian with respect to the joint readings of
  /// record r at `s` (= with respect to the offsets). From the whitened
  /// cost where it has one, unwhitened (W^-1 of its Jacobian): after a solve
  /// that cost already holds the Jacobian at the solution (ChainResidual::
  /// Evaluate keeps it), where the raw one would evaluate the record again.
  bool joint_jacobian(std::size_t r, State& s, Eigen::MatrixXd& J_q) const {
    Eigen::VectorXd e;
    if (r >= whitened_costs_.size() || !whitened_costs_[r]) return raw_residual(r, s, e, &J_q);
    Eigen::MatrixXd J_w;
    if (!evaluate_offsets(*whitened_costs_[r], r, s, e, &J_w)) return false;
    J_q = sqrt_information_[r].partialPivLu().solve(J_w);  // W is square and invertible (whitening)
    return true;
  }

  /// Record r's whitened cost function (its current sqrt_information_),
  /// made on first use and kept until its weights change (update_weights).
  const ceres::CostFunction& whitened_cost(std::size_t r) const {
    return kept_cost(whitened_costs_, r, &sqrt_information_[r]);
  }

  /// Whether every record's beam reaches each PSD of its chain at `s`.
  bool traces_every_record(State& s) const {
    Eigen::VectorXd e;
    for (std::size_t r = 0; r < records_.size(); ++r)
      if (!raw_residual(r, s, e, nullptr)) return false;
    return true;
  }

  /// Recomputes each record's whitening at the estimate: the covariance of the
  /// raw residual is sigma_psd^2 / N I + sigma_q^2 J_q J_q^T (N the reads
  /// averaged into each reading; errors in variables, linearised at the
  /// estimate); W = chol(C^-1)^T so that W^T W = C^-1.
  /// Of every record, or of `subset` (record indices) when given; whether
  /// any changed (they cannot without joint noise: then only the reading
  /// sigmas weigh).
  bool update_weights(State& s, const std::vector<std::size_t>* subset = nullptr) {
    bool changed = false;
    const double s_q2 = options_.joint_noise_in_weights ? problem_.noise.joint_rad * problem_.noise.joint_rad : 0.0;
    const std::size_t count = subset ? subset->size() : records_.size();
    for (std::size_t i = 0; i < count; ++i) {
      const std::size_t r = subset ? (*subset)[i] : i;
      Eigen::MatrixXd J_q;
      const bool with_joints = s_q2 > 0 && joint_jacobian(r, s, J_q);
      Eigen::MatrixXd W =
          detail::whitening(records_[r].residual_covariance(problem_.noise.psd_mm, with_joints ? s_q2 : 0.0, J_q));
      if (W.rows() != sqrt_information_[r].rows() || W.cols() != sqrt_information_[r].cols() ||
          W != sqrt_information_[r]) {
        changed = true;
        sqrt_information_[r] = std::move(W);
        if (r < whitened_costs_.size()) whitened_costs_[r].reset();  // made again with the new weights
      }
    }
    return changed;
  }

  /// The problem over every record, or over `subset` (record indices) when given.
  Built build(State& s, const Freedom& f, bool with_loss, const std::vector<std::size_t>* subset = nullptr) const {
    Built b;
    ceres::Problem::Options po;
    b.problem = std::make_unique<ceres::Problem>(po);
    ceres::Problem& p = *b.problem;
    const std::size_t count = subset ? subset->size() : records_.size();
    for (std::size_t i = 0; i < count; ++i) {
      const std::size_t r = subset ? (*subset)[i] : i;
      ceres::LossFunction* loss = nullptr;
      if (with_loss && options_.loss == RobustLoss::huber) loss = new ceres::HuberLoss(options_.loss_scale);
      if (with_loss && options_.loss == RobustLoss::cauchy) loss = new ceres::CauchyLoss(options_.loss_scale);
      const ceres::CostFunction& cost = whitened_cost(r);
      b.data_residuals += cost.num_residuals();
      b.data_blocks.push_back(p.AddResidualBlock(new ForwardedCost(cost), loss, blocks_of(r, s)));
    }
    for (double* q : {s.q_base_fixture.data(), s.q_base_fixture_2.data()})
      if (p.HasParameterBlock(q)) p.SetManifold(q, new ceres::EigenQuaternionManifold);
    const int n = robot_->joint_count();
    for (int i = 0; i < n; ++i) {
      double* d = &s.offsets[static_cast<std::size_t>(i)];
      if (!f.offset[i]) {
        p.SetParameterBlockConstant(d);
        continue;
      }
      if (options_.offset_bound_rad) {
        p.SetParameterLowerBound(d, 0, -*options_.offset_bound_rad);
        p.SetParameterUpperBound(d, 0, *options_.offset_bound_rad);
      }
      b.free_blocks.push_back(d);
      const detail::LayoutColumn& column = layout_[layout_.offset(i)];
      if (column.prior_sigma)
        b.prior_blocks.push_back(p.AddResidualBlock(ScalarPrior::Create(*column.prior_sigma), nullptr, d));
      add_column(b, column.id, column.prior_sigma, problem_.fixture);
      ++b.offset_columns;
    }
    add_fixture_pose(b, s.q_base_fixture.data(), s.t_base_fixture.data(), false, f.fixture);
    add_fixture_pose(b, s.q_base_fixture_2.data(), s.t_base_fixture_2.data(), true, f.fixture);
    for (std::size_t k = 0; k < problem_.fixture.psds.size(); ++k) {
      double* d = s.psd_deviation[k].data();
      if (!p.HasParameterBlock(d)) continue;  // no record uses this PSD
      if (!f.psd[k]) {
        p.SetParameterBlockConstant(d);
        continue;
      }
      const Deviation sigma = layout_.deviation_sigma(layout_.psd(static_cast<int>(k)));
      b.prior_blocks.push_back(p.AddResidualBlock(DeviationPrior::Create(sigma), nullptr, d));
      b.free_blocks.push_back(d);
      for (int c = 0; c < 4; ++c)
        add_column(b, {ParameterKind::psd_deviation, static_cast<int>(k), c}, sigma[c], problem_.fixture);
    }
    if (f.laser) {
      const Deviation sigma = layout_.deviation_sigma(layout_.laser());
      b.prior_blocks.push_back(p.AddResidualBlock(DeviationPrior::Create(sigma), nullptr, s.laser_deviation.data()));
      b.free_blocks.push_back(s.laser_deviation.data());
      for (int c = 0; c < 4; ++c) add_column(b, {ParameterKind::laser_deviation, 0, c}, sigma[c], problem_.fixture);
    } else {
      p.SetParameterBlockConstant(s.laser_deviation.data());
    }
    if (!tilt_axes_.empty()) add_links(b, s, f);
    return b;
  }

  /// `--model full`: the origin errors' block, the held ones constant, a
  /// prior on the free ones where the problem gives a tolerance.
  void add_links(Built& b, State& s, const Freedom& f) const {
    ceres::Problem& p = *b.problem;
    double* block = s.link.data();
    const int size = static_cast<int>(s.link.size());
    std::vector<int> held, index;
    std::vector<double> sigma;
    for (int c = 0; c < size; ++c) (f.link[static_cast<std::size_t>(c)] ? b.link_free : held).push_back(c);
    if (b.link_free.empty()) {
      p.SetParameterBlockConstant(block);
      return;
    }
    if (!held.empty()) p.SetManifold(block, new ceres::SubsetManifold(size, held));
    b.free_blocks.push_back(block);
    b.link_first_column = static_cast<int>(b.labels.size());
    for (int c : b.link_free) {
      const detail::LayoutColumn& column = layout_[layout_.link() + c];
      if (column.prior_sigma) {
        index.push_back(c);
        sigma.push_back(*column.prior_sigma);
      }
      add_column(b, column.id, column.prior_sigma, problem_.fixture);
    }
    if (!index.empty()) b.prior_blocks.push_back(p.AddResidualBlock(new LinkPrior(size, index, sigma), nullptr, block));
  }

  /// Frees (or holds) one fixture pose (the second: SolverOptions::second_fixture_records), if any record uses it.
  void add_fixture_pose(Built& b, double* q, double* t, bool second, bool free) const {
    ceres::Problem& p = *b.problem;
    if (!p.HasParameterBlock(q)) return;
    if (!free) {
      p.SetParameterBlockConstant(q);
      p.SetParameterBlockConstant(t);
      return;
    }
    const std::optional<double>& rotation_sigma = layout_[layout_.rotation(second)].prior_sigma;
    const std::optional<double>& translation_sigma = layout_[layout_.translation(second)].prior_sigma;
    if (rotation_sigma && translation_sigma)
      b.prior_blocks.push_back(p.AddResidualBlock(
          FixturePrior::Create(*problem_.T_base_fixture_guess, FixturePosePrior{*translation_sigma, *rotation_sigma}),
          nullptr, q, t));
    // No prior_sigma on the columns: a pose's values are not deviations (the verdict reads prior_sigma as one's).
    b.free_blocks.push_back(q);
    for (int axis = 0; axis < 3; ++axis) add_column(b, layout_[layout_.rotation(second) + axis].id, std::nullopt, problem_.fixture);
    b.free_blocks.push_back(t);
    for (int axis = 0; axis < 3; ++axis)
      add_column(b, layout_[layout_.translation(second) + axis].id, std::nullopt, problem_.fixture);
  }

  ceres::Solver::Summary solve(Built& b) const {
    StopAtRounding at_rounding;
    ceres::Solver::Options o;
    o.callbacks.push_back(&at_rounding);
    o.linear_solver_type = ceres::DENSE_QR;  // every parameter is global: a small dense problem
    o.max_num_iterations = options_.max_iterations;
    // Not the cost's relative change as Ceres tests it: along the flat
    // delta_6 / laser-mount direction (sigma ~25 mrad) it stops 3e-8 rad
    // short; the gradient and step tolerances end the solve, or a step the
    // cost cannot resolve (StopAtRounding; bench/peers: agreement to 1e-8).
    o.function_tolerance = 1e-16;
    o.gradient_tolerance = 1e-14;
    o.parameter_tolerance = 1e-12;
    o.num_threads = 1;
    o.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(o, b.problem.get(), &summary);
    b.jacobian_current = false;  // the values moved
    return summary;
  }

 private:
  const CalibrationProblem& problem_;
  const SolverOptions& options_;
  std::shared_ptr<const kinematics::RobotModel> robot_;
  std::vector<PreparedRecord> records_;
  detail::ParameterLayout layout_;
  std::vector<Eigen::MatrixXd> sqrt_information_;
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> tilt_axes_;  // `--model full` only
  /// Record r's cost function of `costs` (whitened by *W, unwhitened when
  /// null), made on first use and kept (its arm's pose and last Jacobian
  /// stay cached with it).
  const ceres::CostFunction& kept_cost(std::vector<std::unique_ptr<ceres::CostFunction>>& costs, std::size_t r,
                                       const Eigen::MatrixXd* W) const {
    if (costs.empty()) costs.resize(records_.size());
    if (!costs[r]) {
      const Eigen::Index rows = 2 * static_cast<Eigen::Index>(records_[r].readings_mm.size());
      costs[r].reset(ChainResidual::Create(residual(r, W ? *W : Eigen::MatrixXd::Identity(rows, rows))));
    }
    return *costs[r];
  }

  /// `cost` (record r's) at `s`: its residual into `e` and, with `J`, its
  /// Jacobian with respect to the offsets (column i of the column-major
  /// rows x n matrix is offset i's rows x 1 block).
  bool evaluate_offsets(const ceres::CostFunction& cost, std::size_t r, State& s, Eigen::VectorXd& e,
                        Eigen::MatrixXd* J) const {
    const std::vector<double*> blocks = blocks_of(r, s);
    const int n = robot_->joint_count(), rows = cost.num_residuals();
    e.resize(rows);
    std::vector<double*> jacobians(blocks.size(), nullptr);
    if (J) {
      J->resize(rows, n);
      for (int i = 0; i < n; ++i) jacobians[static_cast<std::size_t>(i)] = J->col(i).data();
    }
    return cost.Evaluate(blocks.data(), e.data(), J ? jacobians.data() : nullptr);
  }

  std::shared_ptr<const kinematics::RobotModel> general_;                 // `--model full` only: the general chain
  mutable std::vector<std::unique_ptr<ceres::CostFunction>> raw_costs_;    // raw_residual's, one per record
  mutable std::vector<std::unique_ptr<ceres::CostFunction>> whitened_costs_;  // whitened_cost's, one per record
};

/// Whitened Jacobian over the free blocks at the current values; with
/// `data_only` the rows of the records alone (no prior rows). Evaluated once
/// per solution: `b` keeps it until the next solve (FullModel::solve).
Eigen::MatrixXd whitened_jacobian(Built& b, bool data_only = false) {
  if (!b.jacobian_current) {
    // The records' blocks first, then the priors': the order build() added them in.
    ceres::Problem::EvaluateOptions eo;
    eo.parameter_blocks = b.free_blocks;
    eo.residual_blocks = b.data_blocks;
    eo.residual_blocks.insert(eo.residual_blocks.end(), b.prior_blocks.begin(), b.prior_blocks.end());
    ceres::CRSMatrix crs;
    double c = 0;
    if (!b.problem->Evaluate(eo, &c, nullptr, nullptr, &crs)) crs = ceres::CRSMatrix();
    b.jacobian = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
    for (int r = 0; r < crs.num_rows; ++r)
      for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) b.jacobian(r, crs.cols[k]) = crs.values[k];
    b.jacobian_current = true;
    b.analysis.reset();
  }
  if (!data_only || b.jacobian.size() == 0) return b.jacobian;
  return b.jacobian.topRows(b.data_residuals);
}

std::string describe(const std::vector<std::pair<std::string, double>>& components) {
  std::ostringstream out;
  out.precision(2);
  for (std::size_t i = 0; i < components.size(); ++i) {
    const double c = components[i].second;
    if (i) out << (c < 0 ? " - " : " + ");
    else if (c < 0) out << "-";
    out << std::fixed << std::abs(c) << " " << components[i].first;
  }
  return out.str();
}

Svd analyse(const Eigen::MatrixXd& J) {
  if (J.size() == 0) {  // the residuals could not be evaluated at this state: nothing to analyse
    Svd none;
    none.condition = std::numeric_limits<double>::infinity();
    return none;
  }
  Eigen::VectorXd scale = J.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < scale.size(); ++c)
    if (!(scale[c] > 0)) scale[c] = 1.0;  // a parameter nothing depends on: its column stays zero
  const Eigen::MatrixXd Js = J * scale.cwiseInverse().asDiagonal();
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeFullV);
  Svd out;
  out.singular_values = svd.singularValues();
  out.V = svd.matrixV();
  out.scale = std::move(scale);
  if (out.singular_values.size() && J.rows() < J.cols()) {
    // fewer rows than parameters: the missing singular values are zero
    Eigen::VectorXd s = Eigen::VectorXd::Zero(J.cols());
    s.head(out.singular_values.size()) = out.singular_values;
    out.singular_values = s;
  }
  const double smax = out.singular_values.size() ? out.singular_values[0] : 0.0;
  const double smin = out.singular_values.size() ? out.singular_values[out.singular_values.size() - 1] : 0.0;
  out.condition = smin > 0 ? smax / smin : std::numeric_limits<double>::infinity();
  return out;
}

/// analyse() of the whole whitened Jacobian of `b` (priors' rows too), made
/// once per solution: the gauge check after a solve and the analysis share it.
const Svd& analysis_at(Built& b) {
  if (!b.jacobian_current || !b.analysis) {
    const Eigen::MatrixXd J = whitened_jacobian(b);
    b.analysis = analyse(J);
  }
  return *b.analysis;
}

std::vector<std::pair<std::string, double>> components_of(const Eigen::VectorXd& v,
                                                          const std::vector<std::string>& labels) {
  std::vector<std::pair<std::string, double>> c;
  for (Eigen::Index k = 0; k < v.size(); ++k)
    if (std::abs(v[k]) > 0.1) c.emplace_back(labels[static_cast<std::size_t>(k)], v[k]);
  std::sort(c.begin(), c.end(), [](const auto& a, const auto& b) { return std::abs(a.second) > std::abs(b.second); });
  return c;
}

/// Null (or nearly null: relative singular value below 1e-5) directions of
/// the column-scaled whitened Jacobian in which no offset takes part
/// (|component| < 0.01): gauges of the nuisance alone, such as the fixture
/// sliding along beams that are all parallel (2 + 2 on the V fixture).
std::vector<Eigen::VectorXd> nuisance_gauges(const Svd& svd, const std::vector<ParameterId>& ids) {
  std::vector<Eigen::VectorXd> out;
  const double smax = svd.singular_values.size() ? svd.singular_values[0] : 0.0;
  for (Eigen::Index k = svd.singular_values.size() - 1; k >= 0; --k) {
    if (!(svd.singular_values[k] < 1e-5 * smax)) break;
    const Eigen::VectorXd v = svd.V.col(k);
    bool offset = false;
    for (Eigen::Index c = 0; c < v.size(); ++c)
      if (ids[static_cast<std::size_t>(c)].kind == ParameterKind::joint_offset && std::abs(v[c]) >= 0.01) offset = true;
    if (offset) return {};  // an offset is undetermined: no pseudo-inverse hides that
    out.push_back(v);
  }
  return out;
}

double loss_weight(RobustLoss loss, double scale, double s) {
  if (loss == RobustLoss::none) return 1.0;
  double rho[3];
  if (loss == RobustLoss::huber) ceres::HuberLoss(scale).Evaluate(s, rho);
  else ceres::CauchyLoss(scale).Evaluate(s, rho);
  return rho[1];
}

/// A minimum of stage 1 (the fixture pose alone, offsets at zero).
struct FixtureMinimum {
  Eigen::Isometry3d T_base_fixture = Eigen::Isometry3d::Identity();
  double final_cost = 0.0;  // of the records the stage fitted
};

bool same_pose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm() < 0.01 &&
         Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() < 1e-5;
}

/// Stage 1 from each start; the distinct minima reached, cheapest first.
std::vector<FixtureMinimum> fit_fixture(FullModel& model, State& state, const Freedom& fixture_only,
                                        const std::vector<Eigen::Isometry3d>& starts, int& iterations) {
  std::vector<FixtureMinimum> minima;
  const std::vector<std::size_t> stage_records = model.fixture_stage_records();
  const bool every_record = stage_records.size() == model.records().size();
  const std::vector<std::size_t>* subset = every_record ? nullptr : &stage_records;
  for (const Eigen::Isometry3d& start : starts) {
    state.set_T_base_fixture(start);
    model.update_weights(state, subset);
    Built b = model.build(state, fixture_only, false, subset);
    double c0 = 0;
    if (!b.problem->Evaluate(ceres::Problem::EvaluateOptions(), &c0, nullptr, nullptr, nullptr)) continue;
    const ceres::Solver::Summary s = model.solve(b);
    iterations += static_cast<int>(s.iterations.size());
    if (!s.IsSolutionUsable()) continue;
    // Fitted on a subset, the pose must still let every record's beam reach its PSDs.
    if (subset && !model.traces_every_record(state)) continue;
    const FixtureMinimum m{state.T_base_fixture(), s.final_cost};
    const auto seen = std::find_if(minima.begin(), minima.end(),
                                   [&](const FixtureMinimum& o) { return same_pose(o.T_base_fixture, m.T_base_fixture); });
    if (seen == minima.end()) minima.push_back(m);
    else if (m.final_cost < seen->final_cost) *seen = m;
  }
  std::sort(minima.begin(), minima.end(),
            [](const FixtureMinimum& a, const FixtureMinimum& b) { return a.final_cost < b.final_cost; });
  return minima;
}

/// The guess itself as the fixture minimum, its cost that of the full
/// problem there; none when the model cannot trace the records there (the
/// beams miss their PSD planes), as fit_fixture drops such a start.
std::vector<FixtureMinimum> guess_as_minimum(FullModel& model, State& state, const Freedom& all,
                                             const Eigen::Isometry3d& guess) {
  state.set_T_base_fixture(guess);
  model.update_weights(state);
  Built b = model.build(state, all, false);
  double c0 = 0.0;
  if (!b.problem->Evaluate(ceres::Problem::EvaluateOptions(), &c0, nullptr, nullptr, nullptr) || !std::isfinite(c0))
    return {};
  return {{guess, c0}};
}

/// The largest |difference| of two solutions' estimated offsets in sigmas
/// of `best` (1e-6 rad where it has none), and the joint (0-based) where.
std::pair<double, int> offset_distance(const CalibrationResult& best, const CalibrationResult& other) {
  std::pair<double, int> out{0.0, -1};
  for (Eigen::Index i = 0; i < best.offsets_rad.size(); ++i) {
    const double sigma = best.offsets_sigma_rad[static_cast<std::size_t>(i)].value_or(1e-6);
    const double d = std::abs(best.offsets_rad[i] - other.offsets_rad[i]) / sigma;
    if (d > out.first) out = {d, static_cast<int>(i)};
  }
  return out;
}

/// The solution of least chi^2 (converged ones first); a warning when another
/// with different offsets (by more than 1 sigma) is within
/// options.close_minimum_chi2 x max(1, reduced chi^2) of it in chi^2.
/// `stage1_iterations` are counted once, with every stage 2.
CalibrationResult best_minimum(std::vector<CalibrationResult> finals, int stage1_iterations, const SolverOptions& options) {
  std::size_t best = 0;
  int iterations = stage1_iterations;
  for (std::size_t k = 0; k < finals.size(); ++k) {
    iterations += finals[k].iterations - stage1_iterations;
    const CalibrationResult &a = finals[k], &b = finals[best];
    if ((a.converged && !b.converged) || (a.converged == b.converged && a.chi2 < b.chi2)) best = k;
  }
  CalibrationResult out = finals[best];
  out.iterations = iterations;
  const double close = options.close_minimum_chi2 * std::max(1.0, std::isfinite(out.reduced_chi2) ? out.reduced_chi2 : 1.0);
  for (std::size_t k = 0; k < finals.size(); ++k) {
    if (k == best || !finals[k].converged) continue;
    const auto [sigmas, joint] = offset_distance(out, finals[k]);
    if (sigmas <= 1.0 || !(finals[k].chi2 - out.chi2 < close)) continue;
    std::ostringstream text;
    text << "a second minimum of the cost (from another fixture start) fits almost as well: chi^2 " << finals[k].chi2
         << " against " << out.chi2 << " (closer than " << close << "), with delta_" << joint + 1 << " = "
         << finals[k].offsets_rad[joint] << " rad against " << out.offsets_rad[joint] << " (" << sigmas
         << " sigma apart): the records hardly tell the two apart";
    out.warnings.push_back(text.str());
  }
  return out;
}

/// `--model full`: which origin errors (and offsets) the records determine,
/// at the start of the full solve (see SolverOptions::full_model); the rest
/// held in `freedom` and named in `result`.
void select_full_model(FullModel& model, State& state, Freedom& freedom, const SolverOptions& options,
                       CalibrationResult& result) {
  Built b = model.build(state, freedom, false);
  const Eigen::MatrixXd J = whitened_jacobian(b, true);
  if (J.size() == 0) return;  // not evaluable here: the solve will say so
  // Columns: the free offsets first, the origin errors last (build's order), the nuisance between.
  const int columns = static_cast<int>(b.labels.size());
  const int link_first = b.link_first_column >= 0 ? b.link_first_column : columns;
  std::vector<int> order;
  for (int c = b.offset_columns; c < link_first; ++c) order.push_back(c);
  for (int c = 0; c < b.offset_columns; ++c) order.push_back(c);
  for (int c = link_first; c < columns; ++c) order.push_back(c);
  const BaseParameterSelection selection = select_base_parameters(J, order, options.dependence_tolerance);
  for (std::size_t h = 0; h < selection.held.size(); ++h) {
    const int c = selection.held[h];
    const std::string& label = b.labels[static_cast<std::size_t>(c)];
    const ParameterId& id = b.ids[static_cast<std::size_t>(c)];
    const std::string text = describe(components_of(selection.null_directions[h], b.labels));
    if (id.kind == ParameterKind::joint_offset) {
      const int joint = id.index;
      freedom.offset[static_cast<std::size_t>(joint)] = false;
      state.offsets[static_cast<std::size_t>(joint)] = 0.0;
      result.gauges.push_back(label);
      result.identifiability[static_cast<std::size_t>(joint)] =
          "gauge: the data cannot tell it from the other parameters of the null direction " + text + "; held at 0";
    } else if (id.kind == ParameterKind::origin_error) {
      const int index = kLinkComponents * id.index + id.component;
      freedom.link[static_cast<std::size_t>(index)] = false;
      LinkParameter& p = result.link_parameters[static_cast<std::size_t>(index)];
      p.held = true;
      p.identifiability = "not determined by the data (null direction " + text + "); held at 0";
    } else {
      const bool prior = b.prior_sigma[static_cast<std::size_t>(c)].has_value();
      result.warnings.push_back("the records alone cannot determine " + label + " (null direction " + text + ")" +
                                (prior ? ": its tolerance sets it" : ""));
    }
  }
}

/// `--model full`: the origin errors' values, sigmas and identifiability from
/// `result.parameters` (the free ones) and the selection's held flags, and
/// the origin corrections they make.
void fill_link_parameters(const kinematics::RobotModel& robot, CalibrationResult& result) {
  std::vector<const NamedParameter*> free(result.link_parameters.size(), nullptr);  // link_parameter_list's order
  for (const NamedParameter& q : result.parameters)
    if (q.id.kind == ParameterKind::origin_error)
      free.at(static_cast<std::size_t>(kLinkComponents * q.id.index + q.id.component)) = &q;
  std::vector<double> values;
  for (std::size_t k = 0; k < result.link_parameters.size(); ++k) {
    LinkParameter& p = result.link_parameters[k];
    if (!p.held && free[k]) {
      const NamedParameter& q = *free[k];
      p.value = q.value;
      p.sigma = q.sigma;
      bool weak = false;
      for (const WeakDirection& w : result.weak_directions)
        for (const auto& [name, component] : w.components)
          if (name == p.name && std::abs(component) > 0.3) weak = true;
      if (!p.sigma) {
        p.identifiability = !result.converged ? "not converged"
                            : result.parameter_covariance.size() == 0 && result.singular_values.size() == 0
                                ? "estimated (not analysed)"
                                : "covariance failed (rank deficient)";
      } else if (weak) {
        p.identifiability = "weakly determined: it takes part in a weak direction of the records";
      } else if (q.prior_sigma && *p.sigma > 0.7 * *q.prior_sigma) {
        p.identifiability = "mostly its prior: sigma is above 0.7 of the tolerance, the records add little";
      } else {
        p.identifiable = true;
        p.identifiability = "identified";
      }
    }
    values.push_back(p.value);
  }
  result.origin_corrections = origin_corrections_of(robot, values);
}

// A gauge: the free offset most aligned with a null direction of the
// records' whitened Jacobian (columns `ids`), and that direction. Gauges are
// null directions of the records alone: a prior (a laser mount or PSD
// tolerance) gives such a direction a finite sigma, but that sigma is the
// prior's, not the data's (with the laser mount free, a roll about the last
// joint axis moves the beam exactly as a mount change does, so delta_N would
// carry the mount prior's number).
struct GaugeChoice {
  int joint = -1;   // 0-based
  int column = -1;  // its column in the Jacobian
  Eigen::VectorXd direction;
};

std::optional<GaugeChoice> choose_gauge(const Eigen::MatrixXd& J_data, const std::vector<ParameterId>& ids,
                                        const SolverOptions& options) {
  const Svd data_svd = analyse(J_data);
  const double data_smax = data_svd.singular_values.size() ? data_svd.singular_values[0] : 0.0;
  std::optional<GaugeChoice> chosen;
  double best_component = 0.0;
  for (Eigen::Index k = data_svd.singular_values.size() - 1; k >= 0; --k) {
    if (data_svd.singular_values[k] > options.null_tolerance * data_smax) break;
    const Eigen::VectorXd vk = data_svd.V.col(k);
    for (Eigen::Index c = 0; c < vk.size(); ++c) {
      const ParameterId& id = ids[static_cast<std::size_t>(c)];
      if (id.kind == ParameterKind::joint_offset && std::abs(vk[c]) >= 0.05 && std::abs(vk[c]) > best_component) {
        best_component = std::abs(vk[c]);
        chosen = GaugeChoice{id.index, static_cast<int>(c), vk};
      }
    }
  }
  return chosen;
}

// Holds the gauge's offset at 0 and says why (result.gauges, identifiability).
void hold_gauge(const GaugeChoice& g, const std::vector<std::string>& labels, Freedom& freedom, State& state,
                CalibrationResult& result) {
  const auto components = components_of(g.direction, labels);
  const std::string& chosen_label = labels[static_cast<std::size_t>(g.column)];
  std::string partners;
  for (const auto& [name, value] : components)
    if (name != chosen_label) partners += (partners.empty() ? "" : ", ") + name;
  const auto joint = static_cast<std::size_t>(g.joint);
  freedom.offset[joint] = false;
  state.offsets[joint] = 0.0;
  result.gauges.push_back(chosen_label);
  result.identifiability[joint] = "gauge: the data cannot tell it from " +
                                    (partners.empty() ? std::string("nothing else (no record depends on it)") : partners) +
                                    " (null direction " + describe(components) + "); held at 0";
}

// After a solve: fixes the free offset most aligned with a null direction
// of the records' Jacobian, if it has one (choose_gauge); false when it has
// none (with a warning when the whole problem is rank deficient in other
// parameters). Before the first solve: hold_starting_gauges.
bool fix_gauge(Built& b, const SolverOptions& options, Freedom& freedom, State& state, CalibrationResult& result) {
  const std::optional<GaugeChoice> chosen = choose_gauge(whitened_jacobian(b, true), b.ids, options);
  if (!chosen) {
    // No offset in the records' null space; the full problem (priors
    // included) must still have full rank.
    const Svd& svd = analysis_at(b);
    const double smax = svd.singular_values.size() ? svd.singular_values[0] : 0.0;
    const Eigen::Index last = svd.singular_values.size() - 1;
    if (last >= 0 && svd.singular_values[last] <= options.null_tolerance * smax)
      result.warnings.push_back("rank deficient in parameters other than the offsets: " +
                                describe(components_of(svd.V.col(last), b.labels)));
    return false;
  }
  hold_gauge(*chosen, b.labels, freedom, state, result);
  b.jacobian_current = false;  // b's values moved
  return true;
}

// The gauges the start already shows (delta_1 against the fixture pose),
// found before the first solve from one Jacobian: holding an offset that
// is 0 already changes no value, so the next round's Jacobian is this one
// without the held column (a held offset that was not 0 moves the values:
// then the Jacobian is evaluated again).
void hold_starting_gauges(FullModel& model, State& state, Freedom& freedom, const SolverOptions& options, int n,
                          CalibrationResult& result) {
  Built start = model.build(state, freedom, true);
  Eigen::MatrixXd J = whitened_jacobian(start, true);
  std::vector<ParameterId> ids = start.ids;
  std::vector<std::string> labels = start.labels;
  for (int round = 0; round < n; ++round) {
    const std::optional<GaugeChoice> g = choose_gauge(J, ids, options);
    if (!g) return;
    const bool values_stay = state.offsets[static_cast<std::size_t>(g->joint)] == 0.0;
    hold_gauge(*g, labels, freedom, state, result);
    if (!values_stay) {
      start = model.build(state, freedom, true);
      J = whitened_jacobian(start, true);
      ids = start.ids;
      labels = start.labels;
      continue;
    }
    const Eigen::Index c = g->column, after = J.cols() - c - 1;
    J.middleCols(c, after) = J.rightCols(after).eval();
    J.conservativeResize(Eigen::NoChange, J.cols() - 1);
    ids.erase(ids.begin() + c);
    labels.erase(labels.begin() + c);
  }
}

// Stage 2: everything, whitening recomputed at the estimate between passes.
// Gauges (null directions of the whitened Jacobian, each held fixed at the
// offset most aligned with it) are looked for before the first solve, where
// the structural ones (delta_1 against the fixture pose) already show, so
// they cost no extra solve; and again after each solve, for those only the
// solution reveals (then fixed and re-solved).
// Returns the last solve's summary; `built` is its problem.
ceres::Solver::Summary solve_stage2(const SolverOptions& options, FullModel& model, State& state, Freedom& freedom, int n,
                                    Built& built, CalibrationResult& result) {
  ceres::Solver::Summary summary;
  for (int pass = 0; pass < options.weight_updates; ++pass) {
    // A pass with the weights of the one before would solve the same problem again.
    if (!model.update_weights(state) && pass > 0) break;
    if (pass == 0 && options.full_model) select_full_model(model, state, freedom, options, result);
    // Not with offset bounds: Ceres' bounded steps are path dependent, and
    // from this start they can stall on a bound at a higher cost.
    if (pass == 0 && options.analyse && !options.offset_bound_rad && !options.full_model)
      hold_starting_gauges(model, state, freedom, options, n, result);
    for (int gauge_round = 0; gauge_round <= n; ++gauge_round) {
      built = model.build(state, freedom, true);
      summary = model.solve(built);
      if (pass == 0 && gauge_round == 0) result.initial_cost = summary.initial_cost;
      result.iterations += static_cast<int>(summary.iterations.size());
      if (!summary.IsSolutionUsable()) break;
      if (!options.analyse) break;
      if (!fix_gauge(built, options, freedom, state, result)) break;
    }
    if (!summary.IsSolutionUsable()) break;
  }
  return summary;
}

// Residuals per record and PSD, chi^2 and degrees of freedom, robust weights.
void summarise_records(const CalibrationProblem& problem, const SolverOptions& options, FullModel& model, State& state,
                       Built& built, const std::vector<PreparedRecord>& records, CalibrationResult& result) {
  double sum_sq_mm = 0, chi2_data = 0;
  int coordinates = 0;
  for (std::size_t r = 0; r < records.size(); ++r) {
    RecordResidual rr;
    rr.record_id = records[r].record_id;
    rr.target = records[r].target;
    Eigen::VectorXd e;
    if (!model.raw_residual(r, state, e, nullptr)) {  // only where the solve did not converge
      result.warnings.push_back("record " + std::to_string(rr.record_id) +
                                ": its beam misses a PSD plane at the estimate; no residual for it");
      continue;
    }
    int row = 0;
    for (std::size_t k = 0; k < records[r].chain_psd.size(); ++k) {
      if (!records[r].lit[k]) continue;
      rr.psds.push_back({problem.fixture.psds[records[r].chain_psd[k]].id, e.segment<2>(row)});
      row += 2;
    }
    sum_sq_mm += e.squaredNorm();
    coordinates += static_cast<int>(e.size());
    double cost = 0;
    std::vector<double> whitened(static_cast<std::size_t>(e.size()));
    built.problem->EvaluateResidualBlock(built.data_blocks[r], false, &cost, whitened.data(), nullptr);
    const double s = 2 * cost;
    chi2_data += s;
    rr.whitened_norm = std::sqrt(s);
    rr.loss_weight = loss_weight(options.loss, options.loss_scale, s);
    if (rr.loss_weight < 0.5) result.downweighted_records.push_back(rr.record_id);
    result.records.push_back(std::move(rr));
  }
  double chi2_prior = 0;
  for (ceres::ResidualBlockId id : built.prior_blocks) {
    double cost = 0;
    built.problem->EvaluateResidualBlock(id, false, &cost, nullptr, nullptr);
    chi2_prior += 2 * cost;
  }
  result.residual_rms_mm = coordinates ? std::sqrt(sum_sq_mm / coordinates) : 0.0;
  result.chi2 = chi2_data + chi2_prior;
  const int free_parameters = static_cast<int>(built.labels.size());
  int prior_rows = 0;
  for (ceres::ResidualBlockId id : built.prior_blocks)
    prior_rows += built.problem->GetCostFunctionForResidualBlock(id)->num_residuals();
  result.dof = built.data_residuals + prior_rows - free_parameters;
  result.reduced_chi2 = result.dof > 0 ? result.chi2 / result.dof : std::numeric_limits<double>::quiet_NaN();
  if (!result.downweighted_records.empty())
    result.warnings.push_back(std::to_string(result.downweighted_records.size()) +
                              " record(s) down-weighted by the robust loss");
  if (result.dof > 0 && result.reduced_chi2 > 3.0)
    result.warnings.push_back("reduced chi^2 = " + std::to_string(result.reduced_chi2) +
                              ": the residuals are larger than the noise model says");
}

// The free parameters in label order with their values (a rotation's: its tangent, 0).
void parameter_values(Built& built, State& state, CalibrationResult& result) {
  for (std::size_t k = 0; k < built.labels.size(); ++k)
    result.parameters.push_back({built.labels[k], 0.0, std::nullopt, built.prior_sigma[k], built.ids[k]});
  result.laser_deviation = state.laser_deviation;
  result.psd_deviations = state.psd_deviation;
  {
    std::size_t col = 0;
    for (double* block : built.free_blocks) {
      if (block == state.q_base_fixture.data() || block == state.q_base_fixture_2.data()) {
        col += 3;  // a rotation's value is its tangent at the estimate: 0
        continue;
      }
      if (block == state.link.data()) {
        for (int c : built.link_free) result.parameters[col++].value = block[c];
        continue;
      }
      for (int c = 0; c < built.problem->ParameterBlockSize(block); ++c) result.parameters[col++].value = block[c];
    }
  }
}

// Identifiability at the solution: the SVD of the column-scaled whitened
// Jacobian, its weak directions named; per joint why its offset is weak ("" when not).
std::vector<std::string> weak_offsets_at(Built& built, const SolverOptions& options, int n, Svd& svd_out,
                                         CalibrationResult& result) {
  svd_out = analysis_at(built);
  const Svd& svd = svd_out;
  result.singular_values = svd.singular_values;
  result.condition_number = svd.condition;
  const double smax = svd.singular_values.size() ? svd.singular_values[0] : 0.0;
  std::vector<std::string> weak_reason(static_cast<std::size_t>(n));
  for (Eigen::Index k = svd.singular_values.size() - 1; k >= 0; --k) {
    const double rel = smax > 0 ? svd.singular_values[k] / smax : 0.0;
    if (rel >= options.weak_tolerance) break;
    WeakDirection w;
    w.relative_singular_value = rel;
    w.components = components_of(svd.V.col(k), built.labels);
    w.description = describe(w.components);
    for (std::size_t c = 0; c < built.ids.size(); ++c)
      if (built.ids[c].kind == ParameterKind::joint_offset && std::abs(svd.V(static_cast<Eigen::Index>(c), k)) > 0.3)
        weak_reason[static_cast<std::size_t>(built.ids[c].index)] =
            "weakly determined: relative singular value " + std::to_string(rel) + " along " + w.description;
    result.warnings.push_back("weak direction (relative singular value " + std::to_string(rel) + "): " + w.description);
    result.weak_directions.push_back(std::move(w));
  }
  return weak_reason;
}

/// The covariance of the free parameters, (J^T J)^-1 in the tangent space,
/// from the SVD of the column-scaled whitened Jacobian J D^-1 = U S V^T at
/// the solution (the one the analysis made): D^-1 V S^-2 V^T D^-1. With
/// `null_rank` > 0 the last singular values are dropped: a pseudo-inverse
/// across the nuisance's null directions in the scaled metric (not J^T J's
/// Moore-Penrose inverse; the offsets' block nearly the same, their
/// components in those directions being below 0.01). None when a kept singular value is
/// below 1e-7 of the largest: rank deficient (Ceres' DENSE_SVD threshold,
/// its min_reciprocal_condition_number of 1e-14 on the squares, here on the
/// scaled Jacobian, where units do not count: a badly scaled problem of
/// full rank gets its covariance, which ceres::Covariance refused).
std::optional<Eigen::MatrixXd> covariance_from(const Svd& svd, int null_rank) {
  const Eigen::Index m = svd.singular_values.size();
  if (m == 0 || svd.V.cols() != m || svd.scale.size() != m || null_rank >= m) return std::nullopt;
  const double smax = svd.singular_values[0];
  Eigen::VectorXd inverse_squared = Eigen::VectorXd::Zero(m);
  for (Eigen::Index k = 0; k < m - null_rank; ++k) {
    if (!(smax > 0) || !(svd.singular_values[k] >= 1e-7 * smax)) return std::nullopt;
    inverse_squared[k] = 1.0 / (svd.singular_values[k] * svd.singular_values[k]);
  }
  const Eigen::MatrixXd DV = svd.scale.cwiseInverse().asDiagonal() * svd.V;
  return Eigen::MatrixXd(DV * inverse_squared.asDiagonal() * DV.transpose());
}

// The covariance of the free parameters (nuisance null directions by the
// pseudo-inverse), their sigmas, correlations, and each offset's identifiability.
void covariance_at(Built& built, const Svd& svd, const SolverOptions& options, int n,
                   const std::vector<std::string>& weak_reason, CalibrationResult& result) {
  const int m = static_cast<int>(built.labels.size());
  std::optional<Eigen::MatrixXd> full = covariance_from(svd, 0);
  const std::vector<Eigen::VectorXd> nuisance = full ? std::vector<Eigen::VectorXd>{} : nuisance_gauges(svd, built.ids);
  std::vector<bool> undetermined(built.labels.size(), false);
  if (!nuisance.empty()) {
    // The offsets do not take part in these null directions: their covariance
    // is the pseudo-inverse's whatever fixes the gauge.
    full = covariance_from(svd, static_cast<int>(nuisance.size()));
    for (const Eigen::VectorXd& v : nuisance) {
      result.warnings.push_back("not determined by the records (no offset depends on it; no sigma given): " +
                                describe(components_of(v, built.labels)));
      for (Eigen::Index c = 0; c < v.size(); ++c)
        if (std::abs(v[c]) > 0.1) undetermined[static_cast<std::size_t>(c)] = true;
    }
  }
  const bool covariance_ok = full && full->rows() == m;
  const Eigen::MatrixXd cov = covariance_ok ? *full : Eigen::MatrixXd();
  if (!covariance_ok) {
    result.warnings.push_back("covariance not computed: the whitened Jacobian is rank deficient at the solution "
                              "(condition number " + std::to_string(svd.condition) + ")");
  }
  std::vector<int> offset_col(static_cast<std::size_t>(n), -1);
  for (int k = 0; k < m; ++k)
    if (built.ids[static_cast<std::size_t>(k)].kind == ParameterKind::joint_offset)
      offset_col[static_cast<std::size_t>(built.ids[static_cast<std::size_t>(k)].index)] = k;
  if (covariance_ok) {
    result.parameter_covariance = cov;
    for (int k = 0; k < m; ++k)
      if (!undetermined[static_cast<std::size_t>(k)]) result.parameters[k].sigma = std::sqrt(cov(k, k));
    for (int a = 0; a < m; ++a)
      for (int c = a + 1; c < m; ++c) {
        const double rho = cov(a, c) / std::sqrt(cov(a, a) * cov(c, c));
        if (std::abs(rho) > options.correlation_threshold)
          result.strong_correlations.push_back({built.labels[a], built.labels[c], rho});
      }
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (offset_col[i] >= 0 && offset_col[j] >= 0)
          result.offset_correlation(i, j) = cov(offset_col[i], offset_col[j]) /
                                            std::sqrt(cov(offset_col[i], offset_col[i]) * cov(offset_col[j], offset_col[j]));
  }
  for (int i = 0; i < n; ++i) {
    if (offset_col[i] < 0) continue;
    if (covariance_ok) result.offsets_sigma_rad[i] = std::sqrt(cov(offset_col[i], offset_col[i]));
    if (!weak_reason[i].empty() || !covariance_ok) {
      result.identifiability[i] = !weak_reason[i].empty() ? weak_reason[i] : "covariance failed (rank deficient)";
    } else {
      result.identifiable[i] = true;
      result.identifiability[i] = "identified";
    }
  }
  for (const Correlation& c : result.strong_correlations)
    result.warnings.push_back("strongly correlated: " + c.first + " and " + c.second + " (rho = " + std::to_string(c.rho) + ")");
}

/// Stage 2 onwards from a fitted fixture pose in `state`: everything free,
/// gauges, estimates, residuals, identifiability and covariance into `result`.
void solve_from(const CalibrationProblem& problem, const SolverOptions& options, FullModel& model, State state,
                const Freedom& all, const std::vector<PreparedRecord>& records, CalibrationResult& result) {
  const int n = problem.robot.joint_count();
  Freedom freedom = all;
  Built built;
  const ceres::Solver::Summary summary = solve_stage2(options, model, state, freedom, n, built, result);
  result.converged = converged(summary);
  result.status = summary.BriefReport();
  if (!result.converged)
    result.status = "not converged: " + summary.message + " (" + summary.BriefReport() + ")";
  result.final_cost = summary.final_cost;

  // Estimates.
  for (int i = 0; i < n; ++i) result.offsets_rad[i] = state.offsets[static_cast<std::size_t>(i)];
  result.T_base_fixture = state.T_base_fixture();
  if (!options.second_fixture_records.empty()) result.T_base_fixture_2 = state.T_base_fixture_2();
  for (int j : options.fixed_joints) result.identifiability[j] = "held fixed by the user at 0";
  if (options.offset_bound_rad) {
    for (int i = 0; i < n; ++i)
      if (freedom.offset[i] && std::abs(std::abs(state.offsets[i]) - *options.offset_bound_rad) < 1e-9)
        result.warnings.push_back(offset_label(i) + " ends on its bound of " +
                                  std::to_string(*options.offset_bound_rad) + " rad: the bound, not the data, sets it");
  }

  summarise_records(problem, options, model, state, built, records, result);
  parameter_values(built, state, result);
  result.parameter_names = built.labels;
  if (!result.converged || !options.analyse) {
    for (int i = 0; i < n; ++i)
      if (freedom.offset[i]) result.identifiability[i] = result.converged ? "estimated (not analysed)" : "not converged";
    return;
  }

  Svd svd;
  const std::vector<std::string> weak_reason = weak_offsets_at(built, options, n, svd, result);
  covariance_at(built, svd, options, n, weak_reason, result);
}

bool positive_finite(double x) { return x > 0 && std::isfinite(x); }

// The priors a problem may carry, checked before any solve.
void check_priors(const CalibrationProblem& problem) {
  if (problem.fixture_prior) {
    if (!problem.T_base_fixture_guess)
      throw std::invalid_argument("fixture prior: needs T_base_fixture_guess, the pose it is centred on");
    if (!problem.T_base_fixture_guess->matrix().allFinite())
      throw std::invalid_argument("fixture prior: T_base_fixture_guess is not finite");
    if (!positive_finite(problem.fixture_prior->translation_mm) || !positive_finite(problem.fixture_prior->rotation_rad))
      throw std::invalid_argument("fixture prior: translation_mm and rotation_rad must be > 0 and finite");
  }
  if (problem.offset_prior_rad && !positive_finite(*problem.offset_prior_rad))
    throw std::invalid_argument("offset prior: offset_prior_rad must be > 0 and finite");
}

}  // namespace

Deviation psd_deviation(const CalibrationResult& result, std::size_t k) {
  return k < result.psd_deviations.size() ? result.psd_deviations[k] : Deviation{0.0, 0.0, 0.0, 0.0};
}

kinematics::LaserBeam calibrated_laser(const kinematics::LaserBeam& nominal, const CalibrationResult& result) {
  kinematics::LaserBeam laser = nominal;
  const kinematics::Ray<double> ray =
      deviated_laser<double>(nominal, laser_mount_basis(nominal.direction_flange), result.laser_deviation.data());
  laser.origin_flange_mm = ray.origin;
  laser.direction_flange = ray.direction;
  return laser;
}

kinematics::Fixture calibrated_fixture(const kinematics::Fixture& drawing, const CalibrationResult& result) {
  kinematics::Fixture fixture = drawing;
  for (std::size_t k = 0; k < fixture.psds.size(); ++k) {
    const Deviation d = psd_deviation(result, k);
    fixture.psds[k].T_fixture_psd = deviated_psd<double>(drawing.psds[k].T_fixture_psd, d.data());
  }
  return fixture;
}

CalibrationResult calibrate(const CalibrationProblem& problem, const SolverOptions& options) {
  CalibrationResult result;
  const int n = problem.robot.joint_count();
  std::vector<std::string> warnings;
  std::vector<PreparedRecord> records = detail::prepare_records(problem, warnings);
  result.warnings = warnings;
  result.offsets_rad = Eigen::VectorXd::Zero(n);
  result.offsets_sigma_rad.assign(static_cast<std::size_t>(n), std::nullopt);
  result.identifiable.assign(static_cast<std::size_t>(n), false);
  result.identifiability.assign(static_cast<std::size_t>(n), "not estimated");
  result.offset_correlation = Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::quiet_NaN());
  if (options.weight_updates < 1) throw std::invalid_argument("solver options: weight_updates must be >= 1");
  if (options.offset_bound_rad && !(*options.offset_bound_rad > 0))
    throw std::invalid_argument("solver options: offset_bound_rad must be > 0");
  for (int j : options.fixed_joints)
    if (j < 0 || j >= n) throw std::invalid_argument("solver options: fixed joint " + std::to_string(j) + " out of range");
  check_priors(problem);
  if (records.empty()) {
    result.status = "no usable records";
    return result;
  }
  result.records_used = static_cast<int>(records.size());

  FullModel model(problem, options, records);
  State state;
  state.offsets.assign(static_cast<std::size_t>(n), 0.0);
  state.psd_deviation.assign(problem.fixture.psds.size(), {0, 0, 0, 0});
  if (options.full_model) {
    state.link.assign(static_cast<std::size_t>(kLinkComponents * n), 0.0);
    result.link_parameters = link_parameter_list(n);
    result.origin_corrections.assign(static_cast<std::size_t>(n), Eigen::Isometry3d::Identity());  // until solved
  }

  // What is free: the layout's (parameter_layout.hpp), shared with the observability prediction.
  const detail::ParameterLayout& layout = model.layout();
  Freedom all;
  for (int i = 0; i < n; ++i) all.offset.push_back(layout[layout.offset(i)].free);
  for (int k = 0; k < layout.psds; ++k) all.psd.push_back(layout[layout.psd(k)].free);
  all.laser = layout[layout.laser()].free;
  const auto has_tolerance = [](const kinematics::Psd& psd) { return detail::usable_tolerance(psd.tolerance); };
  if (options.free_psd_geometry && std::none_of(problem.fixture.psds.begin(), problem.fixture.psds.end(), has_tolerance))
    result.warnings.push_back("free PSD geometry asked for, but no PSD has a tolerance: the drawing is taken as exact");
  if (options.free_laser_mount && !all.laser)
    result.warnings.push_back("free laser mount asked for, but the laser has no tolerance: taken as exact");
  Freedom fixture_only = all;
  std::fill(fixture_only.offset.begin(), fixture_only.offset.end(), false);
  std::fill(fixture_only.psd.begin(), fixture_only.psd.end(), false);
  fixture_only.laser = false;
  if (options.full_model) {
    all.link.assign(state.link.size(), true);
    fixture_only.link.assign(state.link.size(), false);
  }

  // Stage 1 from the given estimate (if any) and every closed-form candidate;
  // stage 2 from each distinct fixture minimum, the cheapest few; the best kept.
  std::vector<Eigen::Isometry3d> starts;
  if (problem.T_base_fixture_guess) starts.push_back(*problem.T_base_fixture_guess);
  if (!problem.fixture_prior)  // with a prior the guess is where the fixture is believed to be
    for (const Eigen::Isometry3d& candidate : fixture_pose_candidates(problem)) starts.push_back(candidate);
  if (starts.empty()) {
    result.status = "cannot start: the records do not fix the fixture's orientation and position (no lit PSD, or the "
                    "beams of all records parallel with no second target); give an estimate of T_base_fixture";
    return result;
  }
  // With a prior the records need not place the fixture alone: everything is
  // solved from the guess (a fixture-alone stage on a few beams would swing
  // the pose far from it to fit them, a minimum the full solve need not leave).
  const std::vector<FixtureMinimum> minima = problem.fixture_prior
                                                 ? guess_as_minimum(model, state, all, starts[0])
                                                 : fit_fixture(model, state, fixture_only, starts, result.iterations);
  if (minima.empty()) {
    result.status = "the fixture pose could not be fitted from any start (the beam misses the PSD planes)";
    return result;
  }
  std::vector<CalibrationResult> finals;
  const std::size_t tries = std::min<std::size_t>(minima.size(), static_cast<std::size_t>(std::max(1, options.max_starts)));
  for (std::size_t k = 0; k < tries; ++k) {
    CalibrationResult attempt = result;
    State from = state;
    from.set_T_base_fixture(minima[k].T_base_fixture);
    solve_from(problem, options, model, from, all, records, attempt);
    finals.push_back(std::move(attempt));
  }
  CalibrationResult best = best_minimum(std::move(finals), result.iterations, options);
  if (options.full_model) fill_link_parameters(problem.robot, best);
  return best;
}

kinematics::RobotModel calibrated_model(const kinematics::RobotModel& robot, const CalibrationResult& result) {
  if (result.link_parameters.empty()) return robot;
  // The free parameters' values (cross-validation moves them there), the
  // held ones' from the list (link_parameter_list's order: joint, component).
  std::vector<double> values;
  for (const LinkParameter& p : result.link_parameters) values.push_back(p.value);
  for (const NamedParameter& p : result.parameters)
    if (p.id.kind == ParameterKind::origin_error)
      values.at(static_cast<std::size_t>(kLinkComponents * p.id.index + p.id.component)) = p.value;
  return kinematics::with_origin_corrections(robot, origin_corrections_of(robot, values));
}

}  // namespace pointcal::solver
