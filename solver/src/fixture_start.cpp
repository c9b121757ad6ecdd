// The fixture pose start from the chain geometry itself (issue 15, item 5),
// at nominal (zero) offsets, with no estimate in the file.
//
// What a record tells, in the fixture frame and in the base frame:
// - its beam is a line in the base frame (forward kinematics of the nominal
//   arm at the readings) that crosses chain[0] at the point its reading gives
//   in the fixture frame: a point-on-line constraint, t + R h_f on the line;
// - when chain[1] is lit too, the reflected ray runs from that crossing to
//   chain[1]'s crossing, so the incoming direction in the fixture frame is
//   the reflection of it off chain[0] (reflection is its own inverse; the
//   normal is the bisector of the two): a direction pair R u_f = u_b.
// One two-PSD target alone gives one direction: the orientation is left free
// about the beam (and the position along it), since turning the fixture
// about the incoming beam through chain[0] keeps every reading. A second
// target with another direction fixes the orientation (Wahba's problem); two
// targets with parallel beams through different points (the V fixture's A
// and B, both along fixture -z) fix it through the vector between their
// lines; beams of different directions through one PSD locate that PSD
// (least-squares intersection), and located PSDs give point differences.
// Given R, the point-on-line constraints are linear in t.
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <optional>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/solver/calibration.hpp"
#include "prepared_records.hpp"

namespace pointcal::solver {

namespace {

using detail::PreparedRecord;

/// One record's beam, as the start sees it.
struct BeamObservation {
  Eigen::Vector3d origin_base, direction_base;      ///< the beam at nominal offsets (unit direction)
  Eigen::Vector3d hit_fixture;                      ///< its crossing of chain[0], from the reading
  std::optional<Eigen::Vector3d> direction_fixture;  ///< incoming direction, from the reflection to chain[1]
  int first_psd = 0;
};

/// A unit vector known in both frames.
struct VectorPair {
  Eigen::Vector3d fixture, base;
};

Eigen::Vector3d on_psd(const kinematics::Psd& psd, const Eigen::Vector2d& reading_mm) {
  return psd.T_fixture_psd * Eigen::Vector3d(reading_mm.x(), reading_mm.y(), 0.0);
}

/// Records whose chain[0] is lit; the incoming direction where chain[1] is lit too.
std::vector<BeamObservation> observe(const CalibrationProblem& problem, const std::vector<PreparedRecord>& records) {
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(problem.robot.joint_count());
  std::vector<BeamObservation> out;
  for (const PreparedRecord& r : records) {
    if (!r.lit[0]) continue;  // where the beam met chain[0] is unknown
    BeamObservation b;
    detail::beam_line_base(problem.robot, problem.laser, r.joints_q_rad + zero, b.origin_base, b.direction_base);
    const kinematics::Psd& first = problem.fixture.psds[static_cast<std::size_t>(r.chain_psd[0])];
    b.first_psd = r.chain_psd[0];
    b.hit_fixture = on_psd(first, r.readings_mm[0]);
    if (r.chain_psd.size() >= 2 && r.lit[1]) {
      const kinematics::Psd& second = problem.fixture.psds[static_cast<std::size_t>(r.chain_psd[1])];
      const Eigen::Vector3d reflected = on_psd(second, r.readings_mm[1]) - b.hit_fixture;
      const Eigen::Vector3d n = first.T_fixture_psd.linear().col(2);
      // The reflection leaves chain[0]'s face outward; anything else is no reflection.
      if (reflected.norm() > 1e-9 && reflected.normalized().dot(n) > 1e-6)
        b.direction_fixture = kinematics::reflect<double>(reflected.normalized(), n);
    }
    out.push_back(b);
  }
  return out;
}

/// Least-squares meeting point (base frame) of the beams of each first PSD
/// whose beams are not all parallel, with the mean crossing (fixture frame).
std::vector<VectorPair> located_points(const std::vector<BeamObservation>& beams, std::size_t psd_count) {
  struct Accumulator {
    Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
    Eigen::Vector3d b = Eigen::Vector3d::Zero(), hit = Eigen::Vector3d::Zero();
    int count = 0;
  };
  std::vector<Accumulator> acc(psd_count);
  for (const BeamObservation& o : beams) {
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - o.direction_base * o.direction_base.transpose();
    Accumulator& a = acc[static_cast<std::size_t>(o.first_psd)];
    a.A += P;
    a.b += P * o.origin_base;
    a.hit += o.hit_fixture;
    ++a.count;
  }
  std::vector<VectorPair> points;  // (fixture point, base point): not unit here
  for (const Accumulator& a : acc) {
    if (a.count < 2) continue;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(a.A);
    if (eig.eigenvalues()[0] < 1e-4 * a.count) continue;  // its beams (nearly) parallel: no point
    points.push_back({a.hit / a.count, a.A.ldlt().solve(a.b)});
  }
  return points;
}

/// Beams compared in pairs (vector_pairs): beyond this many, about as many
/// so that the comparison stays linear in the records.
constexpr std::size_t kPairedBeams = 64;

/// The beams that can form a pair (those with an incoming direction), all of
/// them up to kPairedBeams; beyond, spread evenly over each first PSD's
/// beams, each its share and at least min(its count, 8), so that every
/// target (the V fixture's A and B, whose parallel beams fix the rotation
/// between them) is among them.
std::vector<BeamObservation> paired_beams(const std::vector<BeamObservation>& all) {
  std::map<int, std::vector<std::size_t>> by_psd;
  for (std::size_t b = 0; b < all.size(); ++b)
    if (all[b].direction_fixture) by_psd[all[b].first_psd].push_back(b);
  std::vector<std::vector<std::size_t>> groups;
  for (auto& [psd, members] : by_psd) groups.push_back(std::move(members));
  std::vector<BeamObservation> out;
  for (std::size_t b : detail::spread_over_groups(groups, kPairedBeams)) out.push_back(all[b]);
  return out;
}

/// Every unit vector known in both frames: incoming directions, the vector
/// between two parallel beams through different points (paired_beams), and
/// the differences of located PSDs.
std::vector<VectorPair> vector_pairs(const std::vector<BeamObservation>& all, const std::vector<VectorPair>& points) {
  std::vector<VectorPair> pairs;
  for (const BeamObservation& o : all)
    if (o.direction_fixture) pairs.push_back({*o.direction_fixture, o.direction_base});
  const std::vector<BeamObservation> beams = paired_beams(all);
  for (std::size_t i = 0; i < beams.size(); ++i)
    for (std::size_t j = i + 1; j < beams.size(); ++j) {
      const BeamObservation &a = beams[i], &b = beams[j];
      if (!a.direction_fixture || !b.direction_fixture) continue;
      if (a.direction_base.cross(b.direction_base).norm() > 1e-3) continue;  // not parallel: directions suffice
      const Eigen::Vector3d u_f = (*a.direction_fixture + *b.direction_fixture).normalized();
      const Eigen::Vector3d u_b = (a.direction_base + b.direction_base).normalized();
      const Eigen::Vector3d d_f = b.hit_fixture - a.hit_fixture, d_b = b.origin_base - a.origin_base;
      const Eigen::Vector3d w_f = d_f - d_f.dot(u_f) * u_f, w_b = d_b - d_b.dot(u_b) * u_b;
      if (w_f.norm() > 1.0 && w_b.norm() > 1.0) pairs.push_back({w_f.normalized(), w_b.normalized()});
    }
  for (std::size_t i = 0; i < points.size(); ++i)
    for (std::size_t j = i + 1; j < points.size(); ++j) {
      const Eigen::Vector3d a = points[j].fixture - points[i].fixture, b = points[j].base - points[i].base;
      if (a.norm() > 1e-6 && b.norm() > 1e-6) pairs.push_back({a.normalized(), b.normalized()});
    }
  return pairs;
}

/// R_base_fixture from the pairs (Wahba by SVD); a ring of 12 about the one
/// direction when all pairs are (nearly) parallel; none without pairs.
std::vector<Eigen::Matrix3d> rotation_candidates(const std::vector<VectorPair>& pairs) {
  if (pairs.empty()) return {};
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (const VectorPair& p : pairs) H += p.base * p.fixture.transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.singularValues()[1] > 1e-3 * svd.singularValues()[0]) {
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() > 0 ? 1 : -1;
    return {svd.matrixU() * D * svd.matrixV().transpose()};
  }
  // One known direction: the rotation about it is free.
  const Eigen::Vector3d a = svd.matrixV().col(0), b = svd.matrixU().col(0);  // H ~ s b a^T
  const Eigen::Matrix3d R0 = Eigen::Quaterniond::FromTwoVectors(a, b).toRotationMatrix();
  std::vector<Eigen::Matrix3d> ring;
  for (int k = 0; k < 12; ++k) ring.push_back(Eigen::AngleAxisd(2 * M_PI * k / 12, b).toRotationMatrix() * R0);
  return ring;
}

/// t minimising sum |(I - u u^T)(t + R h - o)|^2 over the beams. Where every
/// beam is parallel to one direction, t along it is left free by the records:
/// it is set so that the nearest crossing lies 100 mm beyond its laser origin
/// (the light must reach the PSD; any value fits the records as well).
Eigen::Vector3d translation_for(const Eigen::Matrix3d& R, const std::vector<BeamObservation>& beams) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero(), u_mean = Eigen::Vector3d::Zero();
  for (const BeamObservation& o : beams) {
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - o.direction_base * o.direction_base.transpose();
    A += P;
    b += P * (o.origin_base - R * o.hit_fixture);
    u_mean += o.direction_base;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(A);
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  const double floor = 1e-6 * static_cast<double>(beams.size());
  for (int k = 0; k < 3; ++k)
    if (eig.eigenvalues()[k] > floor)
      t += eig.eigenvectors().col(k) * (eig.eigenvectors().col(k).dot(b) / eig.eigenvalues()[k]);
  if (eig.eigenvalues()[0] <= floor) {
    Eigen::Vector3d v = eig.eigenvectors().col(0);
    if (v.dot(u_mean) < 0) v = -v;
    double nearest = std::numeric_limits<double>::infinity();
    for (const BeamObservation& o : beams)
      nearest = std::min(nearest, (R * o.hit_fixture + t - o.origin_base).dot(o.direction_base) / v.dot(o.direction_base));
    t += (100.0 - nearest) * v;
  }
  return t;
}

}  // namespace

std::vector<Eigen::Isometry3d> fixture_pose_candidates(const CalibrationProblem& problem) {
  std::vector<std::string> ignored;
  const std::vector<PreparedRecord> records = detail::prepare_records(problem, ignored);
  const std::vector<BeamObservation> beams = observe(problem, records);
  if (beams.empty()) return {};
  const std::vector<VectorPair> points = located_points(beams, problem.fixture.psds.size());
  std::vector<Eigen::Isometry3d> out;
  for (const Eigen::Matrix3d& R : rotation_candidates(vector_pairs(beams, points))) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R;
    T.translation() = translation_for(R, beams);
    out.push_back(T);
  }
  return out;
}

}  // namespace pointcal::solver
