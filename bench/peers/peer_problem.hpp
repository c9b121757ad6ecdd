#pragma once
// The peer comparison's interchange (bench/peers/README.md): a calibration
// problem written as plain JSON that the Octave and scipy peers read, and
// pointcal's own solutions in the same shape. Only data goes out (the
// nominal cell, the records, the noise, the starting fixture poses and the
// gauge choice); the peers implement the formulation themselves from
// docs/ARCHITECTURE.md and the solver headers' documented model.
#include <algorithm>
#include <cmath>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/solver/calibration.hpp"
#include "pointcal/solver/paper_method.hpp"

namespace pointcal::peers {

/// What the peers must do identically to pointcal that is a choice, not data.
struct PeerSettings {
  bool free_psd_geometry = true;
  bool free_laser_mount = true;
  int weight_updates = 2;
  std::vector<int> fixed_joints;  ///< 0-based: pointcal's gauges, held at 0 by every solver
  double paper_bound_rad = 0.0785;
  double paper_parallel_tolerance_rad = 0.01;
  int paper_max_pairs = 4096;
};

namespace json {

inline std::string number(double v) {
  if (!std::isfinite(v)) throw std::invalid_argument("peer export: non-finite number");
  std::ostringstream out;
  out.precision(17);
  out << v;
  return out.str();
}

inline std::string string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out + "\"";
}

template <typename Vector> std::string vector(const Vector& v) {
  std::string out = "[";
  for (Eigen::Index i = 0; i < static_cast<Eigen::Index>(v.size()); ++i) out += (i ? ", " : "") + number(v[i]);
  return out + "]";
}

/// A transform as its 4x4 matrix, row by row.
inline std::string matrix4(const Eigen::Isometry3d& T) {
  std::string out = "[";
  for (int r = 0; r < 4; ++r) {
    out += r ? ", [" : "[";
    for (int c = 0; c < 4; ++c) out += (c ? ", " : "") + number(T.matrix()(r, c));
    out += "]";
  }
  return out + "]";
}

inline std::string tolerance(const std::optional<kinematics::MountTolerance>& t) {
  if (!t) return "null";
  return "{\"position_mm\": " + number(t->position_mm) + ", \"angle_rad\": " + number(t->angle_rad) + "}";
}

inline std::string ints(const std::vector<int>& v) {
  std::string out = "[";
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? ", " : "") + std::to_string(v[i]);
  return out + "]";
}

}  // namespace json

/// The problem as JSON. Each PSD reading carries `reads`, the device reads
/// averaged into it (CONTRACT.md §5): its 1-sigma is psd_mm / sqrt(reads).
/// `starts` are the fixture poses to start from (the
/// solver's guess, else its closed-form candidates), tried in order.
inline std::string problem_json(const solver::CalibrationProblem& p, const std::vector<Eigen::Isometry3d>& starts,
                                const PeerSettings& s) {
  std::ostringstream o;
  o << "{\"format\": \"pointcal-peer-problem\", \"version\": 1,\n";
  o << " \"robot\": {\"convention\": "
    << json::string(p.robot.convention == kinematics::DhConvention::standard ? "dh" : "mdh") << ",\n  \"joints\": [";
  for (std::size_t i = 0; i < p.robot.joints.size(); ++i) {
    const auto& j = p.robot.joints[i];
    o << (i ? ",\n   " : "\n   ") << "{\"d\": " << json::number(j.d_mm) << ", \"a\": " << json::number(j.a_mm)
      << ", \"alpha\": " << json::number(j.alpha_rad) << ", \"theta_offset\": " << json::number(j.theta_offset_rad) << "}";
  }
  o << "],\n  \"T_base_link0\": " << json::matrix4(p.robot.T_base_link0)
    << ",\n  \"T_linkN_flange\": " << json::matrix4(p.robot.T_linkN_flange) << "},\n";
  o << " \"laser\": {\"origin\": " << json::vector(p.laser.origin_flange_mm)
    << ", \"direction\": " << json::vector(p.laser.direction_flange)
    << ", \"tolerance\": " << json::tolerance(p.laser.tolerance) << "},\n";
  o << " \"psds\": [";
  for (std::size_t k = 0; k < p.fixture.psds.size(); ++k) {
    const auto& psd = p.fixture.psds[k];
    o << (k ? ",\n  " : "\n  ") << "{\"id\": " << json::string(psd.id) << ", \"T_fixture_psd\": "
      << json::matrix4(psd.T_fixture_psd) << ", \"tolerance\": " << json::tolerance(psd.tolerance) << "}";
  }
  o << "],\n \"targets\": [";
  for (std::size_t t = 0; t < p.fixture.targets.size(); ++t) {
    const auto& target = p.fixture.targets[t];
    o << (t ? ", " : "") << "{\"id\": " << json::string(target.id) << ", \"chain\": [";
    for (std::size_t k = 0; k < target.chain.size(); ++k) o << (k ? ", " : "") << json::string(target.chain[k]);
    o << "]}";
  }
  o << "],\n \"noise\": {\"joint_rad\": " << json::number(p.noise.joint_rad)
    << ", \"psd_mm\": " << json::number(p.noise.psd_mm) << "},\n";
  o << " \"records\": [";
  for (std::size_t r = 0; r < p.records.size(); ++r) {
    const auto& rec = p.records[r];
    o << (r ? ",\n  " : "\n  ") << "{\"id\": " << rec.id << ", \"target\": " << json::string(rec.target)
      << ", \"joints\": " << json::vector(rec.joints) << ", \"psd\": [";
    bool first = true;
    for (const auto& [id, reading] : rec.psd) {
      o << (first ? "" : ", ") << "{\"id\": " << json::string(id) << ", \"x\": " << json::number(reading.x_mm)
        << ", \"y\": " << json::number(reading.y_mm) << ", \"reads\": " << reading.reads << "}";
      first = false;
    }
    o << "]}";
  }
  o << "],\n \"starts\": [";
  for (std::size_t k = 0; k < starts.size(); ++k) o << (k ? ",\n  " : "\n  ") << json::matrix4(starts[k]);
  o << "],\n \"options\": {\"free_psd_geometry\": " << (s.free_psd_geometry ? "true" : "false")
    << ", \"free_laser_mount\": " << (s.free_laser_mount ? "true" : "false")
    << ", \"weight_updates\": " << s.weight_updates << ", \"fixed_joints\": " << json::ints(s.fixed_joints)
    << ",\n  \"paper\": {\"bound_rad\": " << json::number(s.paper_bound_rad)
    << ", \"parallel_tolerance_rad\": " << json::number(s.paper_parallel_tolerance_rad)
    << ", \"max_pairs\": " << s.paper_max_pairs << "}}}\n";
  return o.str();
}

/// The estimate of one solve in the peers' shape: offsets, fixture pose, and
/// the 4-dof deviations of each PSD and of the laser (null where not free).
inline std::string solution_json(const solver::CalibrationResult& r, const solver::CalibrationProblem& p) {
  // A deviation is free where the result has its columns (solver::ParameterId).
  auto deviation = [&](solver::ParameterKind kind, int index, const solver::Deviation& d) -> std::string {
    const bool free = std::any_of(r.parameters.begin(), r.parameters.end(), [&](const solver::NamedParameter& q) {
      return q.id.kind == kind && q.id.index == index;
    });
    return free ? json::vector(Eigen::Vector4d(d[0], d[1], d[2], d[3])) : std::string("null");
  };
  std::ostringstream o;
  o << "{\"converged\": " << (r.converged ? "true" : "false") << ", \"offsets\": " << json::vector(r.offsets_rad)
    << ", \"identifiable\": [";
  for (std::size_t i = 0; i < r.identifiable.size(); ++i) o << (i ? ", " : "") << (r.identifiable[i] ? "true" : "false");
  o << "], \"T_base_fixture\": " << json::matrix4(r.T_base_fixture) << ", \"psd_deviation\": [";
  for (std::size_t k = 0; k < p.fixture.psds.size(); ++k)
    o << (k ? ", " : "")
      << deviation(solver::ParameterKind::psd_deviation, static_cast<int>(k),
                   solver::psd_deviation(r, k));
  o << "], \"laser_deviation\": " << deviation(solver::ParameterKind::laser_deviation, 0, r.laser_deviation)
    << ", \"cost\": " << json::number(r.final_cost) << ", \"iterations\": " << r.iterations << "}";
  return o.str();
}

}  // namespace pointcal::peers
