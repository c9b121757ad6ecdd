#include "pointcal/datasets/camera_forms.hpp"

#include <array>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/yaml_scalars.hpp"
#include "pointcal/vision/opencv_calibration_file.hpp"

namespace pointcal::datasets {
namespace {

constexpr int kMaxFileDepth = 8;  // camera: {file: ...} naming files that name files

/// Intrinsics as another tool stores them, before they are checked against pointcal's model.
struct StoredIntrinsics {
  int width_px = 0;
  int height_px = 0;
  std::vector<double> camera_matrix;  // row-major 3 x 3
  std::vector<double> distortion;     // OpenCV's order
  std::optional<std::string> distortion_model;  // ROS's name, when given
};

/// Throws a FileError for `key` (a key of the form: image_width, camera_matrix, ...).
using Fail = std::function<void(const std::string& key, const std::string& message)>;

std::string number(double v) { return yaml_double(v); }

void check_camera_matrix(const std::vector<double>& K, const Fail& fail) {
  for (double v : K)
    if (!std::isfinite(v)) fail("camera_matrix", "expected finite numbers");
  // [fx s cx; 0 fy cy; 0 0 1]: pointcal's model (OpenCV's) has no skew.
  const struct {
    int index;
    double value;
    const char* what;
  } fixed[] = {{1, 0.0, "[0][1] (skew)"}, {3, 0.0, "[1][0]"}, {6, 0.0, "[2][0]"}, {7, 0.0, "[2][1]"}, {8, 1.0, "[2][2]"}};
  for (const auto& f : fixed) {
    if (K[static_cast<std::size_t>(f.index)] != f.value)
      fail("camera_matrix", std::string("expected [fx, 0, cx, 0, fy, cy, 0, 0, 1]: element ") + f.what + " is " +
                                number(K[static_cast<std::size_t>(f.index)]) + ", not " + number(f.value));
  }
  if (!(K[0] > 0.0) || !(K[4] > 0.0)) fail("camera_matrix", "expected fx (element [0][0]) and fy ([1][1]) > 0");
}

std::array<double, 5> plumb_bob(const StoredIntrinsics& in, const Fail& fail) {
  const std::vector<double>& d = in.distortion;
  if (in.distortion_model) {
    const std::string& model = *in.distortion_model;
    if (model != "plumb_bob" && model != "rational_polynomial")
      fail("distortion_model", "expected plumb_bob (or rational_polynomial with k4 = k5 = k6 = 0), got '" + model + "'");
  }
  const std::size_t n = d.size();
  if (n != 0 && n != 4 && n != 5 && n != 8 && n != 12 && n != 14)
    fail("distortion_coefficients", "expected 4, 5, 8, 12 or 14 coefficients (OpenCV's order), got " + std::to_string(n));
  std::array<double, 5> out{};
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(d[i])) fail("distortion_coefficients", "expected finite numbers");
    if (i < 5) {
      out[i] = d[i];
    } else if (d[i] != 0.0) {
      fail("distortion_coefficients", "coefficient " + std::to_string(i) + " (beyond k1, k2, p1, p2, k3) is " +
                                          number(d[i]) + ": pointcal's model is plumb-bob, the rest must be 0");
    }
  }
  return out;
}

vision::CameraModel camera_of(const StoredIntrinsics& in, const Fail& fail) {
  if (in.width_px <= 0) fail("image_width", "expected a positive number of pixels, got " + std::to_string(in.width_px));
  if (in.height_px <= 0) fail("image_height", "expected a positive number of pixels, got " + std::to_string(in.height_px));
  if (in.camera_matrix.size() != 9) fail("camera_matrix", "expected 9 values (3 x 3)");
  check_camera_matrix(in.camera_matrix, fail);
  vision::CameraModel camera;
  camera.width_px = in.width_px;
  camera.height_px = in.height_px;
  camera.fx_px = in.camera_matrix[0];
  camera.cx_px = in.camera_matrix[2];
  camera.fy_px = in.camera_matrix[4];
  camera.cy_px = in.camera_matrix[5];
  camera.distortion = plumb_bob(in, fail);
  return camera;
}

// {rows, cols, data} (ROS, or OpenCV's !!opencv-matrix read as YAML / JSON), or a bare list.
std::vector<double> matrix_values(const YamlNode& node, std::optional<int> rows, std::optional<int> cols) {
  const YamlNode data = node.is_map() ? node["data"] : node;
  const Eigen::VectorXd values = data.as_doubles();
  if (node.is_map()) {
    for (auto [key, expected] : {std::pair{"rows", rows}, std::pair{"cols", cols}}) {
      const auto given = node.optional(key);
      if (given && expected && given->as_int() != *expected)
        given->fail("expected " + std::to_string(*expected) + ", got " + std::to_string(given->as_int()));
    }
    const auto r = node.optional("rows"), c = node.optional("cols");
    if (r && c && static_cast<std::size_t>(r->as_int()) * static_cast<std::size_t>(c->as_int()) != data.size())
      data.fail("expected rows x cols = " + std::to_string(r->as_int() * c->as_int()) + " values, got " +
                std::to_string(data.size()));
  }
  if (rows && cols && data.size() != static_cast<std::size_t>(*rows * *cols))
    data.fail("expected " + std::to_string(*rows * *cols) + " values, got " + std::to_string(data.size()));
  return {values.data(), values.data() + values.size()};
}

vision::CameraModel read_inline_intrinsics(const YamlNode& section) {
  StoredIntrinsics in;
  in.width_px = section["image_width"].as_int();
  in.height_px = section["image_height"].as_int();
  in.camera_matrix = matrix_values(section["camera_matrix"], 3, 3);
  if (auto d = section.optional("distortion_coefficients")) in.distortion = matrix_values(*d, std::nullopt, std::nullopt);
  if (auto m = section.optional("distortion_model")) in.distortion_model = m->as_string();
  const Fail fail = [&section](const std::string& key, const std::string& message) {
    if (section.has(key)) section[key].fail(message);
    throw FileError(section.file(), section.path().empty() ? key : section.path() + "." + key, message);
  };
  vision::CameraModel camera = camera_of(in, fail);
  if (auto T = section.optional("T_flange_camera")) camera.T_flange_camera = read_transform(*T);
  return camera;
}

vision::CameraModel read_opencv_storage(const std::filesystem::path& path) {
  const std::string file = path.string();
  const vision::OpenCvCalibrationFile stored = vision::read_opencv_calibration_file(path);
  if (!stored.problem.empty()) throw FileError(file, stored.problem_key, stored.problem);
  StoredIntrinsics in;
  in.width_px = stored.image_width_px;
  in.height_px = stored.image_height_px;
  in.camera_matrix = stored.camera_matrix;
  in.distortion = stored.distortion;
  return camera_of(in, [&file](const std::string& key, const std::string& message) {
    throw FileError(file, key, message);
  });
}

struct DepthGuard {
  explicit DepthGuard(const YamlNode& node) {
    if (++depth > kMaxFileDepth) {
      depth = 0;
      node.fail("camera files name each other more than " + std::to_string(kMaxFileDepth) + " deep (a file naming itself?)");
    }
  }
  ~DepthGuard() { depth = depth > 0 ? depth - 1 : 0; }
  DepthGuard(const DepthGuard&) = delete;
  DepthGuard& operator=(const DepthGuard&) = delete;
  static thread_local int depth;
};
thread_local int DepthGuard::depth = 0;

vision::CameraModel read_camera_file_reference(const YamlNode& section, const YamlNode& file_node) {
  for (const char* key : {"fx", "camera_matrix"})
    if (section.has(key)) section[key].fail("give either `file` or the intrinsics in this section, not both");
  const std::filesystem::path given(file_node.as_string());
  const std::filesystem::path path =
      given.is_absolute() ? given : std::filesystem::path(section.file()).parent_path() / given;
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error))
    file_node.fail("expected a camera file, but '" + path.string() + "' " +
                   (std::filesystem::exists(path, error) ? "is not a regular file" : "does not exist"));
  DepthGuard guard(file_node);
  vision::CameraModel camera;
  try {
    camera = load_camera_any_form(path);
  } catch (const FileError& e) {
    // Name the file and key that asked for it too.
    throw FileError(file_node.file(), file_node.path(), e.what());
  }
  if (auto T = section.optional("T_flange_camera")) camera.T_flange_camera = read_transform(*T);
  return camera;
}

}  // namespace

std::optional<vision::CameraModel> read_camera_other_form(const YamlNode& section) {
  if (!section.is_map()) return std::nullopt;
  if (auto file = section.optional("file")) return read_camera_file_reference(section, *file);
  if (section.has("camera_matrix") && !section.has("fx")) return read_inline_intrinsics(section);
  return std::nullopt;
}

vision::CameraModel load_camera_any_form(const std::filesystem::path& path) {
  std::error_code error;
  if (std::filesystem::is_regular_file(path, error) && vision::looks_like_opencv_storage(path))
    return read_opencv_storage(path);
  const YamlNode root = YamlNode::load_file(path);
  if (root.is_map() && root.has("camera")) return read_camera(root["camera"]);
  if (root.is_map() && root.has("camera_matrix")) return read_inline_intrinsics(root);
  throw FileError(path.string(), "camera",
                  "missing required key (or, instead, an OpenCV FileStorage calibration or ROS camera_info: "
                  "image_width, image_height, camera_matrix, distortion_coefficients)");
}

}  // namespace pointcal::datasets
