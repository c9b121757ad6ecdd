#pragma once
/// A robot model read from a URDF (CONTRACT.md §2b): the serial chain from
/// `base_link` to `tip_link` as a general chain (kinematics::DhConvention::general).
///
/// - The joints are the `revolute` and `continuous` joints on that chain, base
///   to tip; joint i turns about its `<axis>` (normalised) after its `<origin>`,
///   and the reading enters as theta_i = q_i + delta_i (theta_offset 0: the
///   URDF's zero is the model's zero).
/// - `fixed` joints are folded in: those before the first moving joint into
///   T_base_link0, those between two moving joints into the next one's origin,
///   those after the last into T_linkN_flange.
/// - Limits: a revolute joint's `<limit lower upper>` (rad); a continuous
///   joint reads in [-pi, pi] (give it as revolute with limits when the
///   controller counts more turns).
/// - Lengths: URDF metres are read as millimetres.
///
/// Every error is a FileError naming the URDF file and the link or joint.

#include <filesystem>
#include <string>

#include "pointcal/kinematics/robot_model.hpp"

namespace pointcal::datasets {

/// Reads the chain `base_link` -> `tip_link` of the URDF `urdf_file`. An
/// empty `base_link` means the URDF's root link; an empty `name` the URDF's
/// robot name. Throws FileError when the file is missing, is a .xacro file or
/// still holds xacro macros (run xacro first), does not parse, lacks either
/// link, when tip_link is not below base_link, when the chain holds a joint
/// that is neither revolute, continuous nor fixed (prismatic, floating,
/// planar), has no moving joint, or a revolute joint has no usable limits.
kinematics::RobotModel read_urdf_robot(const std::filesystem::path& urdf_file, const std::string& base_link,
                                       const std::string& tip_link, const std::string& name = {});

/// The same from URDF text; `file` names it in errors and becomes the
/// model's UrdfSource::file.
kinematics::RobotModel read_urdf_robot_text(const std::string& urdf_text, const std::string& file,
                                            const std::string& base_link, const std::string& tip_link,
                                            const std::string& name = {});

}  // namespace pointcal::datasets
