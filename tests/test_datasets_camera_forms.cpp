// Camera files of other tools (camera_forms.hpp): the same intrinsics in
// pointcal's own form, in an OpenCV FileStorage file (YAML and XML, written
// here by cv::FileStorage itself), in a ROS camera_info YAML (the layout of
// ROS camera_calibration / camera_info_manager) and inline in ROS keys give
// the identical camera model; a malformed file gives one error naming the
// file and the key.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include <opencv2/core.hpp>

#include "command_runner.hpp"
#include "pointcal/datasets/camera_forms.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/yaml_scalars.hpp"

namespace fs = std::filesystem;
using namespace pointcal;

namespace {

const fs::path kSource = POINTCAL_SOURCE_DIR;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(testing::TempDir()) / ("pointcal_camera_forms_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

void write_text(const fs::path& file, const std::string& text) { std::ofstream(file, std::ios::binary) << text; }

// Intrinsics of a real-looking calibration: no value is round in binary.
struct Intrinsics {
  int width = 1280, height = 1024;
  double fx = 1103.2571828459045, fy = 1101.9301, cx = 641.37702, cy = 509.88121;
  double d[5] = {-0.081234, 0.0533, 0.00021, -0.00031, 0.0117};
};

std::string pointcal_form(const Intrinsics& in) {
  std::ostringstream s;
  s << "camera:\n  width: " << in.width << "\n  height: " << in.height << "\n  fx: " << datasets::yaml_double(in.fx)
    << "\n  fy: " << datasets::yaml_double(in.fy) << "\n  cx: " << datasets::yaml_double(in.cx)
    << "\n  cy: " << datasets::yaml_double(in.cy) << "\n  distortion: [";
  for (int i = 0; i < 5; ++i) s << (i ? ", " : "") << datasets::yaml_double(in.d[i]);
  s << "]\n";
  return s.str();
}

// As ROS's camera_calibration writes ost.yaml (camera_info_manager's format).
std::string ros_camera_info(const Intrinsics& in, const std::string& model = "plumb_bob", const std::string& skew = "0.0") {
  auto n = [](double v) { return datasets::yaml_double(v); };
  std::ostringstream s;
  s << "image_width: " << in.width << "\nimage_height: " << in.height << "\ncamera_name: wrist\n"
    << "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [" << n(in.fx) << ", " << skew << ", " << n(in.cx) << ", 0.0, "
    << n(in.fy) << ", " << n(in.cy) << ", 0.0, 0.0, 1.0]\n"
    << "distortion_model: " << model << "\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [";
  for (int i = 0; i < 5; ++i) s << (i ? ", " : "") << n(in.d[i]);
  s << "]\nrectification_matrix:\n  rows: 3\n  cols: 3\n  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]\n"
    << "projection_matrix:\n  rows: 3\n  cols: 4\n  data: [" << n(in.fx) << ", 0.0, " << n(in.cx) << ", 0.0, 0.0, "
    << n(in.fy) << ", " << n(in.cy) << ", 0.0, 0.0, 0.0, 1.0, 0.0]\n";
  return s.str();
}

// As OpenCV's calibration sample writes it: cv::FileStorage, .yaml or .xml by the file name.
void write_opencv(const fs::path& file, const Intrinsics& in, cv::Mat K = {}, cv::Mat D = {}, bool with_distortion = true) {
  if (K.empty()) K = (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
  if (D.empty()) D = (cv::Mat_<double>(5, 1) << in.d[0], in.d[1], in.d[2], in.d[3], in.d[4]);
  cv::FileStorage fs(file.string(), cv::FileStorage::WRITE);
  fs << "calibration_time" << "Sun Dec 20 2026";
  fs << "image_width" << in.width << "image_height" << in.height;
  fs << "flags" << 0;
  fs << "camera_matrix" << K;
  if (with_distortion) fs << "distortion_coefficients" << D;
  fs << "avg_reprojection_error" << 0.21;
}

void expect_model(const vision::CameraModel& c, const Intrinsics& in, const std::string& form) {
  SCOPED_TRACE(form);
  EXPECT_EQ(c.width_px, in.width);
  EXPECT_EQ(c.height_px, in.height);
  EXPECT_EQ(c.fx_px, in.fx);  // exact: every form carries the same doubles
  EXPECT_EQ(c.fy_px, in.fy);
  EXPECT_EQ(c.cx_px, in.cx);
  EXPECT_EQ(c.cy_px, in.cy);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(c.distortion[static_cast<std::size_t>(i)], in.d[i]) << "coefficient " << i;
}

// The error of loading `file`, which must be one line naming `file` and `key`.
void expect_error(const fs::path& file, const std::string& key, const std::string& words = "") {
  try {
    datasets::load_camera_file(file);
    ADD_FAILURE() << file << ": read without error";
  } catch (const datasets::FileError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(file.string()), std::string::npos) << what;
    EXPECT_NE(what.find(key), std::string::npos) << what;
    EXPECT_NE(what.find(words), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

}  // namespace

TEST(CameraForms, SameIntrinsicsInEveryFormReadToTheSameModel) {
  const fs::path dir = fresh_dir("same");
  const Intrinsics in;
  write_text(dir / "pointcal.yaml", pointcal_form(in));
  write_opencv(dir / "opencv.yaml", in);
  write_opencv(dir / "opencv.xml", in);
  write_text(dir / "ros.yaml", ros_camera_info(in));
  // OpenCV's files really are OpenCV's (the YAML one is not YAML 1.2: %YAML:1.0).
  std::ifstream head(dir / "opencv.yaml");
  std::string first;
  std::getline(head, first);
  EXPECT_EQ(first, "%YAML:1.0");

  const vision::CameraModel own = datasets::load_camera_file(dir / "pointcal.yaml");
  expect_model(own, in, "pointcal");
  expect_model(datasets::load_camera_file(dir / "opencv.yaml"), in, "OpenCV YAML");
  expect_model(datasets::load_camera_file(dir / "opencv.xml"), in, "OpenCV XML");
  expect_model(datasets::load_camera_file(dir / "ros.yaml"), in, "ROS camera_info");
  // 4 coefficients (k3 absent) and 8 with k4..k6 zero are plumb-bob too.
  Intrinsics no_k3 = in;
  no_k3.d[4] = 0.0;
  write_opencv(dir / "four.yaml", no_k3, {}, (cv::Mat_<double>(1, 4) << in.d[0], in.d[1], in.d[2], in.d[3]));
  expect_model(datasets::load_camera_file(dir / "four.yaml"), no_k3, "4 coefficients");
  write_opencv(dir / "eight.xml", in, {},
               (cv::Mat_<double>(1, 8) << in.d[0], in.d[1], in.d[2], in.d[3], in.d[4], 0.0, 0.0, 0.0));
  expect_model(datasets::load_camera_file(dir / "eight.xml"), in, "8 coefficients");
}

TEST(CameraForms, SectionNamingAFileTakesTheHandEyeBesideIt) {
  const fs::path dir = fresh_dir("section");
  const Intrinsics in;
  fs::create_directories(dir / "calib");
  write_opencv(dir / "calib/intrinsics.xml", in);
  write_text(dir / "calib/ost.yaml", ros_camera_info(in));
  const std::string hand_eye = "T_flange_camera: {translation: [0.0, -45.0, 25.0], quat_wxyz: [0.6, 0.8, 0.0, 0.0]}";
  write_text(dir / "cam-opencv.yaml", "camera: {file: calib/intrinsics.xml, " + hand_eye + "}\n");
  write_text(dir / "cam-ros.yaml", "camera:\n  file: calib/ost.yaml\n  " + hand_eye + "\n");
  // ROS keys inline in the section, as a scenario or dataset may hold them.
  std::string inline_ros = "camera:\n";
  std::istringstream lines(ros_camera_info(in) + hand_eye + "\n");
  for (std::string line; std::getline(lines, line);) inline_ros += "  " + line + "\n";
  write_text(dir / "cam-inline.yaml", inline_ros);

  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(0.6, 0.8, 0.0, 0.0).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.0, -45.0, 25.0);
  for (const char* name : {"cam-opencv.yaml", "cam-ros.yaml", "cam-inline.yaml"}) {
    const vision::CameraModel c = datasets::load_camera_file(dir / name);
    expect_model(c, in, name);
    EXPECT_TRUE(c.T_flange_camera.isApprox(T, 1e-15)) << name;
  }
  // A bare file of another tool has no hand-eye: identity.
  EXPECT_TRUE(datasets::load_camera_file(dir / "calib/ost.yaml").T_flange_camera.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(CameraForms, MalformedFilesGiveOneErrorNamingFileAndKey) {
  const fs::path dir = fresh_dir("malformed");
  const Intrinsics in;
  write_opencv(dir / "no-distortion.yaml", in, {}, {}, false);
  expect_error(dir / "no-distortion.yaml", "distortion_coefficients", "missing required key");
  write_opencv(dir / "wide.xml", in, cv::Mat::eye(2, 3, CV_64F));
  expect_error(dir / "wide.xml", "camera_matrix", "3 x 3");
  write_opencv(dir / "skew.yaml", in, (cv::Mat_<double>(3, 3) << in.fx, 0.5, in.cx, 0, in.fy, in.cy, 0, 0, 1));
  expect_error(dir / "skew.yaml", "camera_matrix", "skew");
  write_opencv(dir / "rational.xml", in, {}, (cv::Mat_<double>(1, 8) << 0.1, 0.01, 0, 0, 0, 0.2, 0, 0));
  expect_error(dir / "rational.xml", "distortion_coefficients", "plumb-bob");
  write_text(dir / "truncated.yaml", "%YAML:1.0\n---\nimage_width: 1280\ncamera_matrix: !!opencv-matrix\n   rows: 3\n  [");
  expect_error(dir / "truncated.yaml", "", "OpenCV FileStorage");
  write_text(dir / "fisheye.yaml", ros_camera_info(in, "equidistant"));
  expect_error(dir / "fisheye.yaml", "distortion_model", "equidistant");
  write_text(dir / "ros-skew.yaml", ros_camera_info(in, "plumb_bob", "0.25"));
  expect_error(dir / "ros-skew.yaml", "camera_matrix", "skew");
  std::string short_matrix = ros_camera_info(in);
  short_matrix.replace(short_matrix.find(", 0.0, 0.0, 1.0]"), 16, ", 0.0, 0.0]");
  write_text(dir / "ros-short.yaml", short_matrix);
  expect_error(dir / "ros-short.yaml", "camera_matrix.data", "9 values, got 8");
  write_text(dir / "neither.yaml", "intrinsics: {fx: 1000}\n");
  expect_error(dir / "neither.yaml", "camera", "camera_matrix");
  // A section naming a missing file names the section's file, the key and the missing file.
  write_text(dir / "missing.yaml", "camera: {file: calib/none.xml}\n");
  expect_error(dir / "missing.yaml", "camera.file", (dir / "calib/none.xml").string());
  write_text(dir / "self.yaml", "camera: {file: self.yaml}\n");
  expect_error(dir / "self.yaml", "camera.file", "deep");
  write_text(dir / "both.yaml", "camera: {file: x.xml, fx: 1000.0}\n");
  expect_error(dir / "both.yaml", "camera.fx", "not both");
}

TEST(CameraForms, DetectTakesAnOpenCvCameraFileAsItsOwn) {
  // `pointcal detect --camera FILE` with the sample's camera in pointcal's form and in OpenCV's: the same output.
  const fs::path dir = fresh_dir("detect");
  const fs::path frames = kSource / "datasets/samples/irb120-dual-psd-frames";
  const datasets::YamlNode root = datasets::YamlNode::load_file(frames / "dataset.yaml");
  const vision::CameraModel camera = datasets::read_camera(root["camera"]);
  YAML::Emitter own;
  own << YAML::BeginMap << YAML::Key << "camera" << YAML::Value;
  datasets::emit(own, camera);
  own << YAML::EndMap;
  write_text(dir / "camera.yaml", std::string(own.c_str()) + "\n");
  Intrinsics in;
  in.width = camera.width_px;
  in.height = camera.height_px;
  in.fx = camera.fx_px;
  in.fy = camera.fy_px;
  in.cx = camera.cx_px;
  in.cy = camera.cy_px;
  for (int i = 0; i < 5; ++i) in.d[i] = camera.distortion[static_cast<std::size_t>(i)];
  write_opencv(dir / "camera.xml", in);
  const std::string image = (frames / "images/f0000.png").string(), fixture = (kSource / "data/fixtures/dual-psd.yaml").string();
  const auto a = test::run_pointcal({"detect", image, "--camera", (dir / "camera.yaml").string(), "--fixture", fixture});
  const auto b = test::run_pointcal({"detect", image, "--camera", (dir / "camera.xml").string(), "--fixture", fixture});
  ASSERT_EQ(a.status, 0) << a.err;
  ASSERT_EQ(b.status, 0) << b.err;
  EXPECT_EQ(a.out, b.out);
  EXPECT_NE(a.out.find("T_camera_fixture: {"), std::string::npos) << a.out;
  // A broken OpenCV camera file: one line on standard error naming the file and the key.
  write_opencv(dir / "broken.xml", in, {}, {}, false);
  const auto c = test::run_pointcal({"detect", image, "--camera", (dir / "broken.xml").string(), "--fixture", fixture});
  EXPECT_NE(c.status, 0);
  EXPECT_EQ(c.error_lines(), 1) << c.err;
  EXPECT_NE(c.err.find((dir / "broken.xml").string() + ": distortion_coefficients"), std::string::npos) << c.err;
}
