#pragma once
/// Ray geometry of the beam, templated on the scalar so that the solver's
/// residuals auto-diff through it: crossing of a PSD plane and specular
/// reflection (CONTRACT.md §4).

#include <optional>
#include <span>

#include "pointcal/kinematics/transform.hpp"

namespace pointcal::kinematics {

/// A ray: a point and a unit direction, in one frame.
template <typename T> struct Ray {
  Vector3<T> origin;
  Vector3<T> direction;
};

/// Where `ray` (in frame f) crosses the plane z = 0 of the frame p with
/// transform T_f_p, as (x, y) in frame p, and the crossing point in frame f.
/// Returns false when the ray is parallel to the plane or the plane lies
/// behind the ray's origin (t <= 0). `t_out` is the distance travelled.
template <typename T>
bool cross_plane(const Ray<T>& ray, const Isometry3<T>& T_f_p, Vector3<T>& crossing_f, T& x_p, T& y_p,
                 T* t_out = nullptr) {
  const Vector3<T> n = T_f_p.linear().col(2);
  const Vector3<T> o = T_f_p.translation();
  const T denom = n.dot(ray.direction);
  using std::abs;
  if (abs(denom) < T(1e-12)) return false;
  const T t = n.dot(o - ray.origin) / denom;
  if (!(t > T(0))) return false;
  crossing_f = ray.origin + t * ray.direction;
  const Vector3<T> local = T_f_p.linear().transpose() * (crossing_f - o);
  x_p = local.x();
  y_p = local.y();
  if (t_out) *t_out = t;
  return true;
}

/// Specular reflection of a direction u off a plane with unit normal n: r = u - 2 (u.n) n.
template <typename T> Vector3<T> reflect(const Vector3<T>& u, const Vector3<T>& n) {
  return u - T(2) * u.dot(n) * n;
}

}  // namespace pointcal::kinematics

namespace pointcal::kinematics {

/// Where a beam meets the PSDs of a target's chain (CONTRACT.md §4): the
/// beam crosses chain[0]'s plane, reflects specularly there, crosses
/// chain[1]'s plane, and so on. `T_f_psd[k]` is the k-th PSD of the chain in
/// the beam's frame f. Fills `readings[k]` = (x, y) of the crossing in PSD k's
/// frame and `points_f[k]` the crossing point; returns how many planes were
/// crossed in order (fewer than the chain's length when the light runs
/// parallel to a plane or away from it). The active-area test is the
/// caller's: the solver wants the crossing wherever it is, a simulated PSD
/// only reports it on its active area.
template <typename T>
int trace_chain(Ray<T> ray, std::span<const Isometry3<T>> T_f_psd, std::span<Eigen::Matrix<T, 2, 1>> readings,
                std::span<Vector3<T>> points_f) {
  const std::size_t n = T_f_psd.size();
  for (std::size_t k = 0; k < n; ++k) {
    T x, y;
    Vector3<T> crossing;
    if (!cross_plane(ray, T_f_psd[k], crossing, x, y)) return static_cast<int>(k);
    readings[k] = Eigen::Matrix<T, 2, 1>(x, y);
    points_f[k] = crossing;
    ray.origin = crossing;
    ray.direction = reflect<T>(ray.direction, T_f_psd[k].linear().col(2));
  }
  return static_cast<int>(n);
}

}  // namespace pointcal::kinematics
