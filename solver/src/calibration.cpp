// The full model of issue 6. Stages: a fixture pose start (given or closed
// form), the fixture alone with offsets at zero, then everything; whitening
// recomputed at the estimate; gauges found from the SVD and held fixed;
// covariance on the whitened problem.
#include "pointcal/solver/calibration.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <stdexcept>

#include <ceres/ceres.h>
#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/kinematics/target_geometry.hpp"
#include "pointcal/solver/chain_residual.hpp"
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

/// Every estimated quantity, in storage that outlives each ceres::Problem.
struct State {
  std::vector<double> offsets;                 // one block of 1 per joint
  std::array<double, 4> q_base_fixture{0, 0, 0, 1};  // x y z w
  std::array<double, 3> t_base_fixture{0, 0, 0};
  std::array<double, 4> q_base_fixture_2{0, 0, 0, 1};  // SolverOptions::second_fixture_records
  std::array<double, 3> t_base_fixture_2{0, 0, 0};
  std::vector<std::array<double, 4>> psd_deviation;  // per fixture PSD
  std::array<double, 4> laser_deviation{0, 0, 0, 0};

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
};

struct Built {
  std::unique_ptr<ceres::Problem> problem;
  std::vector<ceres::ResidualBlockId> data_blocks;  // one per record
  std::vector<ceres::ResidualBlockId> prior_blocks;
  std::vector<double*> free_blocks;                  // label order
  std::vector<std::string> labels;                   // one per tangent coordinate
  std::vector<std::optional<double>> prior_sigma;    // one per tangent coordinate
  int data_residuals = 0;
};

class FullModel {
 public:
  FullModel(const CalibrationProblem& problem, const SolverOptions& options, std::vector<PreparedRecord> records)
      : problem_(problem),
        options_(options),
        robot_(std::make_shared<const kinematics::RobotModel>(problem.robot)),
        records_(std::move(records)),
        sqrt_information_(records_.size()) {}

  const std::vector<PreparedRecord>& records() const { return records_; }

  /// A residual of record r with the given whitening (identity for raw residuals).
  ChainResidual residual(std::size_t r, const Eigen::MatrixXd& W) const {
    const PreparedRecord& rec = records_[r];
    std::vector<Eigen::Isometry3d> drawn;
    for (int psd : rec.chain_psd) drawn.push_back(problem_.fixture.psds[static_cast<std::size_t>(psd)].T_fixture_psd);
    return ChainResidual(robot_, problem_.laser, drawn, rec.lit, rec.joints_q_rad, rec.readings_mm, W);
  }

  std::vector<double*> blocks_of(std::size_t r, State& s) const {
    std::vector<double*> blocks;
    for (double& d : s.offsets) blocks.push_back(&d);
    const bool second = options_.second_fixture_records.count(records_[r].record_id) > 0;
    blocks.push_back(second ? s.q_base_fixture_2.data() : s.q_base_fixture.data());
    blocks.push_back(second ? s.t_base_fixture_2.data() : s.t_base_fixture.data());
    for (int psd : records_[r].chain_psd) blocks.push_back(s.psd_deviation[static_cast<std::size_t>(psd)].data());
    blocks.push_back(s.laser_deviation.data());
    return blocks;
  }

  /// Raw residual (mm) of record r and its Jacobian with respect to the
  /// readings q (= with respect to the offsets, since theta = q + delta).
  bool raw_residual(std::size_t r, State& s, Eigen::VectorXd& e, Eigen::MatrixXd* J_q) const {
    const ChainResidual res = residual(r, Eigen::MatrixXd::Identity(2 * records_[r].readings_mm.size(),
                                                                    2 * records_[r].readings_mm.size()));
    std::unique_ptr<ceres::CostFunction> cost(ChainResidual::Create(res));
    const std::vector<double*> blocks = blocks_of(r, s);
    const int n = robot_->joint_count(), rows = res.residual_count();
    e.resize(rows);
    std::vector<double*> jacobians(blocks.size(), nullptr);
    std::vector<Eigen::VectorXd> columns;
    if (J_q) {
      columns.assign(static_cast<std::size_t>(n), Eigen::VectorXd(rows));
      for (int i = 0; i < n; ++i) jacobians[i] = columns[i].data();
    }
    if (!cost->Evaluate(blocks.data(), e.data(), J_q ? jacobians.data() : nullptr)) return false;
    if (J_q) {
      J_q->resize(rows, n);
      for (int i = 0; i < n; ++i) J_q->col(i) = columns[i];
    }
    return true;
  }

  /// Recomputes each record's whitening at the estimate: the covariance of the
  /// raw residual is sigma_psd^2 / N I + sigma_q^2 J_q J_q^T (N the reads
  /// averaged into each reading; errors in variables, linearised at the
  /// estimate); W = chol(C^-1)^T so that W^T W = C^-1.
  void update_weights(State& s) {
    const double s_q2 = options_.joint_noise_in_weights ? problem_.noise.joint_rad * problem_.noise.joint_rad : 0.0;
    for (std::size_t r = 0; r < records_.size(); ++r) {
      Eigen::VectorXd e;
      Eigen::MatrixXd J_q;
      Eigen::MatrixXd C = records_[r].psd_covariance(problem_.noise.psd_mm);
      if (s_q2 > 0 && raw_residual(r, s, e, &J_q)) C += s_q2 * J_q * J_q.transpose();
      const Eigen::MatrixXd information = C.inverse();
      sqrt_information_[r] = Eigen::LLT<Eigen::MatrixXd>(information).matrixL().transpose();
    }
  }

  Built build(State& s, const Freedom& f, bool with_loss) const {
    Built b;
    ceres::Problem::Options po;
    b.problem = std::make_unique<ceres::Problem>(po);
    ceres::Problem& p = *b.problem;
    for (std::size_t r = 0; r < records_.size(); ++r) {
      ceres::LossFunction* loss = nullptr;
      if (with_loss && options_.loss == RobustLoss::huber) loss = new ceres::HuberLoss(options_.loss_scale);
      if (with_loss && options_.loss == RobustLoss::cauchy) loss = new ceres::CauchyLoss(options_.loss_scale);
      const ChainResidual res = residual(r, sqrt_information_[r]);
      b.data_residuals += res.residual_count();
      b.data_blocks.push_back(p.AddResidualBlock(ChainResidual::Create(res), loss, blocks_of(r, s)));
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
      b.labels.push_back("delta_" + std::to_string(i + 1));
      b.prior_sigma.push_back(std::nullopt);
    }
    add_fixture_pose(b, s.q_base_fixture.data(), s.t_base_fixture.data(), "T_base_fixture", f.fixture);
    add_fixture_pose(b, s.q_base_fixture_2.data(), s.t_base_fixture_2.data(), "T_base_fixture_2", f.fixture);
    for (std::size_t k = 0; k < problem_.fixture.psds.size(); ++k) {
      double* d = s.psd_deviation[k].data();
      if (!p.HasParameterBlock(d)) continue;  // no record uses this PSD
      const kinematics::Psd& psd = problem_.fixture.psds[k];
      if (!f.psd[k]) {
        p.SetParameterBlockConstant(d);
        continue;
      }
      const std::array<double, 4> sigma{psd.tolerance->position_mm, psd.tolerance->position_mm,
                                        psd.tolerance->angle_rad, psd.tolerance->angle_rad};
      b.prior_blocks.push_back(p.AddResidualBlock(DeviationPrior::Create(sigma), nullptr, d));
      b.free_blocks.push_back(d);
      const char* names[4] = {".centre_x_mm", ".centre_y_mm", ".tilt_x_rad", ".tilt_y_rad"};
      for (int c = 0; c < 4; ++c) {
        b.labels.push_back(psd.id + names[c]);
        b.prior_sigma.push_back(sigma[c]);
      }
    }
    if (f.laser) {
      const kinematics::MountTolerance& tol = *problem_.laser.tolerance;
      const std::array<double, 4> sigma{tol.position_mm, tol.position_mm, tol.angle_rad, tol.angle_rad};
      b.prior_blocks.push_back(p.AddResidualBlock(DeviationPrior::Create(sigma), nullptr, s.laser_deviation.data()));
      b.free_blocks.push_back(s.laser_deviation.data());
      const char* names[4] = {"laser.origin_e1_mm", "laser.origin_e2_mm", "laser.tilt_e1_rad", "laser.tilt_e2_rad"};
      for (int c = 0; c < 4; ++c) {
        b.labels.push_back(names[c]);
        b.prior_sigma.push_back(sigma[c]);
      }
    } else {
      p.SetParameterBlockConstant(s.laser_deviation.data());
    }
    return b;
  }

  /// Frees (or holds) one fixture pose, if any record uses it.
  static void add_fixture_pose(Built& b, double* q, double* t, const std::string& name, bool free) {
    ceres::Problem& p = *b.problem;
    if (!p.HasParameterBlock(q)) return;
    if (!free) {
      p.SetParameterBlockConstant(q);
      p.SetParameterBlockConstant(t);
      return;
    }
    b.free_blocks.push_back(q);
    for (const char* axis : {"x", "y", "z"}) {
      b.labels.push_back(name + ".rot_" + axis + "_rad");
      b.prior_sigma.push_back(std::nullopt);
    }
    b.free_blocks.push_back(t);
    for (const char* axis : {"x", "y", "z"}) {
      b.labels.push_back(name + "." + axis + "_mm");
      b.prior_sigma.push_back(std::nullopt);
    }
  }

  ceres::Solver::Summary solve(Built& b) const {
    ceres::Solver::Options o;
    o.linear_solver_type = ceres::DENSE_QR;  // every parameter is global: a small dense problem
    o.max_num_iterations = options_.max_iterations;
    // Not the cost's relative change: along the flat delta_6 / laser-mount
    // direction (sigma ~25 mrad) it stops 3e-8 rad short; the gradient and
    // step tolerances end the solve instead (bench/peers: agreement to 1e-8).
    o.function_tolerance = 1e-16;
    o.gradient_tolerance = 1e-14;
    o.parameter_tolerance = 1e-12;
    o.num_threads = 1;
    o.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(o, b.problem.get(), &summary);
    return summary;
  }

 private:
  const CalibrationProblem& problem_;
  const SolverOptions& options_;
  std::shared_ptr<const kinematics::RobotModel> robot_;
  std::vector<PreparedRecord> records_;
  std::vector<Eigen::MatrixXd> sqrt_information_;
};

/// Whitened Jacobian over the free blocks at the current values; with
/// `data_only` the rows of the records alone (no prior rows).
Eigen::MatrixXd whitened_jacobian(Built& b, double* cost = nullptr, bool data_only = false) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = b.free_blocks;
  if (data_only) eo.residual_blocks = b.data_blocks;
  ceres::CRSMatrix crs;
  double c = 0;
  b.problem->Evaluate(eo, &c, nullptr, nullptr, &crs);
  if (cost) *cost = c;
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
  return J;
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

struct Svd {
  Eigen::VectorXd singular_values;  // descending, of the column-scaled Jacobian
  Eigen::MatrixXd V;
  double condition = 0;
};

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

std::vector<std::pair<std::string, double>> components_of(const Eigen::VectorXd& v,
                                                          const std::vector<std::string>& labels) {
  std::vector<std::pair<std::string, double>> c;
  for (Eigen::Index k = 0; k < v.size(); ++k)
    if (std::abs(v[k]) > 0.1) c.emplace_back(labels[static_cast<std::size_t>(k)], v[k]);
  std::sort(c.begin(), c.end(), [](const auto& a, const auto& b) { return std::abs(a.second) > std::abs(b.second); });
  return c;
}

double loss_weight(RobustLoss loss, double scale, double s) {
  if (loss == RobustLoss::none) return 1.0;
  double rho[3];
  if (loss == RobustLoss::huber) ceres::HuberLoss(scale).Evaluate(s, rho);
  else ceres::CauchyLoss(scale).Evaluate(s, rho);
  return rho[1];
}

}  // namespace

std::vector<Eigen::Isometry3d> fixture_pose_candidates(const CalibrationProblem& problem) {
  std::vector<std::string> ignored;
  const std::vector<PreparedRecord> records = detail::prepare_records(problem, ignored);
  const kinematics::Fixture& fixture = problem.fixture;
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(problem.robot.joint_count());
  // Each chain's first PSD: the least-squares meeting point of its beams.
  struct Accumulator {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero();
    int count = 0;
  };
  std::vector<Accumulator> point(fixture.psds.size());
  std::vector<Eigen::Vector3d> mean_direction(fixture.targets.size(), Eigen::Vector3d::Zero());
  for (const PreparedRecord& r : records) {
    Eigen::Vector3d o, u;
    detail::beam_line_base(problem.robot, problem.laser, r.joints_q_rad + zero, o, u);
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - u * u.transpose();
    Accumulator& a = point[static_cast<std::size_t>(r.chain_psd[0])];
    a.A += P;
    a.b += P * o;
    ++a.count;
    mean_direction[static_cast<std::size_t>(r.target_index)] += u;
  }
  std::vector<int> located;
  std::vector<Eigen::Vector3d> located_base;
  for (std::size_t k = 0; k < point.size(); ++k) {
    if (point[k].count < 2) continue;
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(point[k].A);
    if (eig.eigenvalues()[0] < 1e-4 * point[k].count) continue;  // all its beams (nearly) parallel
    located.push_back(static_cast<int>(k));
    located_base.push_back(point[k].A.ldlt().solve(point[k].b));
  }
  if (located.empty()) return {};
  // Vector pairs (fixture, base): known beam directions and point differences.
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
  for (std::size_t t = 0; t < fixture.targets.size(); ++t) {
    if (fixture.targets[t].chain.size() < 2 || mean_direction[t].norm() == 0) continue;
    pairs.emplace_back(kinematics::ideal_beam_fixture(fixture, fixture.targets[t]).direction,
                       mean_direction[t].normalized());
  }
  for (std::size_t i = 0; i < located.size(); ++i)
    for (std::size_t j = i + 1; j < located.size(); ++j) {
      const Eigen::Vector3d a = fixture.psds[located[j]].T_fixture_psd.translation() -
                                fixture.psds[located[i]].T_fixture_psd.translation();
      const Eigen::Vector3d b = located_base[j] - located_base[i];
      if (a.norm() > 1e-6 && b.norm() > 1e-6) pairs.emplace_back(a.normalized(), b.normalized());
    }
  if (pairs.empty()) return {};
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (const auto& [a, b] : pairs) H += b * a.transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  std::vector<Eigen::Matrix3d> rotations;
  if (svd.singularValues()[1] > 1e-3 * svd.singularValues()[0]) {
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() > 0 ? 1 : -1;
    rotations.push_back(svd.matrixU() * D * svd.matrixV().transpose());
  } else {
    // One known direction only: the rotation about it is free; try a ring.
    const Eigen::Vector3d a = pairs[0].first, b = pairs[0].second;
    const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
    for (int k = 0; k < 12; ++k)
      rotations.push_back(Eigen::AngleAxisd(2 * M_PI * k / 12, b).toRotationMatrix() * R0);
  }
  std::vector<Eigen::Isometry3d> out;
  for (const Eigen::Matrix3d& R : rotations) {
    Eigen::Vector3d t = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < located.size(); ++i)
      t += located_base[i] - R * fixture.psds[located[i]].T_fixture_psd.translation();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = t / static_cast<double>(located.size());
    out.push_back(T);
  }
  return out;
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
  if (records.empty()) {
    result.status = "no usable records";
    return result;
  }
  result.records_used = static_cast<int>(records.size());

  FullModel model(problem, options, records);
  State state;
  state.offsets.assign(static_cast<std::size_t>(n), 0.0);
  state.psd_deviation.assign(problem.fixture.psds.size(), {0, 0, 0, 0});

  Freedom all;
  all.offset.assign(static_cast<std::size_t>(n), true);
  for (int j : options.fixed_joints) all.offset[j] = false;
  all.psd.assign(problem.fixture.psds.size(), false);
  for (std::size_t k = 0; k < problem.fixture.psds.size(); ++k)
    all.psd[k] = options.free_psd_geometry && problem.fixture.psds[k].tolerance &&
                 problem.fixture.psds[k].tolerance->position_mm > 0 && problem.fixture.psds[k].tolerance->angle_rad > 0;
  all.laser = options.free_laser_mount && problem.laser.tolerance && problem.laser.tolerance->position_mm > 0 &&
              problem.laser.tolerance->angle_rad > 0;
  if (options.free_psd_geometry && std::none_of(all.psd.begin(), all.psd.end(), [](bool b) { return b; }))
    result.warnings.push_back("free PSD geometry asked for, but no PSD has a tolerance: the drawing is taken as exact");
  if (options.free_laser_mount && !all.laser)
    result.warnings.push_back("free laser mount asked for, but the laser has no tolerance: taken as exact");
  Freedom fixture_only = all;
  std::fill(fixture_only.offset.begin(), fixture_only.offset.end(), false);
  std::fill(fixture_only.psd.begin(), fixture_only.psd.end(), false);
  fixture_only.laser = false;

  // Stage 1: the fixture pose alone, offsets at zero, from each start.
  std::vector<Eigen::Isometry3d> starts;
  if (problem.T_base_fixture_guess) starts.push_back(*problem.T_base_fixture_guess);
  else starts = fixture_pose_candidates(problem);
  if (starts.empty()) {
    result.status = "cannot start: the records do not locate any PSD (beams of each target all parallel or too few); "
                    "give an estimate of T_base_fixture";
    return result;
  }
  double best_cost = std::numeric_limits<double>::infinity();
  Eigen::Isometry3d best = starts[0];
  for (const Eigen::Isometry3d& start : starts) {
    state.set_T_base_fixture(start);
    model.update_weights(state);
    Built b = model.build(state, fixture_only, false);
    double c0 = 0;
    if (!b.problem->Evaluate(ceres::Problem::EvaluateOptions(), &c0, nullptr, nullptr, nullptr)) continue;
    const ceres::Solver::Summary s = model.solve(b);
    result.iterations += static_cast<int>(s.iterations.size());
    if (s.IsSolutionUsable() && s.final_cost < best_cost) {
      best_cost = s.final_cost;
      best = state.T_base_fixture();
      result.initial_cost = c0;  // at the start that won
    }
  }
  if (!std::isfinite(best_cost)) {
    result.status = "the fixture pose could not be fitted from any start (the beam misses the PSD planes)";
    return result;
  }
  state.set_T_base_fixture(best);

  // Stage 2: everything, whitening recomputed at the estimate between passes.
  // Gauges (null directions of the whitened Jacobian, each held fixed at the
  // offset most aligned with it) are looked for before the first solve, where
  // the structural ones (delta_1 against the fixture pose) already show, so
  // they cost no extra solve; and again after each solve, for those only the
  // solution reveals (then fixed and re-solved).
  Freedom freedom = all;
  ceres::Solver::Summary summary;
  Built built;
  // Fixes the free offset most aligned with a null direction of the
  // records' Jacobian, if it has one; false when it has none (or, with a
  // warning when `warn`, when the whole problem is rank deficient in other
  // parameters). Gauges are null directions of the records alone: a prior
  // (a laser mount or PSD tolerance) gives such a direction a finite sigma,
  // but that sigma is the prior's, not the data's (with the laser mount
  // free, a roll about the last joint axis moves the beam exactly as a mount
  // change does, so delta_N would carry the mount prior's number).
  auto fix_gauge = [&](Built& b, bool warn) {
    const Svd data_svd = analyse(whitened_jacobian(b, nullptr, true));
    const double data_smax = data_svd.singular_values.size() ? data_svd.singular_values[0] : 0.0;
    int chosen = -1;
    double best_component = 0.0;
    Eigen::VectorXd v;
    for (Eigen::Index k = data_svd.singular_values.size() - 1; k >= 0; --k) {
      if (data_svd.singular_values[k] > options.null_tolerance * data_smax) break;
      const Eigen::VectorXd vk = data_svd.V.col(k);
      for (Eigen::Index c = 0; c < vk.size(); ++c) {
        const std::string& label = b.labels[static_cast<std::size_t>(c)];
        if (label.rfind("delta_", 0) == 0 && std::abs(vk[c]) >= 0.05 && std::abs(vk[c]) > best_component) {
          best_component = std::abs(vk[c]);
          chosen = std::stoi(label.substr(6)) - 1;
          v = vk;
        }
      }
    }
    if (chosen < 0) {
      // No offset in the records' null space; the full problem (priors
      // included) must still have full rank.
      const Svd svd = analyse(whitened_jacobian(b));
      const double smax = svd.singular_values.size() ? svd.singular_values[0] : 0.0;
      const Eigen::Index last = svd.singular_values.size() - 1;
      if (warn && last >= 0 && svd.singular_values[last] <= options.null_tolerance * smax)
        result.warnings.push_back("rank deficient in parameters other than the offsets: " +
                                  describe(components_of(svd.V.col(last), b.labels)));
      return false;
    }
    const auto components = components_of(v, b.labels);
    std::string partners;
    for (const auto& [name, value] : components)
      if (name != "delta_" + std::to_string(chosen + 1)) partners += (partners.empty() ? "" : ", ") + name;
    freedom.offset[chosen] = false;
    state.offsets[chosen] = 0.0;
    result.gauges.push_back("delta_" + std::to_string(chosen + 1));
    result.identifiability[chosen] = "gauge: the data cannot tell it from " +
                                     (partners.empty() ? std::string("nothing else (no record depends on it)") : partners) +
                                     " (null direction " + describe(components) + "); held at 0";
    return true;
  };
  for (int pass = 0; pass < options.weight_updates; ++pass) {
    model.update_weights(state);
    // Not with offset bounds: Ceres' bounded steps are path dependent, and
    // from this start they can stall on a bound at a higher cost.
    if (pass == 0 && options.analyse && !options.offset_bound_rad) {
      for (int round = 0; round < n; ++round) {
        Built start = model.build(state, freedom, true);
        if (!fix_gauge(start, false)) break;
      }
    }
    for (int gauge_round = 0; gauge_round <= n; ++gauge_round) {
      built = model.build(state, freedom, true);
      summary = model.solve(built);
      result.iterations += static_cast<int>(summary.iterations.size());
      if (!summary.IsSolutionUsable()) break;
      if (!options.analyse) break;
      if (!fix_gauge(built, true)) break;
    }
    if (!summary.IsSolutionUsable()) break;
  }
  result.converged = summary.IsSolutionUsable() && summary.termination_type == ceres::CONVERGENCE;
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
        result.warnings.push_back("delta_" + std::to_string(i + 1) + " ends on its bound of " +
                                  std::to_string(*options.offset_bound_rad) + " rad: the bound, not the data, sets it");
  }

  // Residuals per record and PSD, chi^2, robust weights.
  double sum_sq_mm = 0, chi2_data = 0;
  int coordinates = 0;
  for (std::size_t r = 0; r < records.size(); ++r) {
    RecordResidual rr;
    rr.record_id = records[r].record_id;
    rr.target = records[r].target;
    Eigen::VectorXd e;
    model.raw_residual(r, state, e, nullptr);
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
  result.dof = built.data_residuals + 4 * static_cast<int>(built.prior_blocks.size()) - free_parameters;
  result.reduced_chi2 = result.dof > 0 ? result.chi2 / result.dof : std::numeric_limits<double>::quiet_NaN();
  if (!result.downweighted_records.empty())
    result.warnings.push_back(std::to_string(result.downweighted_records.size()) +
                              " record(s) down-weighted by the robust loss");
  if (result.dof > 0 && result.reduced_chi2 > 3.0)
    result.warnings.push_back("reduced chi^2 = " + std::to_string(result.reduced_chi2) +
                              ": the residuals are larger than the noise model says");

  for (std::size_t k = 0; k < built.labels.size(); ++k)
    result.parameters.push_back({built.labels[k], 0.0, std::nullopt, built.prior_sigma[k]});
  {
    std::size_t col = 0;
    for (double* block : built.free_blocks) {
      if (block == state.q_base_fixture.data() || block == state.q_base_fixture_2.data()) {
        col += 3;  // a rotation's value is its tangent at the estimate: 0
        continue;
      }
      for (int c = 0; c < built.problem->ParameterBlockSize(block); ++c) result.parameters[col++].value = block[c];
    }
  }
  result.parameter_names = built.labels;
  if (!result.converged || !options.analyse) {
    for (int i = 0; i < n; ++i)
      if (freedom.offset[i]) result.identifiability[i] = result.converged ? "estimated (not analysed)" : "not converged";
    return result;
  }

  // Identifiability at the solution.
  const Eigen::MatrixXd J = whitened_jacobian(built);
  const Svd svd = analyse(J);
  result.singular_values = svd.singular_values;
  result.condition_number = svd.condition;
  const double smax = svd.singular_values.size() ? svd.singular_values[0] : 0.0;
  std::vector<bool> weak_offset(static_cast<std::size_t>(n), false);
  std::vector<std::string> weak_reason(static_cast<std::size_t>(n));
  for (Eigen::Index k = svd.singular_values.size() - 1; k >= 0; --k) {
    const double rel = smax > 0 ? svd.singular_values[k] / smax : 0.0;
    if (rel >= options.weak_tolerance) break;
    WeakDirection w;
    w.relative_singular_value = rel;
    w.components = components_of(svd.V.col(k), built.labels);
    w.description = describe(w.components);
    for (const auto& [name, value] : w.components)
      if (name.rfind("delta_", 0) == 0 && std::abs(value) > 0.3) {
        const int j = std::stoi(name.substr(6)) - 1;
        weak_offset[j] = true;
        weak_reason[j] = "weakly determined: relative singular value " + std::to_string(rel) + " along " + w.description;
      }
    result.warnings.push_back("weak direction (relative singular value " + std::to_string(rel) + "): " + w.description);
    result.weak_directions.push_back(std::move(w));
  }

  // Covariance of the whitened problem (unit residual covariance by construction).
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = 0;
  co.num_threads = 1;
  ceres::Covariance covariance(co);
  std::vector<const double*> blocks(built.free_blocks.begin(), built.free_blocks.end());
  const int m = static_cast<int>(built.labels.size());
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> cov(m, m);
  const bool covariance_ok = covariance.Compute(blocks, built.problem.get()) &&
                             covariance.GetCovarianceMatrixInTangentSpace(blocks, cov.data());
  if (!covariance_ok) {
    result.warnings.push_back("covariance not computed: the whitened Jacobian is rank deficient at the solution "
                              "(condition number " + std::to_string(svd.condition) + ")");
  }
  std::vector<int> offset_col(static_cast<std::size_t>(n), -1);
  for (int k = 0; k < m; ++k)
    if (built.labels[k].rfind("delta_", 0) == 0) offset_col[std::stoi(built.labels[k].substr(6)) - 1] = k;
  if (covariance_ok) {
    for (int k = 0; k < m; ++k) result.parameters[k].sigma = std::sqrt(cov(k, k));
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
    if (weak_offset[i] || !covariance_ok) {
      result.identifiability[i] = weak_offset[i] ? weak_reason[i] : "covariance failed (rank deficient)";
    } else {
      result.identifiable[i] = true;
      result.identifiability[i] = "identified";
    }
  }
  for (const Correlation& c : result.strong_correlations)
    result.warnings.push_back("strongly correlated: " + c.first + " and " + c.second + " (rho = " + std::to_string(c.rho) + ")");
  return result;
}

}  // namespace pointcal::solver
