#include "pointcal/vision/opencv_calibration_file.hpp"

#include <fstream>

#include <opencv2/core.hpp>

namespace pointcal::vision {
namespace {

// OpenCV's message without its "OpenCV(x.y) file:line: error: (-212:Parsing error)" prefix and newline.
std::string message_of(const cv::Exception& e) {
  std::string text = e.msg;
  const auto code = text.find(") ", text.find("error: ("));
  if (text.find("error: (") != std::string::npos && code != std::string::npos) text = text.substr(code + 2);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  for (char& c : text)
    if (c == '\n') c = ' ';
  return text.empty() ? e.err : text;
}

std::string first_bytes(const std::filesystem::path& path, std::size_t n) {
  std::ifstream in(path, std::ios::binary);
  std::string text(n, '\0');
  in.read(text.data(), static_cast<std::streamsize>(n));
  text.resize(static_cast<std::size_t>(in.gcount()));
  return text;
}

// Reads an integer key; false (and the problem set) when absent or not an integer.
bool read_int(const cv::FileStorage& fs, const char* key, int& value, OpenCvCalibrationFile& out) {
  const cv::FileNode node = fs[key];
  if (node.empty() || node.isNone()) {
    out.problem = "missing required key";
  } else if (!node.isInt()) {
    out.problem = "expected an integer number of pixels";
  } else {
    value = static_cast<int>(node);
    return true;
  }
  out.problem_key = key;
  return false;
}

// Reads a matrix key (!!opencv-matrix / type_id="opencv-matrix") as doubles, row-major.
bool read_matrix(const cv::FileStorage& fs, const char* key, std::vector<double>& values, int& rows, int& cols,
                 OpenCvCalibrationFile& out) {
  const cv::FileNode node = fs[key];
  out.problem_key = key;
  if (node.empty() || node.isNone()) {
    out.problem = "missing required key";
    return false;
  }
  cv::Mat matrix;
  try {
    node >> matrix;
  } catch (const cv::Exception& e) {
    out.problem = "expected an opencv-matrix {rows, cols, dt, data}: " + message_of(e);
    return false;
  }
  if (matrix.empty()) {
    out.problem = "expected an opencv-matrix {rows, cols, dt, data}";
    return false;
  }
  if (matrix.channels() != 1) {
    out.problem = "expected a single-channel matrix";
    return false;
  }
  rows = matrix.rows;
  cols = matrix.cols;
  cv::Mat as_double;
  matrix.convertTo(as_double, CV_64F);
  values.assign(as_double.begin<double>(), as_double.end<double>());
  out.problem_key.clear();
  return true;
}

}  // namespace

bool looks_like_opencv_storage(const std::filesystem::path& path) {
  const std::string head = first_bytes(path, 64);
  const auto start = head.find_first_not_of(" \t\r\n\xef\xbb\xbf");
  if (start == std::string::npos) return false;
  return head.compare(start, 6, "%YAML:") == 0 || head.compare(start, 5, "<?xml") == 0 ||
         head.compare(start, 16, "<opencv_storage>") == 0;
}

OpenCvCalibrationFile read_opencv_calibration_file(const std::filesystem::path& path) {
  OpenCvCalibrationFile out;
  cv::FileStorage fs;
  try {
    if (!fs.open(path.string(), cv::FileStorage::READ)) {
      out.problem = "cannot open as an OpenCV FileStorage document";
      return out;
    }
  } catch (const cv::Exception& e) {
    out.problem = "not a readable OpenCV FileStorage document: " + message_of(e);
    return out;
  }
  if (!read_int(fs, "image_width", out.image_width_px, out) || !read_int(fs, "image_height", out.image_height_px, out))
    return out;
  int rows = 0, cols = 0;
  if (!read_matrix(fs, "camera_matrix", out.camera_matrix, rows, cols, out)) return out;
  if (rows != 3 || cols != 3) {
    out.problem_key = "camera_matrix";
    out.problem = "expected a 3 x 3 matrix, got " + std::to_string(rows) + " x " + std::to_string(cols);
    return out;
  }
  if (!read_matrix(fs, "distortion_coefficients", out.distortion, rows, cols, out)) return out;
  if (rows > 1 && cols > 1) {
    out.problem_key = "distortion_coefficients";
    out.problem = "expected a 1 x N or N x 1 matrix, got " + std::to_string(rows) + " x " + std::to_string(cols);
  }
  return out;
}

}  // namespace pointcal::vision
