#include "pointcal/kinematics/robot_model.hpp"
#include "pointcal/kinematics/transform.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace pointcal::kinematics {
namespace {

constexpr double kUnitTolerance = 1e-9;  // axis length, orthonormality of an origin's rotation

void validate_general_joint(const JointDh& j, const std::string& where) {
  if (!j.origin_rotation.allFinite() || !j.origin_translation_mm.allFinite() || !j.axis.allFinite()) {
    throw std::invalid_argument(where + "non-finite origin or axis");
  }
  if (std::abs(j.axis.norm() - 1.0) > kUnitTolerance) throw std::invalid_argument(where + "axis is not a unit vector");
  const Eigen::Matrix3d& R = j.origin_rotation;
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > kUnitTolerance || R.determinant() < 0) {
    throw std::invalid_argument(where + "origin rotation is not a rotation matrix");
  }
}

/// A unit vector perpendicular to `z` (unit) along `preferred` as far as it
/// can be, else along `fallback` (which must not be parallel to z when preferred is).
Eigen::Vector3d perpendicular_along(const Eigen::Vector3d& z, const Eigen::Vector3d& preferred,
                                    const Eigen::Vector3d& fallback) {
  Eigen::Vector3d x = preferred - preferred.dot(z) * z;
  if (x.norm() < 1e-6) x = fallback - fallback.dot(z) * z;
  return x.normalized();
}

/// The angle that turns unit vector `from` onto `to` about `axis` (all unit, both perpendicular to axis).
double angle_about(const Eigen::Vector3d& axis, const Eigen::Vector3d& from, const Eigen::Vector3d& to) {
  return std::atan2(from.cross(to).dot(axis), from.dot(to));
}

Eigen::Isometry3d frame_of(const Eigen::Vector3d& x, const Eigen::Vector3d& z, const Eigen::Vector3d& origin) {
  Eigen::Isometry3d F = Eigen::Isometry3d::Identity();
  F.linear().col(0) = x;
  F.linear().col(1) = z.cross(x);
  F.linear().col(2) = z;
  F.translation() = origin;
  return F;
}

/// One DH frame after another: frame k's z along the line (p, u), x along the
/// common normal from the previous frame's z line; fills that link's d, a,
/// alpha and theta_offset. `frame` is the previous frame on entry, the new one on exit.
void next_dh_frame(const Eigen::Vector3d& p, const Eigen::Vector3d& u, Eigen::Isometry3d& frame, JointDh& link) {
  const Eigen::Vector3d z = frame.linear().col(2), x_prev = frame.linear().col(0), o = frame.translation();
  const Eigen::Vector3d normal = z.cross(u);
  Eigen::Vector3d P, Q, x;
  if (normal.norm() > 1e-9) {  // skew or intersecting: the unique common normal
    const Eigen::Vector3d w = o - p;
    const double b = z.dot(u), d = z.dot(w), e = u.dot(w), denominator = 1.0 - b * b;
    P = o + ((b * e - d) / denominator) * z;
    Q = p + ((e - b * d) / denominator) * u;
    x = normal.normalized();
  } else {  // parallel: the normal through the previous origin
    P = o;
    Q = p + u * (P - p).dot(u);
    x = (Q - P).norm() > 1e-9 ? Eigen::Vector3d((Q - P).normalized()) : x_prev;
  }
  link.d_mm = (P - o).dot(z);
  link.a_mm = (Q - P).dot(x);
  link.alpha_rad = angle_about(x, z, u);
  link.theta_offset_rad = angle_about(z, x_prev, x);
  frame = frame_of(x, u, Q);
}

/// Standard DH of a general chain (see to_standard_dh).
RobotModel general_to_standard_dh(const RobotModel& model) {
  RobotModel out = model;
  out.convention = DhConvention::standard;
  const std::size_t n = model.joints.size();
  if (n == 0) return out;
  // The joint axes at q = 0 (theta = theta_offset), in the base frame.
  std::vector<Eigen::Vector3d> points, axes;
  Eigen::Isometry3d T = model.T_base_link0;
  for (const JointDh& j : model.joints) {
    Eigen::Isometry3d link = Eigen::Isometry3d::Identity();
    link.linear() = j.origin_rotation * axis_rotation<double>(j.axis, j.theta_offset_rad);
    link.translation() = j.origin_translation_mm;
    T = T * link;
    points.push_back(T.translation());
    axes.push_back((T.linear() * j.axis).normalized());
  }
  const Eigen::Isometry3d T_base_flange = T * model.T_linkN_flange;
  // Frame 0: z on axis 1, origin its point nearest the base origin, x as near base x as it can be.
  const Eigen::Vector3d z0 = axes[0];
  Eigen::Isometry3d frame = frame_of(perpendicular_along(z0, Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()), z0,
                                     points[0] - z0 * points[0].dot(z0));
  out.T_base_link0 = frame;
  for (std::size_t k = 1; k < n; ++k) next_dh_frame(points[k], axes[k], frame, out.joints[k - 1]);
  // Last frame: z on axis N, origin the flange origin's foot on it, x as near the flange's x as it can be.
  const Eigen::Vector3d z = frame.linear().col(2), f = T_base_flange.translation();
  const Eigen::Vector3d x_last = perpendicular_along(z, T_base_flange.linear().col(0), T_base_flange.linear().col(1));
  const Eigen::Vector3d foot = frame.translation() + z * (f - frame.translation()).dot(z);
  JointDh& last = out.joints[n - 1];
  last.d_mm = (foot - frame.translation()).dot(z);
  last.a_mm = 0.0;
  last.alpha_rad = 0.0;
  last.theta_offset_rad = angle_about(z, frame.linear().col(0), x_last);
  out.T_linkN_flange = frame_of(x_last, z, foot).inverse() * T_base_flange;
  for (JointDh& j : out.joints) {  // the general description no longer applies
    j.origin_rotation.setIdentity();
    j.origin_translation_mm.setZero();
    j.axis = Eigen::Vector3d::UnitZ();
  }
  return out;
}

}  // namespace

bool RobotModel::within_limits(const Eigen::VectorXd& q, double tolerance_rad) const {
  if (q.size() != joint_count()) return false;
  for (int i = 0; i < joint_count(); ++i) {
    if (!std::isfinite(q[i])) return false;
    if (q[i] < joints[i].min_rad - tolerance_rad || q[i] > joints[i].max_rad + tolerance_rad) return false;
  }
  return true;
}

void RobotModel::validate() const {
  if (joints.empty()) throw std::invalid_argument("robot '" + name + "': has no joints");
  for (std::size_t i = 0; i < joints.size(); ++i) {
    const JointDh& j = joints[i];
    const std::string where = "robot '" + name + "': joint " + std::to_string(i + 1) + ": ";
    for (double v : {j.d_mm, j.a_mm, j.alpha_rad, j.theta_offset_rad, j.min_rad, j.max_rad}) {
      if (!std::isfinite(v)) throw std::invalid_argument(where + "non-finite parameter");
    }
    if (j.min_rad > j.max_rad) throw std::invalid_argument(where + "min > max");
    if (convention == DhConvention::general) validate_general_joint(j, where);
  }
  if (!T_base_link0.matrix().allFinite() || !T_linkN_flange.matrix().allFinite()) {
    throw std::invalid_argument("robot '" + name + "': non-finite base or flange transform");
  }
}

RobotModel to_standard_dh(const RobotModel& model) {
  if (model.convention == DhConvention::standard) return model;
  if (model.convention == DhConvention::general) return general_to_standard_dh(model);
  RobotModel out = model;
  out.convention = DhConvention::standard;
  const std::size_t n = model.joints.size();
  if (n == 0) return out;
  // Prefix Rx(alpha_0) Tx(a_0) of the first modified link moves into the base.
  Eigen::Isometry3d prefix = Eigen::Isometry3d::Identity();
  prefix.linear() = Eigen::AngleAxisd(model.joints[0].alpha_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
  prefix.translation() = prefix.linear() * Eigen::Vector3d(model.joints[0].a_mm, 0, 0);
  out.T_base_link0 = model.T_base_link0 * prefix;
  for (std::size_t i = 0; i < n; ++i) {
    out.joints[i].a_mm = (i + 1 < n) ? model.joints[i + 1].a_mm : 0.0;
    out.joints[i].alpha_rad = (i + 1 < n) ? model.joints[i + 1].alpha_rad : 0.0;
  }
  return out;
}

}  // namespace pointcal::kinematics

namespace pointcal::kinematics {

RobotModel to_general_chain(const RobotModel& model) {
  if (model.convention == DhConvention::general) return model;
  const RobotModel dh = to_standard_dh(model);
  RobotModel out = dh;
  out.convention = DhConvention::general;
  // Rz(theta_i) M_i with M_i = Tz(d_i) Tx(a_i) Rx(alpha_i): joint i turns about z after M_{i-1}.
  Eigen::Isometry3d previous_constant = Eigen::Isometry3d::Identity();
  for (JointDh& j : out.joints) {
    j.origin_rotation = previous_constant.linear();
    j.origin_translation_mm = previous_constant.translation();
    j.axis = Eigen::Vector3d::UnitZ();
    Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
    M.translation() = Eigen::Vector3d(j.a_mm, 0.0, j.d_mm);
    M.linear() = Eigen::AngleAxisd(j.alpha_rad, Eigen::Vector3d::UnitX()).toRotationMatrix();
    previous_constant = M;
    j.d_mm = j.a_mm = j.alpha_rad = 0.0;
  }
  out.T_linkN_flange = previous_constant * dh.T_linkN_flange;
  return out;
}

ZAxisChain z_axis_chain(const RobotModel& model, const Eigen::VectorXd& offsets_rad) {
  if (offsets_rad.size() != model.joint_count() || !offsets_rad.allFinite())
    throw std::invalid_argument("robot '" + model.name + "': expected " + std::to_string(model.joint_count()) +
                                " finite joint offsets, got " + std::to_string(offsets_rad.size()));
  const RobotModel dh = to_standard_dh(model);
  ZAxisChain out;
  Eigen::Isometry3d before = dh.T_base_link0;  // what precedes joint i's Tz(d_i)
  for (std::size_t i = 0; i < dh.joints.size(); ++i) {
    const JointDh& j = dh.joints[i];
    Eigen::Isometry3d along = Eigen::Isometry3d::Identity();
    along.translation() = Eigen::Vector3d(0.0, 0.0, j.d_mm);
    along.linear() = rotation_z(j.theta_offset_rad + offsets_rad[static_cast<Eigen::Index>(i)]);
    out.joint_origins.push_back(before * along);
    before = Eigen::Isometry3d::Identity();
    before.translation() = Eigen::Vector3d(j.a_mm, 0.0, 0.0);
    before.linear() = rotation_x(j.alpha_rad);
  }
  out.T_last_flange = before * dh.T_linkN_flange;
  return out;
}

RobotModel with_origin_corrections(const RobotModel& model, const std::vector<Eigen::Isometry3d>& corrections) {
  if (static_cast<int>(corrections.size()) != model.joint_count())
    throw std::invalid_argument("robot '" + model.name + "': expected " + std::to_string(model.joint_count()) +
                                " origin corrections, got " + std::to_string(corrections.size()));
  RobotModel out = to_general_chain(model);
  for (std::size_t i = 0; i < out.joints.size(); ++i) {
    JointDh& j = out.joints[i];
    j.origin_translation_mm += j.origin_rotation * corrections[i].translation();
    j.origin_rotation = j.origin_rotation * corrections[i].linear();
  }
  return out;
}

std::pair<Eigen::Vector3d, Eigen::Vector3d> axis_perpendiculars(const Eigen::Vector3d& axis) {
  const Eigen::Vector3d a = axis.normalized();
  Eigen::Index least = 0;
  a.cwiseAbs().minCoeff(&least);
  Eigen::Vector3d e = Eigen::Vector3d::Unit(least);
  if (std::abs(a.z()) > 1.0 - 1e-12) e = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d u = (e - e.dot(a) * a).normalized();
  return {u, a.cross(u)};
}

}  // namespace pointcal::kinematics
