#include "pointcal/servo/cell_refinement.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include <Eigen/Cholesky>

#include "pointcal/servo/fine_alignment.hpp"

namespace pointcal::servo {
namespace {

// The unknowns, one block after the other; sigma_ holds each one's prior.
class Parameters {
 public:
  Parameters(const CellModel& nominal, const CellRefinementOptions& o) {
    add(3, o.fixture_sigma_rad);  // fixture rotation, base frame
    add(3, o.fixture_sigma_mm);   // fixture translation
    if (nominal.laser.tolerance) {
      laser_ = size();
      add(2, nominal.laser.tolerance->position_mm);
      add(2, nominal.laser.tolerance->angle_rad);
    }
    offsets_ = size();
    add(nominal.robot.joint_count() - 1, o.joint_offset_sigma_rad);
    for (const auto& psd : nominal.fixture.psds) {
      psd_.push_back(psd.tolerance ? size() : -1);
      if (!psd.tolerance) continue;
      add(2, psd.tolerance->position_mm);
      add(2, psd.tolerance->angle_rad);
    }
  }
  int size() const { return static_cast<int>(sigma_.size()); }
  const std::vector<double>& sigma() const { return sigma_; }

  void apply(const CellModel& nominal, const Eigen::Isometry3d& T0, const Eigen::VectorXd& p, CellModel& model,
             Eigen::Isometry3d& T, Eigen::VectorXd& offsets) const {
    model = nominal;
    const Eigen::Vector3d w = p.segment<3>(0);
    T = T0;
    if (w.norm() > 0) T.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix() * T0.linear();
    T.translation() = T0.translation() + p.segment<3>(3);
    if (laser_ >= 0) {
      const Eigen::Vector3d u = nominal.laser.direction_flange.normalized();
      const Eigen::Vector3d e1 = u.unitOrthogonal(), e2 = u.cross(e1);
      model.laser.origin_flange_mm += p[laser_] * e1 + p[laser_ + 1] * e2;
      model.laser.direction_flange = (u + p[laser_ + 2] * e1 + p[laser_ + 3] * e2).normalized();
    }
    offsets = Eigen::VectorXd::Zero(nominal.robot.joint_count());
    for (int i = 1; i < nominal.robot.joint_count(); ++i) {
      offsets[i] = p[offsets_ + i - 1];
      model.robot.joints[static_cast<std::size_t>(i)].theta_offset_rad += offsets[i];
    }
    for (std::size_t k = 0; k < psd_.size(); ++k) {
      if (psd_[k] < 0) continue;
      const int b = psd_[k];
      auto& frame = model.fixture.psds[k].T_fixture_psd;
      frame = frame * Eigen::Translation3d(p[b], p[b + 1], 0.0) * Eigen::AngleAxisd(p[b + 2], Eigen::Vector3d::UnitX()) *
              Eigen::AngleAxisd(p[b + 3], Eigen::Vector3d::UnitY());
    }
  }

 private:
  void add(int n, double sigma) {
    for (int i = 0; i < n; ++i) sigma_.push_back(sigma);
  }
  std::vector<double> sigma_;
  int laser_ = -1, offsets_ = 0;
  std::vector<int> psd_;
};

// Checks the beams and the options; the number of reading residuals (two per PSD of each beam's chain).
int reading_rows(const CellModel& nominal, const std::vector<AlignedBeam>& beams, const CellRefinementOptions& o) {
  const int n_joints = nominal.robot.joint_count();
  int rows = 0;
  for (std::size_t b = 0; b < beams.size(); ++b) {
    const auto& beam = beams[b];
    const std::string where = "refine_cell: beam " + std::to_string(b);
    if (beam.target_index < 0 || beam.target_index >= static_cast<int>(nominal.fixture.targets.size()))
      throw std::invalid_argument(where + ": target index " + std::to_string(beam.target_index) + " out of range");
    if (beam.joints.size() != n_joints || !beam.joints.allFinite())
      throw std::invalid_argument(where + ": needs " + std::to_string(n_joints) + " finite joints");
    const auto& chain = nominal.fixture.targets[static_cast<std::size_t>(beam.target_index)].chain;
    if (beam.readings_mm.size() != chain.size())
      throw std::invalid_argument(where + ": " + std::to_string(beam.readings_mm.size()) + " readings for a chain of " +
                                  std::to_string(chain.size()));
    for (const auto& r : beam.readings_mm)
      if (!r.allFinite()) throw std::invalid_argument(where + ": non-finite reading");
    rows += 2 * static_cast<int>(chain.size());
  }
  if (!(o.reading_sigma_mm > 0 && o.fixture_sigma_mm > 0 && o.fixture_sigma_rad > 0 && o.joint_offset_sigma_rad > 0) ||
      o.max_iterations < 1)
    throw std::invalid_argument("refine_cell: sigmas must be positive and max_iterations at least 1");
  return rows;
}

// The least-squares problem: the beams' readings against the model at parameters p, then the priors.
struct Problem {
  const CellModel& nominal;
  const Eigen::Isometry3d& T_base_fixture;
  const std::vector<AlignedBeam>& beams;
  const CellRefinementOptions& o;
  const Parameters& params;
  int rows;  // reading residuals; the n priors follow

  // Whitened residuals: the beams' readings, then the priors. A beam the
  // model cannot trace at p counts as far off (the step is then shortened).
  bool residuals(const Eigen::VectorXd& p, Eigen::VectorXd& r) const {
    const int n = params.size();
    CellModel model;
    Eigen::Isometry3d T;
    Eigen::VectorXd offsets;
    params.apply(nominal, T_base_fixture, p, model, T, offsets);
    r.resize(rows + n);
    int row = 0;
    bool traced = true;
    for (const auto& beam : beams) {
      const auto& target = model.fixture.targets[static_cast<std::size_t>(beam.target_index)];
      const ChainModel chain(model, target, T, beam.joints);
      const auto predicted = chain.predict(beam.joints);
      for (std::size_t k = 0; k < beam.readings_mm.size(); ++k, row += 2) {
        if (!predicted) {
          traced = false;
          r.segment<2>(row).setConstant(1e3);
          continue;
        }
        r.segment<2>(row) =
            (predicted->segment<2>(2 * static_cast<Eigen::Index>(k)) - beam.readings_mm[k]) / o.reading_sigma_mm;
      }
    }
    for (int i = 0; i < n; ++i) r[rows + i] = p[i] / params.sigma()[static_cast<std::size_t>(i)];
    return traced;
  }

  // Central-difference Jacobian of the residuals at p, steps of 1e-4 prior sigma.
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& p) const {
    const int n = params.size();
    Eigen::MatrixXd J(rows + n, n);
    for (int i = 0; i < n; ++i) {
      const double h = 1e-4 * params.sigma()[static_cast<std::size_t>(i)];
      Eigen::VectorXd pp = p, pm = p, rp, rm;
      pp[i] += h;
      pm[i] -= h;
      residuals(pp, rp);
      residuals(pm, rm);
      J.col(i) = (rp - rm) / (2 * h);
    }
    return J;
  }
};

// One Levenberg-Marquardt iteration: up to six damped steps until one lowers the cost; false when none does.
// On success p, r, cost and lambda move on, and `converged` says whether the gain was negligible.
bool damped_step(const Problem& problem, Eigen::VectorXd& p, Eigen::VectorXd& r, double& cost, double& lambda,
                 bool& converged) {
  const Eigen::MatrixXd J = problem.jacobian(p);
  const Eigen::MatrixXd H = J.transpose() * J;
  const Eigen::VectorXd g = J.transpose() * r;
  Eigen::VectorXd r_trial;
  bool improved = false;
  for (int attempt = 0; attempt < 6 && !improved; ++attempt) {
    Eigen::MatrixXd A = H;
    A.diagonal() *= 1.0 + lambda;
    const Eigen::VectorXd dp = -A.ldlt().solve(g);
    const Eigen::VectorXd p_trial = p + dp;
    if (!dp.allFinite()) break;
    const bool traced = problem.residuals(p_trial, r_trial);
    const double trial = r_trial.squaredNorm();
    if (traced && trial < cost) {
      const double gain = cost - trial;
      p = p_trial;
      r = r_trial;
      cost = trial;
      lambda = std::max(1e-9, lambda * 0.1);
      improved = true;
      if (gain < 1e-6 * (1 + cost)) converged = true;
    } else {
      lambda *= 10;
    }
  }
  return improved;
}

}  // namespace

RefinedCell refine_cell(const CellModel& nominal, const Eigen::Isometry3d& T_base_fixture,
                        const std::vector<AlignedBeam>& beams, const CellRefinementOptions& o) {
  const int n_joints = nominal.robot.joint_count();
  const int rows = reading_rows(nominal, beams, o);

  const Parameters params(nominal, o);
  const int n = params.size();
  RefinedCell out;
  out.model = nominal;
  out.T_base_fixture = T_base_fixture;
  out.joint_offsets_rad = Eigen::VectorXd::Zero(n_joints);
  out.beams = static_cast<int>(beams.size());
  if (beams.empty()) return out;

  const Problem problem{nominal, T_base_fixture, beams, o, params, rows};
  Eigen::VectorXd p = Eigen::VectorXd::Zero(n), r;
  problem.residuals(p, r);
  double cost = r.squaredNorm();
  double lambda = 1e-6;
  for (int it = 0; it < o.max_iterations; ++it) {
    out.iterations = it + 1;
    bool converged = false;
    if (!damped_step(problem, p, r, cost, lambda, converged) || converged) break;
  }
  params.apply(nominal, T_base_fixture, p, out.model, out.T_base_fixture, out.joint_offsets_rad);
  out.rms_mm = rows ? o.reading_sigma_mm * r.head(rows).norm() / std::sqrt(static_cast<double>(rows)) : 0.0;
  return out;
}

}  // namespace pointcal::servo
