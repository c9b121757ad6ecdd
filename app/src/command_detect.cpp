// `pointcal detect IMAGE --camera FILE --fixture FILE` (CONTRACT.md §7):
// the fixture's tags in one image, the fixture pose from them, and the laser
// spot, as YAML on standard output.
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include <opencv2/imgproc.hpp>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/vision/fixture_pose.hpp"
#include "pointcal/vision/image_file.hpp"
#include "pointcal/vision/laser_spot.hpp"
#include "pointcal/vision/tag_detector.hpp"

namespace pointcal::app {
namespace {

/// Reads an image as 8-bit grey; a missing or non-image file is an error naming it.
cv::Mat read_grey_image(const std::string& path, const std::string& what) {
  vision::ImageFile file = vision::read_image_file(path);
  if (!file.problem.empty()) throw std::invalid_argument(what + " '" + path + "': " + file.problem);
  return file.image;
}

// libapriltag's corners are single precision: 1e-4 px keeps every digit that means something.
double round_px(double value_px) { return std::round(value_px * 1e4) / 1e4; }

void emit_pixel(YAML::Emitter& out, const Eigen::Vector2d& pixel) {
  out << YAML::Flow << YAML::BeginSeq;
  datasets::emit_double(out, round_px(pixel.x()));
  datasets::emit_double(out, round_px(pixel.y()));
  out << YAML::EndSeq;
}

const RegisterCommand registration{"detect", 40, [](CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "detect",
      "Detect the fixture's tag36h11 tags in an image, estimate T_camera_fixture from all of them and find\n"
      "the laser spot. Prints YAML: tags (corners bottom-left, bottom-right, top-right, top-left of the tag\n"
      "as printed, pixels with (0, 0) at the centre of the top-left pixel), T_camera_fixture (null when no\n"
      "tag was accepted) and laser_spot {u, v} (null when none or ambiguous).");
  auto image_file = std::make_shared<std::string>();
  auto camera_file = std::make_shared<std::string>();
  auto fixture_file = std::make_shared<std::string>();
  auto laser_off_file = std::make_shared<std::string>();
  cmd->add_option("IMAGE", *image_file, "The camera image (any format OpenCV reads; converted to grey)")->required();
  cmd->add_option("--camera", *camera_file, "YAML/JSON file holding a `camera:` section (CONTRACT.md section 3)")
      ->required();
  cmd->add_option("--fixture", *fixture_file, "YAML/JSON file holding a `fixture:` section (CONTRACT.md section 4)")
      ->required();
  cmd->add_option("--laser-off", *laser_off_file,
                  "Optional image of the same view with the laser off: the spot is then found in the difference");
  cmd->footer("Example: pointcal detect frame.png --camera camera.yaml --fixture data/fixtures/dual-psd.yaml\n");
  return std::function<int()>([=]() {
    const vision::CameraModel camera = datasets::load_camera_file(*camera_file);
    const kinematics::Fixture fixture = datasets::load_fixture_file(*fixture_file);
    const cv::Mat image = read_grey_image(*image_file, "IMAGE");
    if (image.cols != camera.width_px || image.rows != camera.height_px)
      throw std::invalid_argument("IMAGE '" + *image_file + "' is " + std::to_string(image.cols) + " x " +
                                  std::to_string(image.rows) + " px but the camera in " + *camera_file + " is " +
                                  std::to_string(camera.width_px) + " x " + std::to_string(camera.height_px));

    vision::TagDetector detector(fixture);
    const auto tags = detector.detect(image);
    const auto pose = vision::estimate_fixture_pose(camera, fixture, tags);
    std::optional<vision::LaserSpotDetection> spot;
    if (laser_off_file->empty()) {
      spot = vision::find_laser_spot_single(image, tags);
    } else {
      const cv::Mat off = read_grey_image(*laser_off_file, "--laser-off");
      if (off.size() != image.size())
        throw std::invalid_argument("--laser-off '" + *laser_off_file + "' differs in size from IMAGE");
      spot = vision::find_laser_spot(image, off);
    }

    YAML::Emitter out;
    out.SetNullFormat(YAML::LowerNull);  // the contract writes `null`
    out << YAML::BeginMap;
    out << YAML::Key << "tags" << YAML::Value << YAML::BeginSeq;
    for (const auto& tag : tags) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << tag.id;
      out << YAML::Key << "corners" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      for (const auto& corner : tag.corners_px) emit_pixel(out, corner);
      out << YAML::EndSeq << YAML::EndMap;
    }
    out << YAML::EndSeq;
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
      for (const auto& r : pose.tags_rejected)
      {
        out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value << r.id << YAML::Key << "reason"
            << YAML::Value;
        datasets::emit_string(out, r.reason);
        out << YAML::EndMap;
      }
      out << YAML::EndSeq;
    }
    out << YAML::Key << "laser_spot" << YAML::Value;
    if (spot) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "u" << YAML::Value;
      datasets::emit_double(out, round_px(spot->pixel_px.x()));
      out << YAML::Key << "v" << YAML::Value;
      datasets::emit_double(out, round_px(spot->pixel_px.y()));
      out << YAML::EndMap;
    } else {
      out << YAML::Null;
    }
    out << YAML::EndMap;
    std::cout << out.c_str() << "\n";
    return 0;
  });
}};

}  // namespace
}  // namespace pointcal::app
