// `pointcal fk --robot FILE --joints q1,...,qN` (CONTRACT.md §7): prints
// T_base_flange for joint readings q with the robot's own theta_offset and
// no zero offsets, i.e. the pose the controller believes.
#include <charconv>
#include <cmath>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/section_files.hpp"
#include "pointcal/kinematics/forward_kinematics.hpp"

namespace pointcal::app {
namespace {

// Splits "q1,q2,..." into finite doubles; any other text is an error naming the value.
Eigen::VectorXd parse_joints(const std::string& text) {
  std::vector<double> values;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = text.find(',', start);
    std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    const auto first = item.find_first_not_of(" \t");
    const auto last = item.find_last_not_of(" \t");
    item = first == std::string::npos ? std::string() : item.substr(first, last - first + 1);
    const std::string where = "--joints: value " + std::to_string(values.size() + 1);
    if (item.empty()) throw std::invalid_argument(where + " is empty");
    // from_chars refuses a leading '+'; accept it as people write it.
    const char* begin = item.data() + (item[0] == '+' ? 1 : 0);
    const char* end = item.data() + item.size();
    double value = 0.0;
    const auto result = std::from_chars(begin, end, value);
    if (result.ec != std::errc() || result.ptr != end || !std::isfinite(value)) {
      throw std::invalid_argument(where + " '" + item + "' is not a finite number (joint readings in rad)");
    }
    values.push_back(value);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return Eigen::Map<Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

const RegisterCommand registration{"fk", 50, [](CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "fk",
      "Print the flange pose T_base_flange (mm, quaternion w x y z) for joint readings q (rad), with the\n"
      "robot's own theta_offset and no zero offsets: theta_i = q_i + theta_offset_i.");
  auto robot_file = std::make_shared<std::string>();
  auto joints_text = std::make_shared<std::string>();
  cmd->add_option("--robot", *robot_file, "YAML/JSON file holding a `robot:` section (CONTRACT.md section 2)")
      ->required();
  cmd->add_option("--joints", *joints_text, "Joint readings q1,...,qN in rad, one per joint, comma-separated")
      ->required();
  cmd->footer("Example: pointcal fk --robot data/robots/irb120.yaml --joints 0,0,0,0,0,0\n"
              "Output:  T_base_flange: {translation: [x, y, z], quat_wxyz: [w, x, y, z]}\n");
  return std::function<int()>([robot_file, joints_text]() {
    const kinematics::RobotModel robot = datasets::load_robot_file(*robot_file);
    const Eigen::VectorXd q = parse_joints(*joints_text);
    if (q.size() != robot.joint_count()) {
      throw std::invalid_argument("--joints: robot '" + robot.name + "' in " + *robot_file + " has " +
                                  std::to_string(robot.joint_count()) + " joints, got " + std::to_string(q.size()) +
                                  " values");
    }
    const Eigen::Isometry3d T_base_flange = kinematics::flange_pose(robot, q);
    YAML::Emitter out;
    out << YAML::BeginMap << YAML::Key << "T_base_flange" << YAML::Value;
    datasets::emit(out, T_base_flange);
    out << YAML::EndMap;
    std::cout << out.c_str() << "\n";
    return 0;
  });
}};

}  // namespace
}  // namespace pointcal::app
