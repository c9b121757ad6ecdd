#include "pointcal/kinematics/target_geometry.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace pointcal::kinematics {

namespace {

const Psd& chain_psd(const Fixture& fixture, const Target& target, std::size_t k) {
  const int index = fixture.psd_index(target.chain[k]);
  if (index < 0)
    throw std::invalid_argument("target '" + target.id + "': chain PSD '" + target.chain[k] +
                                "' is not a PSD of fixture '" + fixture.name + "'");
  return fixture.psds[static_cast<std::size_t>(index)];
}

// The unit vector perpendicular to `u` closest to `reference`; when the
// reference is (nearly) parallel to u, the axis least aligned with u instead.
Eigen::Vector3d perpendicular_toward(const Eigen::Vector3d& u, const Eigen::Vector3d& reference) {
  Eigen::Vector3d p = reference - reference.dot(u) * u;
  if (p.norm() < 1e-6 * std::max(1.0, reference.norm())) {
    Eigen::Index axis = 0;
    u.cwiseAbs().minCoeff(&axis);
    const Eigen::Vector3d e = Eigen::Vector3d::Unit(axis);
    p = e - e.dot(u) * u;
  }
  return p.normalized();
}

// An orthonormal frame whose z is `u` and whose x is `x_hint` made perpendicular.
Eigen::Matrix3d frame_about(const Eigen::Vector3d& u, const Eigen::Vector3d& x_hint) {
  Eigen::Matrix3d R;
  R.col(2) = u;
  R.col(0) = perpendicular_toward(u, x_hint);
  R.col(1) = u.cross(R.col(0));
  return R;
}

}  // namespace

Ray<double> ideal_beam_fixture(const Fixture& fixture, const Target& target,
                               const std::optional<Eigen::Vector3d>& direction_fixture) {
  if (target.chain.empty()) throw std::invalid_argument("target '" + target.id + "': empty chain");
  const Psd& first = chain_psd(fixture, target, 0);
  const Eigen::Vector3d c0 = first.T_fixture_psd.translation();
  const Eigen::Vector3d n0 = first.T_fixture_psd.linear().col(2);
  Eigen::Vector3d u;
  if (target.chain.size() == 1) {
    if (!direction_fixture || !(direction_fixture->norm() > 0) || !direction_fixture->allFinite())
      throw std::invalid_argument("target '" + target.id +
                                  "': a one-PSD chain needs a finite, non-zero beam direction");
    u = direction_fixture->normalized();
  } else {
    const Eigen::Vector3d c1 = chain_psd(fixture, target, 1).T_fixture_psd.translation();
    const double gap_mm = (c1 - c0).norm();
    if (!(gap_mm > 1e-9))
      throw std::invalid_argument("target '" + target.id + "': chain PSDs '" + target.chain[0] + "' and '" +
                                  target.chain[1] + "' have the same centre");
    const Eigen::Vector3d d01 = (c1 - c0) / gap_mm;
    u = reflect<double>(d01, n0);  // reflection is an involution: the incoming beam reflects to d01
  }
  if (!(u.dot(n0) < 0))
    throw std::invalid_argument("target '" + target.id + "': the beam would meet '" + target.chain[0] +
                                "' from behind its active face");
  return Ray<double>{c0, u};
}

namespace {

/// The laser's own frame in the flange: z along the beam, x from flange x
/// (flange y for a beam within ~26 deg of flange x). The choice must not
/// jump under a small change of the mount: the session re-plans each pose
/// with the refined mount, and "the axis least aligned with the beam" flips
/// by 90 deg for a beam near flange z tilted a little more toward x than y.
Eigen::Matrix3d laser_frame_in_flange(const LaserBeam& laser) {
  const Eigen::Vector3d d_flange = laser.direction_flange.normalized();
  const Eigen::Vector3d reference = std::abs(d_flange.x()) > 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  return frame_about(d_flange, reference);
}

}  // namespace

Eigen::Isometry3d flange_pose_on_line(const LaserBeam& laser, const Ray<double>& line_base, double distance_mm,
                                      double roll_rad, const Eigen::Vector3d& roll_reference_base) {
  const Eigen::Vector3d u_base = line_base.direction.normalized();
  const Eigen::Matrix3d R_flange_laser = laser_frame_in_flange(laser);
  const Eigen::Matrix3d R_base_laser0 = frame_about(u_base, roll_reference_base);
  const Eigen::Matrix3d R_base_laser =
      R_base_laser0 * Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Isometry3d T_base_flange = Eigen::Isometry3d::Identity();
  T_base_flange.linear() = R_base_laser * R_flange_laser.transpose();
  const Eigen::Vector3d origin_base = line_base.origin - distance_mm * u_base;
  T_base_flange.translation() = origin_base - T_base_flange.linear() * laser.origin_flange_mm;
  return T_base_flange;
}

double roll_on_line(const LaserBeam& laser, const Ray<double>& line_base, const Eigen::Isometry3d& T_base_flange,
                    const Eigen::Vector3d& roll_reference_base) {
  const Eigen::Vector3d u_base = line_base.direction.normalized();
  const Eigen::Matrix3d R_base_laser0 = frame_about(u_base, roll_reference_base);
  const Eigen::Matrix3d R_base_laser = T_base_flange.linear() * laser_frame_in_flange(laser);
  // Turn the pose's laser axis onto the line (identity when it is on it).
  const Eigen::Quaterniond onto = Eigen::Quaterniond::FromTwoVectors(R_base_laser.col(2), u_base);
  const Eigen::Vector3d x = onto * R_base_laser.col(0);
  const double roll = std::atan2(R_base_laser0.col(1).dot(x), R_base_laser0.col(0).dot(x));
  return roll > -3.141592653589793 ? roll : 3.141592653589793;  // (-pi, pi]: atan2 may give -pi
}

}  // namespace pointcal::kinematics
