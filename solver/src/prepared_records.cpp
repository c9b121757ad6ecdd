#include "prepared_records.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "pointcal/kinematics/forward_kinematics.hpp"

namespace pointcal::solver::detail {

std::vector<PreparedRecord> prepare_records(const CalibrationProblem& problem, std::vector<std::string>& warnings) {
  problem.robot.validate();
  const kinematics::Fixture& fixture = problem.fixture;
  if (!(problem.noise.psd_mm > 0) || !std::isfinite(problem.noise.psd_mm) || !(problem.noise.joint_rad >= 0) ||
      !std::isfinite(problem.noise.joint_rad))
    throw std::invalid_argument("noise: psd_mm must be > 0 and joint_rad >= 0, both finite");
  if (!(problem.laser.direction_flange.norm() > 0) || !problem.laser.direction_flange.allFinite() ||
      !problem.laser.origin_flange_mm.allFinite())
    throw std::invalid_argument("laser: origin and a non-zero direction must be finite");
  // The chain residual traces each PSD in its drawn frame and takes the
  // rotation's transpose as its inverse: a frame that is not rigid would
  // give wrong crossings without an error. The file readers make them rigid.
  for (const kinematics::Psd& psd : fixture.psds) {
    const Eigen::Matrix3d R = psd.T_fixture_psd.linear();
    if (!psd.T_fixture_psd.matrix().allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-9 ||
        R.determinant() < 0)
      throw std::invalid_argument("fixture PSD '" + psd.id +
                                  "': T_fixture_psd is not a rigid transform (its rotation must be orthonormal, "
                                  "determinant +1, within 1e-9)");
  }
  std::vector<PreparedRecord> out;
  for (const records::Record& record : problem.records) {
    const std::string where = "record " + std::to_string(record.id);
    const int t = fixture.target_index(record.target);
    if (t < 0) throw std::invalid_argument(where + ": target '" + record.target + "' is not a fixture target");
    if (record.joints.size() != problem.robot.joint_count())
      throw std::invalid_argument(where + ": " + std::to_string(record.joints.size()) + " joint readings, robot has " +
                                  std::to_string(problem.robot.joint_count()));
    if (!record.joints.allFinite()) throw std::invalid_argument(where + ": non-finite joint reading");
    const kinematics::Target& target = fixture.targets[static_cast<std::size_t>(t)];
    PreparedRecord p;
    p.record_id = record.id;
    p.target = record.target;
    p.target_index = t;
    p.joints_q_rad = record.joints;
    std::set<int> seen;
    int last_lit = -1;
    for (std::size_t k = 0; k < target.chain.size(); ++k) {
      const int psd = fixture.psd_index(target.chain[k]);
      if (psd < 0)
        throw std::invalid_argument("target '" + target.id + "': chain PSD '" + target.chain[k] + "' is not a fixture PSD");
      if (!seen.insert(psd).second)
        throw std::invalid_argument("target '" + target.id + "': the chain meets PSD '" + target.chain[k] +
                                    "' twice, which the solver does not model");
      if (record.psd.count(target.chain[k])) last_lit = static_cast<int>(k);
    }
    if (last_lit < 0) {
      warnings.push_back(where + ": no PSD of target " + target.id + "'s chain is lit; record skipped");
      continue;
    }
    for (int k = 0; k <= last_lit; ++k) {
      const std::string& id = target.chain[static_cast<std::size_t>(k)];
      p.chain_psd.push_back(fixture.psd_index(id));
      const auto it = record.psd.find(id);
      p.lit.push_back(it != record.psd.end());
      if (it != record.psd.end()) {
        if (!std::isfinite(it->second.x_mm) || !std::isfinite(it->second.y_mm))
          throw std::invalid_argument(where + ": non-finite reading of " + id);
        if (it->second.reads < 1)
          throw std::invalid_argument(where + ": reading of " + id + " averages " + std::to_string(it->second.reads) +
                                      " reads; expected at least 1");
        p.readings_mm.emplace_back(it->second.x_mm, it->second.y_mm);
        p.reads.push_back(it->second.reads);
      }
    }
    out.push_back(std::move(p));
  }
  return out;
}

void beam_line_base(const kinematics::RobotModel& robot, const kinematics::LaserBeam& laser,
                    const Eigen::VectorXd& joints_rad, Eigen::Vector3d& origin, Eigen::Vector3d& direction) {
  const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(robot, joints_rad);
  origin = T_base_flange * laser.origin_flange_mm;
  direction = (T_base_flange.linear() * laser.direction_flange).normalized();
}

std::vector<std::size_t> spread_over_groups(const std::vector<std::vector<std::size_t>>& groups, std::size_t target) {
  std::size_t count = 0;
  for (const auto& members : groups) count += members.size();
  std::vector<std::size_t> out;
  for (const auto& members : groups) {
    const std::size_t take =
        count <= target ? members.size()
                        : std::min(members.size(), std::max<std::size_t>(target * members.size() / count, 8));
    for (std::size_t k = 0; k < take; ++k) out.push_back(members[k * members.size() / take]);
  }
  return out;
}

}  // namespace pointcal::solver::detail
