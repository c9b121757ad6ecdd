#pragma once
/// The light path through the fixture: the beam meets PSD active areas
/// (reflecting specularly off reflective ones, CONTRACT.md §4), PSD housings
/// or the plate, whichever comes first, until it is absorbed or leaves.
/// Built on kinematics/beam_optics.hpp (cross_plane, reflect). Fixture frame, mm.

#include <vector>

#include <Eigen/Core>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/fixture.hpp"

namespace pointcal::sim {

struct OpticsOptions {
  double psd_housing_margin_mm = 3.0;  ///< opaque border around each active area (absorbs, reflects nothing)
  int max_bounces = 8;                 ///< reflections followed before the trace stops
};

/// One place where light meets a surface.
struct BeamHit {
  enum class Surface { psd_active, psd_housing, psd_back, plate };
  Surface surface = Surface::plate;
  int psd_index = -1;                      ///< into fixture.psds; -1 for the plate
  Eigen::Vector3d point_fixture_mm = Eigen::Vector3d::Zero();
  double x_mm = 0.0, y_mm = 0.0;           ///< in the PSD's frame (psd surfaces only)
  double power = 1.0;                      ///< arriving power, 1 = the laser's
  double cos_incidence = 1.0;              ///< |direction . normal|
};

/// The hits in the order the light meets them. The trace ends at the first
/// surface that does not reflect (housing, back of a PSD, plate, a PSD with
/// reflectance 0) or when the light leaves the fixture.
std::vector<BeamHit> trace_beam(const kinematics::Ray<double>& ray_fixture, const kinematics::Fixture& fixture,
                                const Eigen::Vector4d& plate_bounds_mm, const OpticsOptions& options = {});

}  // namespace pointcal::sim
