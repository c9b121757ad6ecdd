#pragma once
/// Pure geometry of an aligned pose, shared by the solver (initial fixture
/// pose, test data) and the servo planner: the ideal beam line of a target
/// and the flange pose that puts the laser on a given line.
///
/// Frames and units as CONTRACT.md §1: mm, rad, T_a_b maps b to a.

#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "pointcal/kinematics/beam_optics.hpp"
#include "pointcal/kinematics/fixture.hpp"
#include "pointcal/kinematics/laser_beam.hpp"

namespace pointcal::kinematics {

/// The ideal beam of `target` in the fixture frame: the line through the
/// centre of chain[0] with the direction (the way the light travels) whose
/// specular reflection off chain[0] points at the centre of chain[1]:
/// u = d01 - 2 (d01 . n0) n0 with d01 the unit vector from centre 0 to centre 1.
/// Only the first two PSDs fix the line; later ones are met exactly only
/// when the fixture was designed so (trace_chain tells).
/// A one-PSD chain leaves the direction free: `direction_fixture` gives it
/// (normalised here) and is required for such a chain, ignored otherwise.
/// Throws std::invalid_argument naming the target when a PSD id is unknown,
/// two chain PSDs coincide, a one-PSD chain has no direction, or the light
/// would meet chain[0] from behind its active face (u . n0 >= 0).
Ray<double> ideal_beam_fixture(const Fixture& fixture, const Target& target,
                               const std::optional<Eigen::Vector3d>& direction_fixture = std::nullopt);

/// The flange pose that puts `laser` on the base-frame line `line_base`
/// (origin: the point the light must reach, usually chain[0]'s centre;
/// direction: unit, the way the light travels) with the laser's origin
/// `distance_mm` before that point and the laser rolled by `roll_rad` about
/// the line. Roll 0 puts the laser's reference axis (flange x made
/// perpendicular to the beam; flange y when the beam is within about 26 deg
/// of flange x, |direction.x| > 0.9; so a small change of the mount turns the
/// flange by about as much, never by a jump) along
/// `roll_reference_base` made perpendicular to the line (when that reference
/// is within 1e-6 of the line, the base axis least aligned with it is used).
/// Closed form; the result reproduces the line exactly.
Eigen::Isometry3d flange_pose_on_line(const LaserBeam& laser, const Ray<double>& line_base, double distance_mm,
                                      double roll_rad,
                                      const Eigen::Vector3d& roll_reference_base = Eigen::Vector3d::UnitX());

/// The roll about `line_base` of a flange pose that puts `laser` on that line:
/// the roll_rad, in (-pi, pi], for which flange_pose_on_line (same laser,
/// line and reference) gives T_base_flange's orientation. For a pose off the
/// line, the roll of its laser axis turned onto the line by the shortest turn.
double roll_on_line(const LaserBeam& laser, const Ray<double>& line_base, const Eigen::Isometry3d& T_base_flange,
                    const Eigen::Vector3d& roll_reference_base = Eigen::Vector3d::UnitX());

}  // namespace pointcal::kinematics
