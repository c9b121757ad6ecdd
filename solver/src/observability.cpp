// Predicted covariance and greedy pose choice (observability.hpp): the same
// residuals, whitening and priors as calibrate, linearised once.
#include "pointcal/solver/observability.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <stdexcept>

#include <ceres/manifold.h>
#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include "pointcal/solver/chain_residual.hpp"
#include "parameter_layout.hpp"
#include "prepared_records.hpp"

namespace pointcal::solver {
namespace {

using detail::PreparedRecord;

using Layout = detail::ParameterLayout;

struct Linearised {
  Layout layout;
  std::vector<Eigen::MatrixXd> rows;  // per record: whitened Jacobian, all columns
  std::vector<std::string> labels;    // all columns
  std::vector<bool> free;             // per column, before gauges
  Eigen::VectorXd prior_information;  // per column: 1 / sigma^2, 0 without a prior
};

// The offsets and origin errors are estimated; the rest are nuisances.
bool estimated(const Layout& L, int column) { return column < L.joints || column >= L.link(); }

// The columns: calibrate's layout (parameter_layout.hpp), with each prior's
// information in the columns' units: a fixture rotation's column is the
// tangent of Ceres' quaternion manifold, half the rotation vector the prior
// is stated in, so its information is 4 / sigma^2.
Linearised columns(const CalibrationProblem& problem, const SolverOptions& options,
                   const std::vector<PreparedRecord>& records) {
  Linearised out;
  out.layout = detail::parameter_layout(problem, options, records);
  const Layout& L = out.layout;
  if (L.second_fixture)
    throw std::invalid_argument("observability: a second fixture pose (second_fixture_records) is not predicted");
  const int P = L.size();
  out.prior_information = Eigen::VectorXd::Zero(P);
  for (int c = 0; c < P; ++c) {
    const detail::LayoutColumn& column = L[c];
    out.labels.push_back(parameter_label(column.id, problem.fixture));
    out.free.push_back(column.free);
    if (!column.prior_sigma) continue;
    const double unit = column.id.kind == ParameterKind::fixture_rotation ? 0.5 : 1.0;  // tangent per rotation-vector rad
    out.prior_information[c] = 1.0 / (unit * unit * *column.prior_sigma * *column.prior_sigma);
  }
  return out;
}

Linearised linearise(const CalibrationProblem& problem, const SolverOptions& options) {
  if (!problem.T_base_fixture_guess)
    throw std::invalid_argument("observability: a fixture pose estimate (T_base_fixture_guess) is required");
  std::vector<std::string> warnings;
  const std::vector<PreparedRecord> records = detail::prepare_records(problem, warnings);
  Linearised out = columns(problem, options, records);
  const Layout& L = out.layout;
  const kinematics::Fixture& fixture = problem.fixture;
  const int P = L.size();
  // The linearisation point: zero offsets and deviations, the fixture estimate.
  const Eigen::Quaterniond q_fixture(problem.T_base_fixture_guess->linear());
  double q_block[4] = {q_fixture.x(), q_fixture.y(), q_fixture.z(), q_fixture.w()};
  double t_block[3] = {problem.T_base_fixture_guess->translation().x(), problem.T_base_fixture_guess->translation().y(),
                       problem.T_base_fixture_guess->translation().z()};
  double zero4[4] = {0, 0, 0, 0};
  std::vector<double> offsets(static_cast<std::size_t>(L.joints), 0.0), links(static_cast<std::size_t>(L.links), 0.0);
  const auto tilt_axes = options.full_model ? link_tilt_axes(problem.robot)
                                            : std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>>{};
  double plus_jacobian[12];
  ceres::EigenQuaternionManifold().PlusJacobian(q_block, plus_jacobian);
  const Eigen::Map<const Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> dq_dtangent(plus_jacobian);

  const auto robot = std::make_shared<const kinematics::RobotModel>(problem.robot);
  const double s_q2 = options.joint_noise_in_weights ? problem.noise.joint_rad * problem.noise.joint_rad : 0.0;
  for (const PreparedRecord& rec : records) {
    std::vector<Eigen::Isometry3d> drawn;
    for (int k : rec.chain_psd) drawn.push_back(fixture.psds[static_cast<std::size_t>(k)].T_fixture_psd);
    const int rows = 2 * static_cast<int>(rec.readings_mm.size());
    const ChainResidual raw(robot, problem.laser, drawn, rec.lit, rec.joints_q_rad, rec.readings_mm,
                            Eigen::MatrixXd::Identity(rows, rows), tilt_axes);
    std::unique_ptr<ceres::CostFunction> cost(ChainResidual::Create(raw));
    std::vector<double*> blocks;
    for (double& d : offsets) blocks.push_back(&d);
    blocks.push_back(q_block);
    blocks.push_back(t_block);
    for (std::size_t k = 0; k < rec.chain_psd.size(); ++k) blocks.push_back(zero4);
    blocks.push_back(zero4);
    if (L.links) blocks.push_back(links.data());
    const std::vector<int> sizes = raw.block_sizes();
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jac;
    std::vector<double*> jac_ptr;
    for (int size : sizes) {
      jac.emplace_back(rows, size);
      jac_ptr.push_back(jac.back().data());
    }
    Eigen::VectorXd e(rows);
    if (!cost->Evaluate(blocks.data(), e.data(), jac_ptr.data()))
      throw std::invalid_argument("observability: record " + std::to_string(rec.record_id) +
                                  ": the beam misses its chain at the estimate");
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, P);
    for (int i = 0; i < L.joints; ++i) J.col(i) = jac[static_cast<std::size_t>(i)].col(0);
    J.middleCols(L.rotation(), 3) = jac[static_cast<std::size_t>(L.joints)] * dq_dtangent;
    J.middleCols(L.translation(), 3) = jac[static_cast<std::size_t>(L.joints + 1)];
    for (std::size_t k = 0; k < rec.chain_psd.size(); ++k)
      J.middleCols(L.psd(rec.chain_psd[k]), 4) = jac[static_cast<std::size_t>(L.joints) + 2 + k];
    J.middleCols(L.laser(), 4) = jac[static_cast<std::size_t>(L.joints) + 2 + rec.chain_psd.size()];
    if (L.links) J.middleCols(L.link(), L.links) = jac.back();
    // Whitening as calibrate's: C = s_psd^2 / N I + s_q^2 J_q J_q^T.
    const Eigen::MatrixXd J_q = J.leftCols(L.joints);
    const Eigen::MatrixXd W = detail::whitening(rec.residual_covariance(problem.noise.psd_mm, s_q2, J_q));
    out.rows.push_back(W * J);
  }
  return out;
}

std::vector<int> columns_of(const std::vector<bool>& keep) {
  std::vector<int> c;
  for (std::size_t k = 0; k < keep.size(); ++k)
    if (keep[k]) c.push_back(static_cast<int>(k));
  return c;
}

Eigen::MatrixXd stacked(const Linearised& lin, const std::vector<int>& records, const std::vector<int>& cols) {
  int rows = 0;
  for (int r : records) rows += static_cast<int>(lin.rows[static_cast<std::size_t>(r)].rows());
  Eigen::MatrixXd J(rows, static_cast<Eigen::Index>(cols.size()));
  int row = 0;
  for (int r : records) {
    const Eigen::MatrixXd& Jr = lin.rows[static_cast<std::size_t>(r)];
    for (std::size_t c = 0; c < cols.size(); ++c) J.block(row, static_cast<Eigen::Index>(c), Jr.rows(), 1) = Jr.col(cols[c]);
    row += static_cast<int>(Jr.rows());
  }
  return J;
}

// Offsets in the null space of the records alone, removed one at a time as
// calibrate's gauge rule does (the offset most aligned with a null direction).
std::vector<std::string> remove_gauges(const Linearised& lin, const std::vector<int>& records, std::vector<bool>& free,
                                       double null_tolerance) {
  std::vector<std::string> gauges;
  for (int round = 0; round < lin.layout.joints; ++round) {
    const std::vector<int> cols = columns_of(free);
    const Eigen::MatrixXd J = stacked(lin, records, cols);
    Eigen::VectorXd scale = J.colwise().norm().transpose();
    for (Eigen::Index c = 0; c < scale.size(); ++c)
      if (!(scale[c] > 0)) scale[c] = 1.0;
    const Eigen::MatrixXd Js = J * scale.cwiseInverse().asDiagonal();
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeFullV);
    Eigen::VectorXd s = Eigen::VectorXd::Zero(Js.cols());
    s.head(svd.singularValues().size()) = svd.singularValues();
    const double smax = s.size() ? s[0] : 0.0;
    int chosen = -1;
    double best = 0.0;
    for (Eigen::Index k = s.size() - 1; k >= 0 && s[k] <= null_tolerance * smax; --k)
      for (std::size_t c = 0; c < cols.size(); ++c)
        if (cols[c] < lin.layout.joints && std::abs(svd.matrixV()(static_cast<Eigen::Index>(c), k)) >= 0.05 &&
            std::abs(svd.matrixV()(static_cast<Eigen::Index>(c), k)) > best) {
          best = std::abs(svd.matrixV()(static_cast<Eigen::Index>(c), k));
          chosen = cols[c];
        }
    if (chosen < 0) break;
    free[static_cast<std::size_t>(chosen)] = false;
    gauges.push_back(lin.labels[static_cast<std::size_t>(chosen)]);
  }
  return gauges;
}

std::string null_direction_text(const Eigen::VectorXd& v, const std::vector<std::string>& labels, const std::vector<int>& cols) {
  std::vector<std::pair<double, std::string>> parts;
  for (Eigen::Index c = 0; c < v.size(); ++c)
    if (std::abs(v[c]) > 0.1) parts.push_back({v[c], labels[static_cast<std::size_t>(cols[static_cast<std::size_t>(c)])]});
  std::sort(parts.begin(), parts.end(), [](const auto& a, const auto& b) { return std::abs(a.first) > std::abs(b.first); });
  std::string text;
  char number[32];
  for (std::size_t k = 0; k < parts.size(); ++k) {
    std::snprintf(number, sizeof number, "%.2f", std::abs(parts[k].first));
    text += (k == 0 ? (parts[k].first < 0 ? "-" : "") : (parts[k].first < 0 ? " - " : " + ")) + std::string(number) + " " + parts[k].second;
  }
  return text;
}

// `--model full`: what the records cannot determine, held as calibrate holds
// it (ordered QR: nuisance, offsets, origin errors); offsets held are gauges.
std::vector<std::string> hold_undetermined(const Linearised& lin, const std::vector<int>& records, std::vector<bool>& free,
                                           const SolverOptions& options, std::vector<std::string>* held) {
  if (lin.layout.links == 0) return remove_gauges(lin, records, free, options.null_tolerance);
  const std::vector<int> cols = columns_of(free);
  std::vector<int> order;
  for (int pass = 0; pass < 3; ++pass)
    for (std::size_t c = 0; c < cols.size(); ++c) {
      const int col = cols[c];
      const int group = col < lin.layout.joints ? 1 : col >= lin.layout.link() ? 2 : 0;
      if (group == pass) order.push_back(static_cast<int>(c));
    }
  const BaseParameterSelection selection =
      select_base_parameters(stacked(lin, records, cols), order, options.dependence_tolerance);
  std::vector<std::string> gauges;
  for (std::size_t h = 0; h < selection.held.size(); ++h) {
    const int col = cols[static_cast<std::size_t>(selection.held[h])];
    if (!estimated(lin.layout, col)) continue;  // a nuisance the data cannot see: its prior (or the pseudo-inverse) holds it
    free[static_cast<std::size_t>(col)] = false;
    const std::string& name = lin.labels[static_cast<std::size_t>(col)];
    if (col < lin.layout.joints) gauges.push_back(name);
    else if (held) held->push_back(name + " (null direction " + null_direction_text(selection.null_directions[h], lin.labels, cols) + ")");
  }
  return gauges;
}

Eigen::MatrixXd information_of(const Linearised& lin, const std::vector<int>& records, const std::vector<int>& cols) {
  const Eigen::MatrixXd J = stacked(lin, records, cols);
  Eigen::MatrixXd I = J.transpose() * J;
  for (std::size_t c = 0; c < cols.size(); ++c) I(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(c)) += lin.prior_information[cols[c]];
  return I;
}

PredictedUncertainty predicted_from(const Linearised& lin, const std::vector<int>& records, const std::vector<bool>& free,
                                    std::vector<std::string> gauges) {
  PredictedUncertainty p;
  p.gauges = std::move(gauges);
  const std::vector<int> cols = columns_of(free);
  for (int c : cols) p.labels.push_back(lin.labels[static_cast<std::size_t>(c)]);
  // Condition number of the column-scaled whitened Jacobian, prior rows included.
  Eigen::MatrixXd J = stacked(lin, records, cols);
  Eigen::MatrixXd priors = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(cols.size()), J.cols());
  for (std::size_t c = 0; c < cols.size(); ++c)
    priors(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(c)) = std::sqrt(lin.prior_information[cols[c]]);
  Eigen::MatrixXd A(J.rows() + priors.rows(), J.cols());
  A << J, priors;
  Eigen::VectorXd scale = A.colwise().norm().transpose();
  for (Eigen::Index c = 0; c < scale.size(); ++c)
    if (!(scale[c] > 0)) scale[c] = 1.0;
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A * scale.cwiseInverse().asDiagonal());
  const Eigen::VectorXd s = svd.singularValues();
  const double smin = A.rows() >= A.cols() && s.size() ? s[s.size() - 1] : 0.0;
  p.condition_number = smin > 0 ? s[0] / smin : std::numeric_limits<double>::infinity();
  if (!(smin > 1e-12 * s[0]))
    throw SingularInformation("observability: the information of the chosen poses is singular (condition number " +
                             std::to_string(p.condition_number) + ")");
  const Eigen::MatrixXd I = A.transpose() * A;
  p.covariance = I.ldlt().solve(Eigen::MatrixXd::Identity(I.rows(), I.cols()));
  p.offset_sigma_rad.assign(static_cast<std::size_t>(lin.layout.joints), std::nullopt);
  for (std::size_t c = 0; c < cols.size(); ++c)
    if (cols[c] < lin.layout.joints)
      p.offset_sigma_rad[static_cast<std::size_t>(cols[c])] =
          std::sqrt(p.covariance(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(c)));
  return p;
}

std::vector<int> all_records(const Linearised& lin) {
  std::vector<int> r(lin.rows.size());
  for (std::size_t k = 0; k < r.size(); ++k) r[k] = static_cast<int>(k);
  return r;
}

}  // namespace

PredictedUncertainty predict_uncertainty(const CalibrationProblem& problem, const SolverOptions& options) {
  const Linearised lin = linearise(problem, options);
  const std::vector<int> records = all_records(lin);
  std::vector<bool> free = lin.free;
  std::vector<std::string> held;
  std::vector<std::string> gauges = hold_undetermined(lin, records, free, options, &held);
  PredictedUncertainty p = predicted_from(lin, records, free, std::move(gauges));
  p.held = std::move(held);
  return p;
}

ObservabilitySelection select_by_observability(const CalibrationProblem& candidates,
                                               const std::map<std::string, int>& per_target,
                                               const SolverOptions& options) {
  if (candidates.records.empty())
    throw std::invalid_argument("select_by_observability: no candidate poses to choose from");
  std::vector<std::string> warnings;
  const std::vector<PreparedRecord> prepared = detail::prepare_records(candidates, warnings);
  const Linearised lin = linearise(candidates, options);
  std::vector<bool> free = lin.free;
  std::vector<std::string> gauges = hold_undetermined(lin, all_records(lin), free, options, nullptr);
  const std::vector<int> cols = columns_of(free);
  const Eigen::Index m = static_cast<Eigen::Index>(cols.size());
  std::vector<Eigen::Index> interest, nuisance;  // columns of the offsets and of the rest
  for (Eigen::Index c = 0; c < m; ++c)
    (estimated(lin.layout, cols[static_cast<std::size_t>(c)]) ? interest : nuisance).push_back(c);

  // A ridge far below any record's information keeps the first steps finite.
  Eigen::MatrixXd I = information_of(lin, all_records(lin), cols);
  const Eigen::VectorXd ridge = 1e-9 * I.diagonal().cwiseMax(1e-300);
  I = Eigen::MatrixXd::Zero(m, m);
  for (std::size_t c = 0; c < cols.size(); ++c)
    I(static_cast<Eigen::Index>(c), static_cast<Eigen::Index>(c)) = lin.prior_information[cols[c]] + ridge[static_cast<Eigen::Index>(c)];

  // The offsets' marginal information is the Schur complement
  // S = I_oo - I_on I_nn^-1 I_no, and log det S = log det I - log det I_nn.
  // Adding a record with whitened rows J (at most 2 x chain length of them)
  // changes both by the determinant lemma: log det(I + J^T J) = log det I +
  // log det(1 + J I^-1 J^T), likewise for the nuisance block with J_n, so a
  // candidate's gain needs two small determinants.
  std::vector<Eigen::MatrixXd> rows_of;
  for (std::size_t r = 0; r < lin.rows.size(); ++r) rows_of.push_back(stacked(lin, {static_cast<int>(r)}, cols));
  auto nuisance_rows = [&](const Eigen::MatrixXd& J) {
    Eigen::MatrixXd Jn(J.rows(), static_cast<Eigen::Index>(nuisance.size()));
    for (std::size_t c = 0; c < nuisance.size(); ++c) Jn.col(static_cast<Eigen::Index>(c)) = J.col(nuisance[c]);
    return Jn;
  };
  std::vector<Eigen::MatrixXd> nuisance_of;
  for (const auto& J : rows_of) nuisance_of.push_back(nuisance_rows(J));
  auto log_det_spd = [](const Eigen::MatrixXd& A) {
    const Eigen::LLT<Eigen::MatrixXd> llt(A);
    double v = 0;
    for (Eigen::Index k = 0; k < A.rows(); ++k) v += 2 * std::log(llt.matrixL()(k, k));
    return v;
  };
  std::map<std::string, int> left = per_target;
  std::vector<bool> taken(lin.rows.size(), false);
  ObservabilitySelection out;
  for (;;) {
    const Eigen::MatrixXd I_inv = I.ldlt().solve(Eigen::MatrixXd::Identity(m, m));
    Eigen::MatrixXd I_nn(static_cast<Eigen::Index>(nuisance.size()), static_cast<Eigen::Index>(nuisance.size()));
    for (std::size_t a = 0; a < nuisance.size(); ++a)
      for (std::size_t b = 0; b < nuisance.size(); ++b)
        I_nn(static_cast<Eigen::Index>(a), static_cast<Eigen::Index>(b)) = I(nuisance[a], nuisance[b]);
    const Eigen::MatrixXd I_nn_inv = nuisance.empty() ? Eigen::MatrixXd()
                                                      : Eigen::MatrixXd(I_nn.ldlt().solve(Eigen::MatrixXd::Identity(I_nn.rows(), I_nn.cols())));
    int best = -1;
    double best_gain = -std::numeric_limits<double>::infinity();
    for (std::size_t r = 0; r < lin.rows.size(); ++r) {
      if (taken[r]) continue;
      const auto it = left.find(prepared[r].target);
      if (it == left.end() || it->second <= 0) continue;
      const Eigen::MatrixXd& J = rows_of[r];
      const Eigen::Index k = J.rows();
      double gain = log_det_spd(Eigen::MatrixXd::Identity(k, k) + J * I_inv * J.transpose());
      if (!nuisance.empty()) {
        const Eigen::MatrixXd& Jn = nuisance_of[r];
        gain -= log_det_spd(Eigen::MatrixXd::Identity(k, k) + Jn * I_nn_inv * Jn.transpose());
      }
      if (gain > best_gain) best_gain = gain, best = static_cast<int>(r);
    }
    if (best < 0) break;
    taken[static_cast<std::size_t>(best)] = true;
    --left[prepared[static_cast<std::size_t>(best)].target];
    I += rows_of[static_cast<std::size_t>(best)].transpose() * rows_of[static_cast<std::size_t>(best)];
    out.chosen.push_back(best);
  }
  // Back to indices of candidates.records (records without a lit chain PSD were skipped).
  std::vector<int> index_of_prepared;
  for (const PreparedRecord& p : prepared)
    for (std::size_t k = 0; k < candidates.records.size(); ++k)
      if (candidates.records[k].id == p.record_id) {
        index_of_prepared.push_back(static_cast<int>(k));
        break;
      }
  const std::vector<int> chosen_prepared = out.chosen;
  for (int& c : out.chosen) c = index_of_prepared[static_cast<std::size_t>(c)];
  // Gauges of the chosen set, as calibrate would find them.
  std::vector<bool> chosen_free = lin.free;
  std::vector<std::string> chosen_held;
  std::vector<std::string> chosen_gauges = hold_undetermined(lin, chosen_prepared, chosen_free, options, &chosen_held);
  out.predicted = predicted_from(lin, chosen_prepared, chosen_free, std::move(chosen_gauges));
  out.predicted.held = std::move(chosen_held);
  (void)gauges;
  return out;
}

}  // namespace pointcal::solver
