#include "pointcal/solver/cross_validation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <memory>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <ceres/ceres.h>

#include "pointcal/solver/chain_residual.hpp"
#include "prepared_records.hpp"

namespace pointcal::solver {
namespace {

/// One record evaluated at an estimate: its raw residuals and the covariance
/// of that raw residual under the noise model (PSD noise sigma^2 / N plus the
/// joint noise propagated through the Jacobian with respect to the readings,
/// as calibrate() whitens it).
struct Evaluated {
  std::vector<PsdResidual> psds;
  Eigen::VectorXd raw;
  Eigen::MatrixXd covariance;
};

std::vector<std::optional<Evaluated>> evaluate(const CalibrationProblem& problem, const CalibrationResult& result,
                                               bool with_covariance) {
  const int n = problem.robot.joint_count();
  if (result.offsets_rad.size() != n) {
    throw std::invalid_argument("evaluate records: the result has " + std::to_string(result.offsets_rad.size()) +
                                " offsets, the robot " + std::to_string(n) + " joints");
  }
  if (!result.psd_deviations.empty() && result.psd_deviations.size() != problem.fixture.psds.size())
    throw std::invalid_argument("evaluate records: the result has " + std::to_string(result.psd_deviations.size()) +
                                " PSD deviations, the fixture " + std::to_string(problem.fixture.psds.size()) + " PSDs");

  std::vector<std::string> warnings;
  const std::vector<detail::PreparedRecord> prepared = detail::prepare_records(problem, warnings);
  std::map<int, const detail::PreparedRecord*> by_id;
  for (const auto& p : prepared) by_id[p.record_id] = &p;

  const auto robot = std::make_shared<const kinematics::RobotModel>(calibrated_model(problem.robot, result));
  const Eigen::Quaterniond q_base_fixture(result.T_base_fixture.linear());
  const double rotation[4] = {q_base_fixture.x(), q_base_fixture.y(), q_base_fixture.z(), q_base_fixture.w()};
  const Eigen::Vector3d t = result.T_base_fixture.translation();
  const double translation[3] = {t.x(), t.y(), t.z()};
  const Deviation& laser = result.laser_deviation;
  std::vector<Deviation> psd_deviations;  // every PSD's, zeros where held
  for (std::size_t k = 0; k < problem.fixture.psds.size(); ++k) psd_deviations.push_back(psd_deviation(result, k));
  const double s_q2 = problem.noise.joint_rad * problem.noise.joint_rad;

  std::vector<std::optional<Evaluated>> out;
  out.reserve(problem.records.size());
  for (const auto& record : problem.records) {
    const auto it = by_id.find(record.id);
    if (it == by_id.end()) {
      out.emplace_back(std::nullopt);
      continue;
    }
    const detail::PreparedRecord& p = *it->second;
    std::vector<Eigen::Isometry3d> drawn;
    std::vector<const double*> deviations;
    for (int index : p.chain_psd) {
      drawn.push_back(problem.fixture.psds[static_cast<std::size_t>(index)].T_fixture_psd);
      deviations.push_back(psd_deviations[static_cast<std::size_t>(index)].data());
    }
    const int rows = 2 * static_cast<int>(p.readings_mm.size());
    const ChainResidual residual(robot, problem.laser, drawn, p.lit, p.joints_q_rad, p.readings_mm,
                                 Eigen::MatrixXd::Identity(rows, rows));
    std::vector<const double*> blocks;
    for (int i = 0; i < n; ++i) blocks.push_back(&result.offsets_rad[i]);
    blocks.push_back(rotation);
    blocks.push_back(translation);
    for (const double* d : deviations) blocks.push_back(d);
    blocks.push_back(laser.data());
    Evaluated e;
    e.raw.resize(rows);
    bool ok = false;
    if (with_covariance) {
      // The Jacobian with respect to the offsets is the one with respect to
      // the joint readings (theta = q + delta): auto-diff, as the solver's.
      std::unique_ptr<ceres::CostFunction> cost(ChainResidual::Create(residual));
      std::vector<double*> jacobians(blocks.size(), nullptr);
      std::vector<Eigen::VectorXd> columns(static_cast<std::size_t>(n), Eigen::VectorXd(rows));
      for (int i = 0; i < n; ++i) jacobians[static_cast<std::size_t>(i)] = columns[static_cast<std::size_t>(i)].data();
      ok = cost->Evaluate(blocks.data(), e.raw.data(), jacobians.data());
      if (ok) {
        Eigen::MatrixXd J_q(rows, n);
        for (int i = 0; i < n; ++i) J_q.col(i) = columns[static_cast<std::size_t>(i)];
        e.covariance = p.residual_covariance(problem.noise.psd_mm, s_q2, J_q);
        ok = J_q.allFinite();
      }
    } else {
      ok = residual(blocks.data(), e.raw.data());
    }
    if (!ok || !e.raw.allFinite()) {
      out.emplace_back(std::nullopt);
      continue;
    }
    int row = 0;
    for (std::size_t k = 0; k < p.chain_psd.size(); ++k) {
      if (!p.lit[k]) continue;
      e.psds.push_back({problem.fixture.psds[static_cast<std::size_t>(p.chain_psd[k])].id, e.raw.segment<2>(row)});
      row += 2;
    }
    out.emplace_back(std::move(e));
  }
  return out;
}

/// `fit` with its free parameter k moved by h (in the tangent the
/// covariance is expressed in: offsets, T_base_fixture's rotation tangent of
/// Ceres' quaternion manifold and translation, the deviations, the origin
/// errors through calibrated_model). The second fixture pose moves too,
/// though evaluate() predicts every record with the first.
CalibrationResult moved(const CalibrationResult& fit, std::size_t k, double h) {
  CalibrationResult r;
  r.offsets_rad = fit.offsets_rad;
  r.T_base_fixture = fit.T_base_fixture;
  r.T_base_fixture_2 = fit.T_base_fixture_2;
  r.parameters = fit.parameters;
  r.laser_deviation = fit.laser_deviation;
  r.psd_deviations = fit.psd_deviations;
  r.link_parameters = fit.link_parameters;
  const ParameterId& id = fit.parameters[k].id;
  // Ceres' EigenQuaternionManifold: Plus(q, d) = [cos |d|, sin |d| d / |d|] * q, a
  // rotation by 2 |d| about d, applied in the base frame.
  const auto turn = [&](Eigen::Isometry3d& T) {
    T.linear() = Eigen::AngleAxisd(2 * h, Eigen::Vector3d::Unit(id.component)).toRotationMatrix() * T.linear();
  };
  switch (id.kind) {
    case ParameterKind::unknown:
      throw std::invalid_argument("cross-validation: parameter " + fit.parameters[k].name + " has no kind (ParameterId)");
    case ParameterKind::joint_offset: r.offsets_rad[id.index] += h; break;
    case ParameterKind::fixture_rotation: turn(r.T_base_fixture); break;
    case ParameterKind::fixture_translation: r.T_base_fixture.translation()[id.component] += h; break;
    case ParameterKind::fixture_2_rotation: if (r.T_base_fixture_2) turn(*r.T_base_fixture_2); break;
    case ParameterKind::fixture_2_translation:
      if (r.T_base_fixture_2) r.T_base_fixture_2->translation()[id.component] += h;
      break;
    case ParameterKind::psd_deviation:
      r.psd_deviations.at(static_cast<std::size_t>(id.index))[static_cast<std::size_t>(id.component)] += h;
      break;
    case ParameterKind::laser_deviation: r.laser_deviation[static_cast<std::size_t>(id.component)] += h; break;
    case ParameterKind::origin_error: r.parameters[k].value += h; break;
  }
  return r;
}

/// The held-out records of one fold under its fit: each one's raw residual,
/// and the covariance of all of them together, C + J S J^T (C the noise model
/// per record, J the residuals' Jacobian with respect to the fit's
/// parameters by central differences, S the fit's parameter covariance): the
/// prediction's own uncertainty. Without S (covariance not computed), C times
/// prediction_inflation(fit).
struct FoldPrediction {
  std::vector<int> index;          ///< into the held-out records, those predicted
  std::vector<Eigen::Index> row;   ///< their first row in r
  Eigen::VectorXd r;
  Eigen::MatrixXd covariance;
  bool with_parameters = false;
};

FoldPrediction predict_fold(const CalibrationProblem& held_out, const CalibrationResult& fit) {
  FoldPrediction f;
  const auto base = evaluate(held_out, fit, true);
  Eigen::Index rows = 0;
  for (std::size_t j = 0; j < base.size(); ++j)
    if (base[j]) {
      f.index.push_back(static_cast<int>(j));
      f.row.push_back(rows);
      rows += base[j]->raw.size();
    }
  f.r.resize(rows);
  f.covariance = Eigen::MatrixXd::Zero(rows, rows);
  for (std::size_t k = 0; k < f.index.size(); ++k) {
    const Evaluated& e = *base[static_cast<std::size_t>(f.index[k])];
    f.r.segment(f.row[k], e.raw.size()) = e.raw;
    f.covariance.block(f.row[k], f.row[k], e.raw.size(), e.raw.size()) = e.covariance;
  }
  const Eigen::Index m = static_cast<Eigen::Index>(fit.parameters.size());
  if (fit.parameter_covariance.rows() != m || m == 0 || !fit.parameter_covariance.allFinite()) {
    f.covariance *= prediction_inflation(fit);
    return f;
  }
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(rows, m);
  for (Eigen::Index c = 0; c < m; ++c) {
    const double h = is_length(fit.parameters[static_cast<std::size_t>(c)].id) ? 1e-3 : 1e-5;
    const auto plus = evaluate(held_out, moved(fit, static_cast<std::size_t>(c), h), false);
    const auto minus = evaluate(held_out, moved(fit, static_cast<std::size_t>(c), -h), false);
    for (std::size_t k = 0; k < f.index.size(); ++k) {
      const auto& a = plus[static_cast<std::size_t>(f.index[k])];
      const auto& b = minus[static_cast<std::size_t>(f.index[k])];
      if (a && b && a->raw.size() == b->raw.size())
        J.block(f.row[k], c, a->raw.size(), 1) = (a->raw - b->raw) / (2 * h);
    }
  }
  f.covariance += J * fit.parameter_covariance * J.transpose();
  f.with_parameters = true;
  return f;
}

}  // namespace

std::vector<std::optional<std::vector<PsdResidual>>> evaluate_records(const CalibrationProblem& problem,
                                                                      const CalibrationResult& result) {
  std::vector<std::optional<std::vector<PsdResidual>>> out;
  for (auto& e : evaluate(problem, result, false)) {
    if (e) out.emplace_back(std::move(e->psds));
    else out.emplace_back(std::nullopt);
  }
  return out;
}

double prediction_inflation(const CalibrationResult& fit) {
  // The hat matrix of the whitened (linearised) problem has trace p, the
  // free parameters; a prior's pseudo-residual on parameter j takes
  // sigma_j^2 / prior_j^2 of it, so the data's share is what is left. A
  // parameter without a sigma is not determined by the data (null) and
  // takes none. Data coordinates n: a new record from the same design has
  // the mean leverage p_data / (n - p_data) (random design), so its
  // predicted residual's variance is 1 + that = n / (n - p_data) times the
  // noise.
  double p_data = 0.0;
  for (const NamedParameter& p : fit.parameters) {
    if (!p.sigma) continue;
    double share = 1.0;
    if (p.prior_sigma && *p.prior_sigma > 0) share -= std::min(1.0, (*p.sigma / *p.prior_sigma) * (*p.sigma / *p.prior_sigma));
    p_data += share;
  }
  double n = 0.0;
  for (const RecordResidual& r : fit.records) n += 2.0 * static_cast<double>(r.psds.size());
  if (n <= 0.0) return 1.0;
  return n / std::max(1.0, n - p_data);
}

CrossValidation cross_validate(const CalibrationProblem& problem, const SolverOptions& options, int folds,
                               double in_sample_rms_mm) {
  if (folds < 2) throw std::invalid_argument("cross-validation needs at least 2 folds, got " + std::to_string(folds));
  const int count = static_cast<int>(problem.records.size());
  if (count < folds) {
    throw std::invalid_argument("cross-validation: " + std::to_string(count) + " records cannot make " +
                                std::to_string(folds) + " folds");
  }
  CrossValidation cv;
  cv.folds = folds;
  cv.in_sample_rms_mm = in_sample_rms_mm;
  cv.records.resize(static_cast<std::size_t>(count));
  double sum_sq = 0.0;
  int coordinates = 0;
  for (int fold = 0; fold < folds; ++fold) {
    CalibrationProblem training = problem, held_out = problem;
    training.records.clear();
    held_out.records.clear();
    std::vector<int> held_index;
    for (int k = 0; k < count; ++k) {
      if (k % folds == fold) {
        held_out.records.push_back(problem.records[static_cast<std::size_t>(k)]);
        held_index.push_back(k);
      } else {
        training.records.push_back(problem.records[static_cast<std::size_t>(k)]);
      }
    }
    const CalibrationResult fit = calibrate(training, options);
    if (!fit.converged) cv.warnings.push_back("fold " + std::to_string(fold + 1) + " did not converge: " + fit.status);
    const auto residuals = evaluate_records(held_out, fit);
    // The held-out test's share of this fold: r^T (C + J S J^T)^-1 r over its
    // records together (their prediction errors are correlated through the
    // fit), ~ chi-square(rows) when the noise model holds.
    const FoldPrediction prediction = predict_fold(held_out, fit);
    if (fit.converged && prediction.r.size() > 0) {
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(prediction.covariance);
      if (ldlt.info() == Eigen::Success) {
        cv.held_out_chi2 += prediction.r.dot(ldlt.solve(prediction.r));
        cv.held_out_coordinates += static_cast<int>(prediction.r.size());
        // How much the prediction's uncertainty adds to the noise: tr(C_noise^-1 C) / rows.
        double noise_trace = 0;
        const auto noise_only = evaluate(held_out, fit, true);
        for (std::size_t k = 0; k < prediction.index.size(); ++k) {
          const Evaluated& e = *noise_only[static_cast<std::size_t>(prediction.index[k])];
          const Eigen::Index n_k = e.raw.size();
          noise_trace += e.covariance.ldlt().solve(prediction.covariance.block(prediction.row[k], prediction.row[k], n_k, n_k)).trace();
        }
        cv.fold_inflation.push_back(noise_trace / static_cast<double>(prediction.r.size()));
      } else {
        cv.warnings.push_back("fold " + std::to_string(fold + 1) + ": the held-out prediction's covariance is not positive definite");
      }
    }
    std::map<int, std::size_t> predicted_at;  // held-out index -> position in prediction
    for (std::size_t k = 0; k < prediction.index.size(); ++k) predicted_at[prediction.index[k]] = k;
    for (std::size_t j = 0; j < held_index.size(); ++j) {
      HeldOutRecord& rec = cv.records[static_cast<std::size_t>(held_index[j])];
      rec.record_id = problem.records[static_cast<std::size_t>(held_index[j])].id;
      rec.fold = fold + 1;
      if (!residuals[j]) {
        cv.warnings.push_back("record " + std::to_string(rec.record_id) + " could not be predicted by fold " +
                              std::to_string(fold + 1));
        continue;
      }
      double record_sq = 0.0;
      for (const auto& r : *residuals[j]) record_sq += r.residual_mm.squaredNorm();
      const int record_coordinates = 2 * static_cast<int>(residuals[j]->size());
      rec.rms_mm = record_coordinates ? std::sqrt(record_sq / record_coordinates) : 0.0;
      rec.coordinates = record_coordinates;
      const auto at = predicted_at.find(static_cast<int>(j));
      if (fit.converged && at != predicted_at.end()) {
        const Eigen::Index r0 = prediction.row[at->second], n_k = record_coordinates;
        const Eigen::MatrixXd C = prediction.covariance.block(r0, r0, n_k, n_k);
        const Eigen::VectorXd r = prediction.r.segment(r0, n_k);
        rec.whitened_chi2 = r.dot(C.ldlt().solve(r));
      }
      sum_sq += record_sq;
      coordinates += record_coordinates;
    }
  }
  if (coordinates > 0) cv.held_out_rms_mm = std::sqrt(sum_sq / coordinates);
  return cv;
}

}  // namespace pointcal::solver
