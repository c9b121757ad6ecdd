#pragma once
/// What each estimated parameter of the PSD calibration is: its kind, the
/// joint, PSD or axis it belongs to, and its label, spelled here once for the
/// solve (calibration.cpp), the observability prediction, cross-validation
/// and the verdict's diagnosis. Code that needs to know what a column is asks
/// its ParameterId, never its label.
///
/// Units mm and rad; joints and PSDs 0-based here, 1-based in labels.

#include <array>
#include <string>

#include "pointcal/kinematics/fixture.hpp"

namespace pointcal::solver {

enum class ParameterKind {
  unknown,                ///< not set: a NamedParameter built without its id (parameter_label throws)
  joint_offset,           ///< delta_<joint + 1> (rad)
  fixture_rotation,       ///< T_base_fixture.rot_<x|y|z>_rad: the tangent of Ceres' quaternion manifold, base frame
  fixture_translation,    ///< T_base_fixture.<x|y|z>_mm
  fixture_2_rotation,     ///< T_base_fixture_2.rot_<x|y|z>_rad (SolverOptions::second_fixture_records)
  fixture_2_translation,  ///< T_base_fixture_2.<x|y|z>_mm
  psd_deviation,          ///< <psd id>.<centre_x_mm|centre_y_mm|tilt_x_rad|tilt_y_rad> (deviated_psd, chain_residual.hpp)
  laser_deviation,        ///< laser.<origin_e1_mm|origin_e2_mm|tilt_e1_rad|tilt_e2_rad>: origin along, direction
                          ///< turned about e1, e2 (deviated_laser, chain_residual.hpp)
  origin_error,           ///< origin_<joint + 1>.<x|y|z|tilt_u|tilt_v> (link_errors.hpp, `--model full`)
};

struct ParameterId {
  ParameterKind kind = ParameterKind::unknown;
  int index = 0;      ///< the joint (offsets, origin errors) or the fixture PSD (PSD deviations); else 0
  int component = 0;  ///< the axis x, y, z (fixture poses), 0..3 (deviations), 0..4 (origin errors); offsets 0
  friend bool operator==(const ParameterId& a, const ParameterId& b) {
    return a.kind == b.kind && a.index == b.index && a.component == b.component;
  }
};

/// A 4-dof deviation of the laser mount or of a PSD from its drawing: two
/// lengths (mm) then two tilts (rad), in the order of the labels above.
using Deviation = std::array<double, 4>;

/// The parameter's label: "delta_3", "T_base_fixture.rot_x_rad",
/// "PSD1.tilt_y_rad", "laser.origin_e2_mm", "origin_2.tilt_u"; `fixture`
/// gives the PSDs' ids. Throws std::out_of_range for an unknown kind, or a
/// PSD or component the kind does not have.
std::string parameter_label(const ParameterId& id, const kinematics::Fixture& fixture);

/// "delta_<joint + 1>": the label of a joint's offset (here and in the contact solver's results).
std::string offset_label(int joint);

/// Whether the parameter is a length (mm); otherwise an angle (rad).
bool is_length(const ParameterId& id);

}  // namespace pointcal::solver
