#pragma once
/// The laser beam as mounted on the flange (CONTRACT.md §3).

#include <optional>

#include <Eigen/Core>

namespace pointcal::kinematics {

/// 1-sigma of a mount about its nominal (a line or a plane).
struct MountTolerance {
  double position_mm = 0.0;
  double angle_rad = 0.0;
};

/// A line fixed in the flange frame: the light leaves `origin_flange_mm`
/// travelling along the unit vector `direction_flange`.
struct LaserBeam {
  Eigen::Vector3d origin_flange_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction_flange = Eigen::Vector3d::UnitZ();
  std::optional<MountTolerance> tolerance;  ///< absent: the mount is taken as exact
  /// The light's wavelength, nm (CONTRACT.md §3 key `colour`: a number of nm
  /// or a named colour). Absent: red, kDefaultLaserWavelengthNm. Only the
  /// vision of colour frames uses it (vision/laser_spot.hpp).
  std::optional<double> wavelength_nm;
};

/// A laser pointer's colour when the laser section names none: red, 650 nm.
inline constexpr double kDefaultLaserWavelengthNm = 650.0;

}  // namespace pointcal::kinematics
