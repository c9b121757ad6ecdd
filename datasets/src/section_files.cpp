#include "pointcal/datasets/section_files.hpp"

#include "pointcal/datasets/camera_forms.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/yaml_node.hpp"

namespace pointcal::datasets {

kinematics::RobotModel load_robot_file(const std::filesystem::path& path) {
  return read_robot(YamlNode::load_file(path)["robot"]);
}

vision::CameraModel load_camera_file(const std::filesystem::path& path) {
  return load_camera_any_form(path);  // a `camera:` section, or an OpenCV / ROS calibration file
}

kinematics::Fixture load_fixture_file(const std::filesystem::path& path) {
  return read_fixture(YamlNode::load_file(path)["fixture"]);
}

kinematics::LaserBeam load_laser_file(const std::filesystem::path& path) {
  return read_laser(YamlNode::load_file(path)["laser"]);
}

}  // namespace pointcal::datasets
