#pragma once
/// Rigid-transform helpers templated on the scalar, so the same code runs
/// with double and with ceres::Jet. Frames follow CONTRACT.md §1:
/// `T_a_b` maps coordinates in frame b to frame a (p_a = T_a_b * p_b).

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace pointcal::kinematics {

template <typename T> using Vector3 = Eigen::Matrix<T, 3, 1>;
template <typename T> using Matrix3 = Eigen::Matrix<T, 3, 3>;
template <typename T> using Isometry3 = Eigen::Transform<T, 3, Eigen::Isometry>;

/// Rotation about x by `angle_rad`.
template <typename T> Matrix3<T> rotation_x(const T& angle_rad) {
  using std::cos;
  using std::sin;
  const T c = cos(angle_rad), s = sin(angle_rad);
  Matrix3<T> R;
  R << T(1), T(0), T(0), T(0), c, -s, T(0), s, c;
  return R;
}

/// Rotation about z by `angle_rad`.
template <typename T> Matrix3<T> rotation_z(const T& angle_rad) {
  using std::cos;
  using std::sin;
  const T c = cos(angle_rad), s = sin(angle_rad);
  Matrix3<T> R;
  R << c, -s, T(0), s, c, T(0), T(0), T(0), T(1);
  return R;
}

/// The same transform with its scalar converted to T (double -> Jet).
template <typename T> Isometry3<T> cast_isometry(const Eigen::Isometry3d& T_a_b) {
  Isometry3<T> out = Isometry3<T>::Identity();
  out.linear() = T_a_b.linear().cast<T>();
  out.translation() = T_a_b.translation().cast<T>();
  return out;
}

/// Builds a transform from a translation (mm) and a unit quaternion.
inline Eigen::Isometry3d make_isometry(const Eigen::Vector3d& translation_mm,
                                       const Eigen::Quaterniond& rotation) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotation.toRotationMatrix();
  T.translation() = translation_mm;
  return T;
}

/// The rotation vector (axis * angle, rad) of a rotation matrix; stable near 0 and pi.
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R);

/// Rotation matrix of a rotation vector (axis * angle, rad).
Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& rotation_vector_rad);

/// URDF's roll-pitch-yaw (rad, as (roll, pitch, yaw)): R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d rotation_from_rpy(const Eigen::Vector3d& rpy_rad);

/// (roll, pitch, yaw) of R with rotation_from_rpy(rpy) == R, well conditioned
/// also at pitch = +-pi/2 (yaw is then taken as 0 and roll carries the rest).
Eigen::Vector3d rpy_from_rotation(const Eigen::Matrix3d& R);

}  // namespace pointcal::kinematics
