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

double parameter_value(const std::map<std::string, double>& values, const std::string& name) {
  const auto it = values.find(name);
  return it == values.end() ? 0.0 : it->second;
}

}  // namespace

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
  std::map<std::string, double> values;
  for (const auto& p : result.parameters) values[p.name] = p.value;

  std::vector<std::string> warnings;
  const std::vector<detail::PreparedRecord> prepared = detail::prepare_records(problem, warnings);
  std::map<int, const detail::PreparedRecord*> by_id;
  for (const auto& p : prepared) by_id[p.record_id] = &p;

  const auto robot = std::make_shared<const kinematics::RobotModel>(problem.robot);
  const Eigen::Quaterniond q_base_fixture(result.T_base_fixture.linear());
  const double rotation[4] = {q_base_fixture.x(), q_base_fixture.y(), q_base_fixture.z(), q_base_fixture.w()};
  const Eigen::Vector3d t = result.T_base_fixture.translation();
  const double translation[3] = {t.x(), t.y(), t.z()};
  const double laser[4] = {parameter_value(values, "laser.origin_e1_mm"), parameter_value(values, "laser.origin_e2_mm"),
                           parameter_value(values, "laser.tilt_e1_rad"), parameter_value(values, "laser.tilt_e2_rad")};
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
    std::vector<std::array<double, 4>> deviations;
    for (int index : p.chain_psd) {
      const auto& psd = problem.fixture.psds[static_cast<std::size_t>(index)];
      drawn.push_back(psd.T_fixture_psd);
      deviations.push_back({parameter_value(values, psd.id + ".centre_x_mm"), parameter_value(values, psd.id + ".centre_y_mm"),
                            parameter_value(values, psd.id + ".tilt_x_rad"), parameter_value(values, psd.id + ".tilt_y_rad")});
    }
    const int rows = 2 * static_cast<int>(p.readings_mm.size());
    const ChainResidual residual(robot, problem.laser, drawn, p.lit, p.joints_q_rad, p.readings_mm,
                                 Eigen::MatrixXd::Identity(rows, rows));
    std::vector<const double*> blocks;
    for (int i = 0; i < n; ++i) blocks.push_back(&result.offsets_rad[i]);
    blocks.push_back(rotation);
    blocks.push_back(translation);
    for (const auto& d : deviations) blocks.push_back(d.data());
    blocks.push_back(laser);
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
        e.covariance = p.psd_covariance(problem.noise.psd_mm) + s_q2 * J_q * J_q.transpose();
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

std::vector<std::optional<double>> whitened_chi2_of_records(const CalibrationProblem& problem,
                                                            const CalibrationResult& result) {
  std::vector<std::optional<double>> out;
  for (const auto& e : evaluate(problem, result, true)) {
    if (!e) {
      out.emplace_back(std::nullopt);
      continue;
    }
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(e->covariance);
    if (ldlt.info() != Eigen::Success) {
      out.emplace_back(std::nullopt);
      continue;
    }
    out.emplace_back(e->raw.dot(ldlt.solve(e->raw)));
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
    const auto whitened = whitened_chi2_of_records(held_out, fit);
    const double inflation = prediction_inflation(fit);
    cv.fold_inflation.push_back(inflation);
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
      if (fit.converged && whitened[j]) {
        rec.whitened_chi2 = *whitened[j] / inflation;
        cv.held_out_chi2 += *rec.whitened_chi2;
        cv.held_out_coordinates += record_coordinates;
      }
      sum_sq += record_sq;
      coordinates += record_coordinates;
    }
  }
  if (coordinates > 0) cv.held_out_rms_mm = std::sqrt(sum_sq / coordinates);
  return cv;
}

}  // namespace pointcal::solver
