// `pointcal detect IMAGE... --camera FILE --fixture FILE` (CONTRACT.md §7):
// the fixture's tags in each image, the fixture pose from them, and the laser
// spot, as YAML on standard output: one document per image, each naming its
// file. IMAGE may be a folder (its image files, by name). docs/COLOUR.md
// says how colour and 16-bit images are read.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/image_file.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::app {
namespace {

namespace fs = std::filesystem;

/// Reads an image as 8-bit grey (one channel) or colour (BGR): 16-bit
/// samples are scaled by 255 / 65535 (rounded), an alpha channel is dropped.
/// A missing, unreadable or unsupported file is an error naming it.
cv::Mat read_frame(const std::string& path, const std::string& what) {
  vision::ImageFile file = vision::read_image_file(path, cv::IMREAD_UNCHANGED);
  if (!file.problem.empty()) throw std::invalid_argument(what + " '" + path + "': " + file.problem);
  cv::Mat image = file.image;
  if (image.depth() == CV_16U) {
    image.convertTo(image, CV_8U, 255.0 / 65535.0);
  } else if (image.depth() != CV_8U) {
    throw std::invalid_argument(what + " '" + path + "': samples of OpenCV depth " + std::to_string(image.depth()) +
                                ", expected 8 or 16-bit integers");
  }
  if (image.channels() == 4) cv::cvtColor(image, image, cv::COLOR_BGRA2BGR);
  if (image.channels() == 2) cv::extractChannel(image, image, 0);  // grey + alpha
  if (image.channels() != 1 && image.channels() != 3)
    throw std::invalid_argument(what + " '" + path + "': " + std::to_string(image.channels()) + " channels");
  return image;
}

bool is_image_name(const fs::path& path) {
  static const std::set<std::string> known = {".png", ".jpg", ".jpeg", ".jpe", ".pgm", ".ppm", ".pnm", ".pbm",
                                              ".bmp", ".dib", ".tif", ".tiff", ".webp", ".jp2", ".ras", ".sr"};
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return known.count(ext) > 0;
}

/// The files to read: each IMAGE as given, a folder as its image files
/// (by extension, sorted by name; other files are skipped).
std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs) {
  std::vector<std::string> files;
  for (const auto& input : inputs) {
    std::error_code error;
    if (!fs::is_directory(input, error)) {
      files.push_back(input);
      continue;
    }
    std::vector<std::string> inside;
    for (const auto& entry : fs::directory_iterator(input, error))
      if (entry.is_regular_file(error) && is_image_name(entry.path())) inside.push_back(entry.path().string());
    if (error) throw std::invalid_argument("IMAGE folder '" + input + "': cannot list: " + error.message());
    if (inside.empty())
      throw std::invalid_argument("IMAGE '" + input + "': is a folder with no image files (" +
                                  "png, jpg, pgm, ppm, bmp, tif, webp, ...)");
    std::sort(inside.begin(), inside.end());
    files.insert(files.end(), inside.begin(), inside.end());
  }
  return files;
}

// libapriltag's corners are single precision: 1e-4 px keeps every digit that means something.
double round_px(double value_px) { return std::round(value_px * 1e4) / 1e4; }

void emit_pixel(YAML::Emitter& out, const Eigen::Vector2d& pixel) {
  out << YAML::Flow << YAML::BeginSeq;
  datasets::emit_double(out, round_px(pixel.x()));
  datasets::emit_double(out, round_px(pixel.y()));
  out << YAML::EndSeq;
}

struct DetectSetup {
  vision::CameraModel camera;
  std::string camera_file;
  kinematics::Fixture fixture;
  vision::LaserSpotOptions spot;
};

void emit_pose(YAML::Emitter& out, const vision::FixturePose& pose) {
  const bool have_pose = pose.status == vision::PoseStatus::ok || pose.status == vision::PoseStatus::ambiguous ||
                         pose.status == vision::PoseStatus::inconsistent;
  out << YAML::Key << "T_camera_fixture" << YAML::Value;
  if (have_pose)
    datasets::emit(out, pose.T_camera_fixture);
  else
    out << YAML::Null;
  // Beyond the contract's keys: how far the pose can be trusted.
  out << YAML::Key << "pose_status" << YAML::Value;
  datasets::emit_string(out, vision::to_string(pose.status));
  if (have_pose) {
    out << YAML::Key << "reprojection_rms_px" << YAML::Value;
    datasets::emit_double(out, pose.reprojection_rms_px);
    out << YAML::Key << "tags_used" << YAML::Value << YAML::Flow << pose.tags_used;
  }
  if (pose.T_camera_fixture_alternative) {
    out << YAML::Key << "T_camera_fixture_alternative" << YAML::Value;
    datasets::emit(out, *pose.T_camera_fixture_alternative);
  }
  if (!pose.tags_rejected.empty()) {
    out << YAML::Key << "tags_rejected" << YAML::Value << YAML::BeginSeq;
    for (const auto& r : pose.tags_rejected) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << r.id << YAML::Key << "reason"
          << YAML::Value;
      datasets::emit_string(out, r.reason);
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
}

/// One image's document: tags, pose and spot. Throws for a size mismatch.
std::string detect_one(const DetectSetup& setup, vision::TagDetector& detector, const std::string& path,
                       const cv::Mat& image, const cv::Mat* laser_off) {
  if (image.cols != setup.camera.width_px || image.rows != setup.camera.height_px)
    throw std::invalid_argument("IMAGE '" + path + "' is " + std::to_string(image.cols) + " x " +
                                std::to_string(image.rows) + " px but the camera in " + setup.camera_file + " is " +
                                std::to_string(setup.camera.width_px) + " x " + std::to_string(setup.camera.height_px));
  const auto tags = detector.detect(image);
  const auto pose = vision::estimate_fixture_pose(setup.camera, setup.fixture, tags);
  const vision::LaserSpotResult spot = laser_off ? vision::locate_laser_spot(image, *laser_off, setup.spot)
                                                 : vision::locate_laser_spot_single(image, tags, setup.spot);
  YAML::Emitter out;
  out.SetNullFormat(YAML::LowerNull);  // the contract writes `null`
  out << YAML::BeginMap;
  out << YAML::Key << "image" << YAML::Value;
  datasets::emit_string(out, path);
  out << YAML::Key << "tags" << YAML::Value << YAML::BeginSeq;
  for (const auto& tag : tags) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << tag.id;
    out << YAML::Key << "corners" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& corner : tag.corners_px) emit_pixel(out, corner);
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;
  emit_pose(out, pose);
  out << YAML::Key << "laser_spot" << YAML::Value;
  if (spot.spot) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "u" << YAML::Value;
    datasets::emit_double(out, round_px(spot.spot->pixel_px.x()));
    out << YAML::Key << "v" << YAML::Value;
    datasets::emit_double(out, round_px(spot.spot->pixel_px.y()));
    out << YAML::EndMap;
  } else {
    out << YAML::Null;
    out << YAML::Key << "laser_spot_reason" << YAML::Value;
    datasets::emit_string(out, spot.reason);
  }
  out << YAML::EndMap;
  return out.c_str();
}

/// Every image in turn: a document each on standard output, one error line
/// on standard error for each that fails. 0 when all succeeded, else 1.
int detect_all(const DetectSetup& setup, const std::vector<std::string>& files, const std::string& laser_off_file,
               bool documents) {
  vision::TagDetector detector(setup.fixture);
  cv::Mat off;
  if (!laser_off_file.empty()) off = read_frame(laser_off_file, "--laser-off");
  int failed = 0;
  for (const auto& path : files) {
    try {
      const cv::Mat image = read_frame(path, "IMAGE");
      if (!off.empty() && (off.size() != image.size() || off.type() != image.type()))
        throw std::invalid_argument("--laser-off '" + laser_off_file + "' differs in size or colour from IMAGE '" +
                                    path + "'");
      const std::string document = detect_one(setup, detector, path, image, off.empty() ? nullptr : &off);
      std::cout << (documents ? "---\n" : "") << document << "\n" << std::flush;
    } catch (const std::exception& e) {
      ++failed;
      if (!documents) throw;  // one image: the usual one error line (main)
      std::cerr << "pointcal: error: " << e.what() << "\n";
    }
  }
  return failed ? 1 : 0;
}

const RegisterCommand registration{"detect", 40, [](CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "detect",
      "Detect the fixture's tag36h11 tags in each image, estimate T_camera_fixture from all of them and find\n"
      "the laser spot. Prints YAML, one document per image: image (its file), tags (corners bottom-left,\n"
      "bottom-right, top-right, top-left of the tag as printed, pixels with (0, 0) at the centre of the\n"
      "top-left pixel), T_camera_fixture (null when no tag was accepted) and laser_spot {u, v} (null when\n"
      "none or ambiguous, with laser_spot_reason). Several images or a folder: each document starts with\n"
      "`---`; an image that cannot be read is one error line naming it on stderr, the rest are still\n"
      "processed, and the exit status is 1 if any failed.");
  auto image_files = std::make_shared<std::vector<std::string>>();
  auto camera_file = std::make_shared<std::string>();
  auto fixture_file = std::make_shared<std::string>();
  auto laser_off_file = std::make_shared<std::string>();
  auto laser_colour = std::make_shared<std::string>();
  cmd->add_option("IMAGE", *image_files,
                  "Camera images or folders of them (any format OpenCV reads; grey or colour, 8 or 16-bit)")
      ->required();
  cmd->add_option("--camera", *camera_file, "YAML/JSON file holding a `camera:` section (CONTRACT.md section 3)")
      ->required();
  cmd->add_option("--fixture", *fixture_file, "YAML/JSON file holding a `fixture:` section (CONTRACT.md section 4)")
      ->required();
  cmd->add_option("--laser-off", *laser_off_file,
                  "Optional image of the same view with the laser off: the spot is then found in the difference");
  cmd->add_option("--laser-colour", *laser_colour,
                  "The laser's colour on colour images: a wavelength in nm or red, green, blue, ... (default red, 650)");
  cmd->footer("Example: pointcal detect frame.png --camera camera.yaml --fixture data/fixtures/dual-psd.yaml\n"
              "         pointcal detect frames/ --camera camera.yaml --fixture fixture.yaml --laser-colour green\n");
  return std::function<int()>([=]() {
    DetectSetup setup;
    setup.camera = datasets::load_camera_file(*camera_file);
    setup.camera_file = *camera_file;
    setup.fixture = datasets::load_fixture_file(*fixture_file);
    if (!laser_colour->empty())
      setup.spot.laser_wavelength_nm =
          datasets::read_laser_colour(datasets::YamlNode::from_string("colour: " + *laser_colour, "--laser-colour")["colour"]);
    const std::vector<std::string> files = expand_inputs(*image_files);
    const bool documents = files.size() != 1 || image_files->size() != 1 || fs::is_directory(image_files->front());
    if (documents && !laser_off_file->empty())
      throw std::invalid_argument("--laser-off pairs with one IMAGE, got " + std::to_string(files.size()));
    return detect_all(setup, files, *laser_off_file, documents);
  });
}};

}  // namespace
}  // namespace pointcal::app
