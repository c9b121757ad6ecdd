#pragma once
/// Reading a camera calibration that OpenCV wrote with cv::FileStorage (its
/// calibration sample, cv::calibrateCamera users): YAML starting `%YAML:1.0`
/// with `!!opencv-matrix` values, or XML (`<opencv_storage>`). The keys read
/// are `image_width`, `image_height` (integers, px), `camera_matrix` (3 x 3)
/// and `distortion_coefficients` (1 x N or N x 1, OpenCV's order k1, k2, p1,
/// p2[, k3[, k4, k5, k6[, s1..s4[, tx, ty]]]]); anything else is ignored.
/// This only reads what the file holds; whether it fits pointcal's camera
/// model is for the caller (datasets' camera forms) to say.

#include <filesystem>
#include <string>
#include <vector>

namespace pointcal::vision {

struct OpenCvCalibrationFile {
  int image_width_px = 0;
  int image_height_px = 0;
  std::vector<double> camera_matrix;  ///< 9 values, row-major
  std::vector<double> distortion;     ///< as stored (empty: none stored)
  /// Why the file could not be read (empty on success), and the key it concerns
  /// (empty when it is the file as a whole, e.g. not a FileStorage document).
  std::string problem;
  std::string problem_key;
};

/// True when the file's first bytes are those of an OpenCV FileStorage
/// document that a YAML 1.2 reader cannot read itself: `%YAML:1.0` or XML.
bool looks_like_opencv_storage(const std::filesystem::path& path);

/// Reads the four keys above; never throws for a bad file (see `problem`).
OpenCvCalibrationFile read_opencv_calibration_file(const std::filesystem::path& path);

}  // namespace pointcal::vision
