#pragma once
/// The position-sensing fixture as drawn (CONTRACT.md §4): PSDs, AprilTags,
/// and the targets that say what "aligned" means.

#include <array>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/laser_beam.hpp"

namespace pointcal::kinematics {

/// One PSD. Its frame: origin at the centre of the active area, z along the
/// outward normal of the active face, x and y its measurement axes.
struct Psd {
  std::string id;
  Eigen::Isometry3d T_fixture_psd = Eigen::Isometry3d::Identity();
  Eigen::Vector2d active_size_mm = Eigen::Vector2d(10.0, 10.0);  ///< centred on the origin
  double reflectance = 0.0;                      ///< specular fraction; 0 reflects nothing
  std::optional<MountTolerance> tolerance;       ///< absent: the drawing is exact

  /// True when a crossing point (x, y in the PSD frame, mm) lies on the active area.
  bool on_active_area(double x_mm, double y_mm) const {
    return std::abs(x_mm) <= 0.5 * active_size_mm.x() && std::abs(y_mm) <= 0.5 * active_size_mm.y();
  }
};

/// One printed AprilTag. Tag frame: origin at the centre of the black square,
/// x toward the right edge, y toward the top edge as printed upright, z out of the face.
struct FixtureTag {
  int id = 0;
  std::string family = "tag36h11";
  double size_mm = 0.0;  ///< side of the black square
  Eigen::Isometry3d T_fixture_tag = Eigen::Isometry3d::Identity();

  /// The four corners in the fixture frame, in the contract's order:
  /// bottom-left, bottom-right, top-right, top-left of the tag as printed.
  std::array<Eigen::Vector3d, 4> corners_fixture_mm() const {
    const double h = 0.5 * size_mm;
    return {T_fixture_tag * Eigen::Vector3d(-h, -h, 0), T_fixture_tag * Eigen::Vector3d(h, -h, 0),
            T_fixture_tag * Eigen::Vector3d(h, h, 0), T_fixture_tag * Eigen::Vector3d(-h, h, 0)};
  }
};

/// What "aligned" means: the beam centred on chain[0], its reflection off
/// chain[0] centred on chain[1], and so on.
struct Target {
  std::string id;
  std::vector<std::string> chain;  ///< PSD ids, in the order the light meets them
};

struct Fixture {
  std::string name;
  std::vector<Psd> psds;
  std::vector<FixtureTag> tags;
  std::vector<Target> targets;

  /// Index of the PSD with this id, or -1.
  int psd_index(const std::string& id) const {
    for (std::size_t i = 0; i < psds.size(); ++i)
      if (psds[i].id == id) return static_cast<int>(i);
    return -1;
  }
  /// Index of the target with this id, or -1.
  int target_index(const std::string& id) const {
    for (std::size_t i = 0; i < targets.size(); ++i)
      if (targets[i].id == id) return static_cast<int>(i);
    return -1;
  }
};

}  // namespace pointcal::kinematics
