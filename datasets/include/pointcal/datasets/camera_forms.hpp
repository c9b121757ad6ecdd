#pragma once
/// The camera section's optional forms (contract 1.1), beside pointcal's own
/// (`width`, `height`, `fx`, `fy`, `cx`, `cy`, `distortion`), each detected by
/// its keys. data/scenarios/README.md, "Camera files from other tools", has
/// the examples.
///
/// - Intrinsics in ROS camera_info keys, inline: `image_width`,
///   `image_height`, `camera_matrix: {rows: 3, cols: 3, data: [9 values]}`,
///   `distortion_model` (optional: plumb_bob, or rational_polynomial with
///   k4..k6 zero), `distortion_coefficients: {data: [...]}`; OpenCV's
///   `!!opencv-matrix {rows, cols, dt, data}` reads the same. `T_flange_camera`
///   beside them.
/// - `{file: PATH, T_flange_camera: {...}}`: PATH, relative to the file that
///   holds the section, is an OpenCV cv::FileStorage calibration (YAML with
///   `%YAML:1.0`, or XML), a ROS camera_info YAML, or a file with a `camera:`
///   section. The hand-eye comes from this section (identity when absent),
///   never from PATH.
///
/// Pointcal's model is OpenCV's plumb-bob with square pixels' skew: the camera
/// matrix must be [fx 0 cx; 0 fy cy; 0 0 1] with fx, fy > 0; distortion has
/// 4, 5, 8, 12 or 14 coefficients in OpenCV's order, and any beyond k3 must be
/// zero. Pixel coordinates are OpenCV's (and ROS's): (0, 0) at the centre of
/// the top-left pixel, the same as pointcal's, so cx, cy are copied as they are.

#include <filesystem>
#include <optional>

#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/vision/camera_model.hpp"

namespace pointcal::datasets {

/// The camera of a section in one of the forms above; std::nullopt when the
/// section has none of their keys (`file`, `camera_matrix`). Errors name the
/// file and key path (of PATH's file for what is wrong inside it).
std::optional<vision::CameraModel> read_camera_other_form(const YamlNode& section);

/// A whole file given as a camera: its `camera:` section (any form), or else
/// an OpenCV FileStorage calibration or a ROS camera_info YAML at its top
/// level (hand-eye identity). Anything else: FileError naming the file.
vision::CameraModel load_camera_any_form(const std::filesystem::path& path);

}  // namespace pointcal::datasets
