#include "pointcal/sim/optics.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace pointcal::sim {

std::vector<BeamHit> trace_beam(const kinematics::Ray<double>& ray_fixture, const kinematics::Fixture& fixture,
                                const Eigen::Vector4d& plate_bounds_mm, const OpticsOptions& options) {
  if (!ray_fixture.origin.allFinite() || !ray_fixture.direction.allFinite() ||
      std::abs(ray_fixture.direction.norm() - 1.0) > 1e-9)
    throw std::invalid_argument("trace_beam: the ray needs a finite origin and a unit direction");
  std::vector<BeamHit> hits;
  kinematics::Ray<double> ray = ray_fixture;
  double power = 1.0;
  int last_psd = -1;  // the surface just left, which the reflected ray must not meet again
  for (int bounce = 0; bounce <= options.max_bounces; ++bounce) {
    BeamHit best;
    double best_t = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < fixture.psds.size(); ++i) {
      if (static_cast<int>(i) == last_psd) continue;
      const kinematics::Psd& psd = fixture.psds[i];
      Eigen::Vector3d point;
      double x, y, t;
      if (!kinematics::cross_plane(ray, psd.T_fixture_psd, point, x, y, &t) || t >= best_t) continue;
      const double mx = 0.5 * psd.active_size_mm.x() + options.psd_housing_margin_mm;
      const double my = 0.5 * psd.active_size_mm.y() + options.psd_housing_margin_mm;
      if (std::abs(x) > mx || std::abs(y) > my) continue;
      const double cos_n = ray.direction.dot(psd.T_fixture_psd.linear().col(2));
      best_t = t;
      best.psd_index = static_cast<int>(i);
      best.point_fixture_mm = point;
      best.x_mm = x;
      best.y_mm = y;
      best.cos_incidence = std::abs(cos_n);
      // Light arrives against z on the active face; from behind it meets the package.
      best.surface = cos_n >= 0 ? BeamHit::Surface::psd_back
                     : psd.on_active_area(x, y) ? BeamHit::Surface::psd_active
                                                : BeamHit::Surface::psd_housing;
    }
    {
      Eigen::Vector3d point;
      double x, y, t;
      if (kinematics::cross_plane(ray, Eigen::Isometry3d::Identity(), point, x, y, &t) && t < best_t &&
          x >= plate_bounds_mm[0] && x <= plate_bounds_mm[1] && y >= plate_bounds_mm[2] && y <= plate_bounds_mm[3]) {
        best_t = t;
        best = BeamHit{};
        best.surface = BeamHit::Surface::plate;
        best.point_fixture_mm = point;
        best.x_mm = x;
        best.y_mm = y;
        best.cos_incidence = std::abs(ray.direction.z());
      }
    }
    if (!std::isfinite(best_t)) break;  // the light leaves the fixture
    best.power = power;
    hits.push_back(best);
    if (best.surface != BeamHit::Surface::psd_active) break;
    const kinematics::Psd& psd = fixture.psds[best.psd_index];
    if (!(psd.reflectance > 0)) break;
    ray.origin = best.point_fixture_mm;
    ray.direction = kinematics::reflect<double>(ray.direction, psd.T_fixture_psd.linear().col(2)).normalized();
    power *= psd.reflectance;
    last_psd = best.psd_index;
  }
  return hits;
}

}  // namespace pointcal::sim
