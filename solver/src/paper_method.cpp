#include "pointcal/solver/paper_method.hpp"

#include <cmath>
#include <limits>
#include <memory>
#include <sstream>

#include <ceres/ceres.h>
#include <Eigen/SVD>

#include "pointcal/kinematics/forward_kinematics.hpp"
#include "pointcal/solver/chain_residual.hpp"
#include "prepared_records.hpp"

namespace pointcal::solver {

namespace {

/// Each record's beam line in the base frame at q + delta (nominal laser).
template <typename T>
void beam_lines(const kinematics::RobotModel& robot, const kinematics::LaserBeam& laser,
                const std::vector<Eigen::VectorXd>& joints_q_rad, T const* const* offsets,
                std::vector<kinematics::Vector3<T>>& origin, std::vector<kinematics::Vector3<T>>& direction) {
  const int n = robot.joint_count();
  origin.resize(joints_q_rad.size());
  direction.resize(joints_q_rad.size());
  std::vector<T> joints(static_cast<std::size_t>(n));
  for (std::size_t r = 0; r < joints_q_rad.size(); ++r) {
    for (int i = 0; i < n; ++i) joints[i] = T(joints_q_rad[r][i]) + offsets[i][0];
    const kinematics::Isometry3<T> T_base_flange =
        kinematics::flange_pose<T>(robot, std::span<const T>(joints.data(), joints.size()));
    origin[r] = T_base_flange * laser.origin_flange_mm.cast<T>();
    direction[r] = T_base_flange.linear() * laser.direction_flange.normalized().cast<T>();
  }
}

/// All midpoints minus their mean: one residual block over every offset,
/// since the mean couples all pairs.
struct MidpointSpread {
  std::shared_ptr<const kinematics::RobotModel> robot;
  kinematics::LaserBeam laser;
  std::vector<Eigen::VectorXd> joints_q_rad;  // per record
  std::vector<std::pair<int, int>> pairs;     // record indices
  std::vector<int> group;                     // per pair: its meeting point (chain[0] PSD)
  int groups = 0;

  template <typename T> bool operator()(T const* const* offsets, T* residuals) const {
    std::vector<kinematics::Vector3<T>> origin, direction;
    beam_lines<T>(*robot, laser, joints_q_rad, offsets, origin, direction);
    std::vector<kinematics::Vector3<T>> mid(pairs.size());
    std::vector<kinematics::Vector3<T>> mean(static_cast<std::size_t>(groups), kinematics::Vector3<T>::Zero());
    std::vector<double> count(static_cast<std::size_t>(groups), 0.0);
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const auto& o1 = origin[pairs[k].first];
      const auto& u1 = direction[pairs[k].first];
      const auto& o2 = origin[pairs[k].second];
      const auto& u2 = direction[pairs[k].second];
      const kinematics::Vector3<T> w = o1 - o2;
      const T b = u1.dot(u2), d = u1.dot(w), e = u2.dot(w);
      const T denom = T(1) - b * b;
      const T s = (b * e - d) / denom, t = (e - b * d) / denom;
      mid[k] = T(0.5) * ((o1 + s * u1) + (o2 + t * u2));
      mean[group[k]] += mid[k];
      count[group[k]] += 1.0;
    }
    for (int g = 0; g < groups; ++g) mean[g] /= T(count[g]);
    for (std::size_t k = 0; k < pairs.size(); ++k)
      for (int c = 0; c < 3; ++c) residuals[3 * k + c] = mid[k][c] - mean[group[k]][c];
    return true;
  }
};

/// The original protocol (2 + 2: two poses on each of the lines of targets A
/// = [PSD1, PSD2] and B = [PSD2, PSD1]), whose targets share no meeting
/// point: the poses of one two-PSD target lie on one line, so each pair of
/// them gives a pair of lines that must coincide. Residuals per pair: each
/// line's laser origin off the other line (6 in mm, rank 4: a line has 4 dof).
struct SameLine {
  std::shared_ptr<const kinematics::RobotModel> robot;
  kinematics::LaserBeam laser;
  std::vector<Eigen::VectorXd> joints_q_rad;  // per record
  std::vector<std::pair<int, int>> pairs;     // record indices, same target

  template <typename T> bool operator()(T const* const* offsets, T* residuals) const {
    std::vector<kinematics::Vector3<T>> origin, direction;
    beam_lines<T>(*robot, laser, joints_q_rad, offsets, origin, direction);
    for (std::size_t k = 0; k < pairs.size(); ++k) {
      const auto& o1 = origin[pairs[k].first];
      const auto& u1 = direction[pairs[k].first];
      const auto& o2 = origin[pairs[k].second];
      const auto& u2 = direction[pairs[k].second];
      const kinematics::Vector3<T> w = o2 - o1;
      const kinematics::Vector3<T> off1 = w - u1.dot(w) * u1, off2 = -w + u2.dot(w) * u2;
      for (int c = 0; c < 3; ++c) {
        residuals[6 * k + c] = off1[c];
        residuals[6 * k + 3 + c] = off2[c];
      }
    }
    return true;
  }
};

/// The result before solving: per-joint fields "not estimated", T_base_fixture the guess or the closed-form start.
void init_result(CalibrationResult& result, const CalibrationProblem& problem, int n, int records_used) {
  result.offsets_rad = Eigen::VectorXd::Zero(n);
  result.offsets_sigma_rad.assign(static_cast<std::size_t>(n), std::nullopt);
  result.identifiable.assign(static_cast<std::size_t>(n), false);
  result.identifiability.assign(static_cast<std::size_t>(n), "not estimated");
  result.offset_correlation = Eigen::MatrixXd::Constant(n, n, std::numeric_limits<double>::quiet_NaN());
  result.records_used = records_used;
  if (problem.T_base_fixture_guess) {
    result.T_base_fixture = *problem.T_base_fixture_guess;
  } else {
    const auto candidates = fixture_pose_candidates(problem);
    if (!candidates.empty()) result.T_base_fixture = candidates.front();
  }
  result.warnings.push_back("T_base_fixture is not estimated by the paper method: the start estimate is reported");
}

/// Pairs of records of different targets through one first PSD with non-parallel beams (base frame); warns of skips.
std::vector<std::pair<int, int>> meeting_pairs(const CalibrationProblem& problem,
                                               const std::vector<detail::PreparedRecord>& records,
                                               const PaperOptions& options, std::vector<std::string>& warnings) {
  std::vector<std::pair<int, int>> all_pairs;
  int parallel = 0, apart = 0;
  for (std::size_t i = 0; i < records.size(); ++i)
    for (std::size_t j = i + 1; j < records.size(); ++j) {
      if (records[i].target_index == records[j].target_index) continue;
      // Only lines through the same point (the same first PSD) meet.
      if (records[i].chain_psd[0] != records[j].chain_psd[0]) {
        ++apart;
        continue;
      }
      Eigen::Vector3d oi, ui, oj, uj;
      detail::beam_line_base(problem.robot, problem.laser, records[i].joints_q_rad, oi, ui);
      detail::beam_line_base(problem.robot, problem.laser, records[j].joints_q_rad, oj, uj);
      if (ui.cross(uj).norm() < std::sin(options.parallel_tolerance_rad)) {
        ++parallel;
        continue;
      }
      all_pairs.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  if (parallel)
    warnings.push_back(std::to_string(parallel) + " record pair(s) of different targets have (nearly) parallel "
                       "beams and no common perpendicular: skipped");
  if (apart)
    warnings.push_back(std::to_string(apart) + " record pair(s) of different targets aim at different first "
                       "PSDs (their lines need not meet): not paired");
  return all_pairs;
}

/// At most max_pairs of the line pairs, an even subset when there are more (with a warning).
std::vector<std::pair<int, int>> subsample_pairs(const std::vector<std::pair<int, int>>& all_pairs, int max_pairs,
                                                 std::vector<std::string>& warnings) {
  std::vector<std::pair<int, int>> pairs;
  if (static_cast<int>(all_pairs.size()) > max_pairs) {
    const double stride = static_cast<double>(all_pairs.size()) / max_pairs;
    for (int k = 0; k < max_pairs; ++k) pairs.push_back(all_pairs[static_cast<std::size_t>(k * stride)]);
    warnings.push_back("paper method: " + std::to_string(max_pairs) + " of " + std::to_string(all_pairs.size()) +
                       " line pairs used");
  } else {
    pairs = all_pairs;
  }
  return pairs;
}

/// The original 2 + 2 protocol's pairs: two poses of the same two-PSD target (on that target's line).
std::vector<std::pair<int, int>> same_line_pairs(const CalibrationProblem& problem,
                                                 const std::vector<detail::PreparedRecord>& records) {
  std::vector<std::pair<int, int>> same_line;
  for (std::size_t i = 0; i < records.size(); ++i)
    for (std::size_t j = i + 1; j < records.size(); ++j)
      if (records[i].target_index == records[j].target_index &&
          problem.fixture.targets[static_cast<std::size_t>(records[i].target_index)].chain.size() >= 2)
        same_line.emplace_back(static_cast<int>(i), static_cast<int>(j));
  return same_line;
}

/// The method's one residual block over all n offsets, with its residual count and degrees of freedom.
struct PaperCost {
  ceres::CostFunction* cost = nullptr;  // owned by the ceres::Problem it is added to
  int rows = 0, dof = 0;
};

/// Midpoint spread cost (mm): one group per first PSD the pairs meet at, each with its own mean.
PaperCost midpoint_spread_cost(const CalibrationProblem& problem, const std::vector<detail::PreparedRecord>& records,
                               const std::vector<std::pair<int, int>>& pairs,
                               const std::shared_ptr<const kinematics::RobotModel>& robot,
                               const std::vector<Eigen::VectorXd>& joints_q_rad) {
  const int n = problem.robot.joint_count();
  PaperCost result;
  auto* functor = new MidpointSpread;
  functor->robot = robot;
  functor->laser = problem.laser;
  functor->pairs = pairs;
  functor->joints_q_rad = joints_q_rad;
  std::vector<int> group_of_psd(problem.fixture.psds.size(), -1);
  for (const auto& [i, j] : pairs) {
    int& g = group_of_psd[static_cast<std::size_t>(records[i].chain_psd[0])];
    if (g < 0) g = functor->groups++;
    functor->group.push_back(g);
  }
  result.rows = 3 * static_cast<int>(pairs.size());
  result.dof = result.rows - 3 * functor->groups - n;  // each group's mean takes 3
  auto* dynamic = new ceres::DynamicAutoDiffCostFunction<MidpointSpread, ChainResidual::kStride>(functor);
  for (int i = 0; i < n; ++i) dynamic->AddParameterBlock(1);
  dynamic->SetNumResiduals(result.rows);
  result.cost = dynamic;
  return result;
}

/// Same-line cost (mm) of the original 2 + 2 protocol, with a warning that it is used.
PaperCost same_line_cost(const CalibrationProblem& problem, const std::vector<std::pair<int, int>>& same_line,
                         const std::shared_ptr<const kinematics::RobotModel>& robot,
                         const std::vector<Eigen::VectorXd>& joints_q_rad, std::vector<std::string>& warnings) {
  const int n = problem.robot.joint_count();
  PaperCost result;
  warnings.push_back("paper method: no two targets meet at one PSD (the original 2 + 2 protocol): " +
                     std::to_string(same_line.size()) + " pair(s) of poses on one target's line used");
  auto* functor = new SameLine{robot, problem.laser, joints_q_rad, same_line};
  result.rows = 6 * static_cast<int>(same_line.size());
  result.dof = 4 * static_cast<int>(same_line.size()) - n;  // a pair's 6 residuals have rank 4
  auto* dynamic = new ceres::DynamicAutoDiffCostFunction<SameLine, ChainResidual::kStride>(functor);
  for (int i = 0; i < n; ++i) dynamic->AddParameterBlock(1);
  dynamic->SetNumResiduals(result.rows);
  result.cost = dynamic;
  return result;
}

/// The cost of the pairs available: midpoint spread when records meet at a PSD, else same line.
PaperCost paper_cost(const CalibrationProblem& problem, const std::vector<detail::PreparedRecord>& records,
                     const std::vector<std::pair<int, int>>& pairs, const std::vector<std::pair<int, int>>& same_line,
                     std::vector<std::string>& warnings) {
  std::vector<Eigen::VectorXd> joints_q_rad;
  for (const auto& r : records) joints_q_rad.push_back(r.joints_q_rad);
  const auto robot = std::make_shared<const kinematics::RobotModel>(problem.robot);
  if (same_line.empty()) return midpoint_spread_cost(problem, records, pairs, robot, joints_q_rad);
  return same_line_cost(problem, same_line, robot, joints_q_rad, warnings);
}

/// Adds the cost over the offset blocks (rad), each bounded to [-bound_rad, bound_rad].
void add_bounded_offsets(ceres::Problem& p, ceres::CostFunction* cost, const std::vector<double*>& blocks,
                         double bound_rad) {
  p.AddResidualBlock(cost, nullptr, blocks);
  for (double* d : blocks) {
    p.SetParameterLowerBound(d, 0, -bound_rad);
    p.SetParameterUpperBound(d, 0, bound_rad);
  }
}

/// Solves the bounded least squares; records initial and final cost, iterations, convergence and status.
ceres::Solver::Summary solve_offsets(ceres::Problem& p, const PaperOptions& options, CalibrationResult& result) {
  ceres::Solver::Options o;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = options.max_iterations;
  o.function_tolerance = 1e-16;  // gradient and step end it: the cost's change stopped 1e-7 rad short (bench/peers)
  o.gradient_tolerance = 1e-14;
  o.parameter_tolerance = 1e-12;
  o.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  {
    double c0 = 0;
    p.Evaluate(ceres::Problem::EvaluateOptions(), &c0, nullptr, nullptr, nullptr);
    result.initial_cost = c0;
  }
  ceres::Solve(o, &p, &summary);
  result.iterations = static_cast<int>(summary.iterations.size());
  result.final_cost = summary.final_cost;
  result.converged = summary.IsSolutionUsable() && summary.termination_type == ceres::CONVERGENCE;
  result.status = result.converged ? summary.BriefReport() : "not converged: " + summary.message;
  return summary;
}

/// The solved offsets (rad) as parameters, warnings for those on their bound, and the fit's statistics (mm).
void report_offsets(CalibrationResult& result, const std::vector<double>& offsets,
                    const ceres::Solver::Summary& summary, const PaperOptions& options, int rows, int dof) {
  const int n = static_cast<int>(offsets.size());
  for (int i = 0; i < n; ++i) {
    result.offsets_rad[i] = offsets[i];
    const ParameterId id{ParameterKind::joint_offset, i, 0};
    const std::string label = offset_label(i);
    result.parameter_names.push_back(label);
    result.parameters.push_back({label, offsets[i], std::nullopt, std::nullopt, id});
    if (std::abs(std::abs(offsets[i]) - options.bound_rad) < 1e-9)
      result.warnings.push_back(offset_label(i) + " ends on its bound of " +
                                std::to_string(options.bound_rad) + " rad: the bound, not the data, sets it");
  }
  result.residual_rms_mm = std::sqrt(2 * summary.final_cost / rows);
  result.chi2 = 2 * summary.final_cost;  // mm^2: the method has no noise model
  result.dof = dof;
  result.reduced_chi2 = std::numeric_limits<double>::quiet_NaN();
}

/// The (unscaled, all columns in rad) Jacobian at the solution, dense.
Eigen::MatrixXd dense_jacobian(ceres::Problem& p, const std::vector<double*>& blocks) {
  ceres::Problem::EvaluateOptions eo;
  eo.parameter_blocks = blocks;
  ceres::CRSMatrix crs;
  p.Evaluate(eo, nullptr, nullptr, nullptr, &crs);
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
  for (int r = 0; r < crs.num_rows; ++r)
    for (int k = crs.rows[r]; k < crs.rows[r + 1]; ++k) J(r, crs.cols[k]) = crs.values[k];
  return J;
}

/// Its own conditioning from the SVD of its Jacobian: singular values, weak directions and identifiability.
void report_conditioning(CalibrationResult& result, const Eigen::MatrixXd& J, int n, const PaperOptions& options) {
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(J, Eigen::ComputeFullV);
  result.singular_values = Eigen::VectorXd::Zero(n);
  result.singular_values.head(svd.singularValues().size()) = svd.singularValues();
  const double smax = result.singular_values[0];
  const double smin = result.singular_values[n - 1];
  result.condition_number = smin > 0 ? smax / smin : std::numeric_limits<double>::infinity();
  std::vector<bool> null_offset(static_cast<std::size_t>(n), false);
  for (int k = n - 1; k >= 0; --k) {
    const double rel = smax > 0 ? result.singular_values[k] / smax : 0.0;
    if (rel >= 1.0 / options.ill_conditioned_above) break;
    WeakDirection w;
    w.relative_singular_value = rel;
    const Eigen::VectorXd v =
        k < svd.matrixV().cols() ? Eigen::VectorXd(svd.matrixV().col(k)) : Eigen::VectorXd::Zero(n);
    std::ostringstream text;
    text.precision(2);
    for (int i = 0; i < n; ++i)
      if (std::abs(v[i]) > 0.1) {
        w.components.emplace_back(offset_label(i), v[i]);
        text << (v[i] < 0 ? " - " : " + ") << std::fixed << std::abs(v[i]) << " delta_" << i + 1;
        if (std::abs(v[i]) > 0.3) null_offset[i] = true;
      }
    w.description = text.str();
    result.weak_directions.push_back(w);
  }
  if (result.condition_number > options.ill_conditioned_above)
    result.warnings.push_back("paper method ill-conditioned: condition number " +
                              std::to_string(result.condition_number) + " (" +
                              std::to_string(result.weak_directions.size()) + " weak direction(s))");
  for (int i = 0; i < n; ++i) {
    result.identifiable[i] = !null_offset[i];
    result.identifiability[i] = null_offset[i] ? "weak or null direction of the paper method's Jacobian"
                                               : "determined (paper method: no sigma)";
  }
}

}  // namespace

CalibrationResult calibrate_paper(const CalibrationProblem& problem, const PaperOptions& options) {
  CalibrationResult result;
  result.method = "paper";
  const int n = problem.robot.joint_count();
  std::vector<std::string> warnings;
  const std::vector<detail::PreparedRecord> records = detail::prepare_records(problem, warnings);
  result.warnings = warnings;
  init_result(result, problem, n, static_cast<int>(records.size()));

  // Pairs of records of different targets whose lines are not parallel.
  const std::vector<std::pair<int, int>> pairs =
      subsample_pairs(meeting_pairs(problem, records, options, result.warnings), options.max_pairs, result.warnings);
  // The original 2 + 2 protocol: no two targets meet at one PSD; the poses
  // of each two-PSD target are paired on their common line instead.
  std::vector<std::pair<int, int>> same_line;
  if (pairs.size() < 2) same_line = same_line_pairs(problem, records);
  if (pairs.size() < 2 && same_line.size() < 2) {
    result.status = "paper method: fewer than two usable line pairs (needs records of two targets through one PSD "
                    "with non-parallel beams, or two poses on the line of each of two two-PSD targets)";
    return result;
  }
  const PaperCost cost = paper_cost(problem, records, pairs, same_line, result.warnings);
  std::vector<double> offsets(static_cast<std::size_t>(n), 0.0);
  std::vector<double*> blocks;
  for (double& d : offsets) blocks.push_back(&d);
  ceres::Problem p;
  add_bounded_offsets(p, cost.cost, blocks, options.bound_rad);
  const ceres::Solver::Summary summary = solve_offsets(p, options, result);
  report_offsets(result, offsets, summary, options, cost.rows, cost.dof);
  report_conditioning(result, dense_jacobian(p, blocks), n, options);
  return result;
}

}  // namespace pointcal::solver
