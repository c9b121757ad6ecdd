// `pointcal export RESULT_DIR --format urdf|ur|abb|yaml|csv --out FILE`
// (docs/CONTRACT.md §7, docs/EXPORT.md): an accepted calibration handed to
// the robot's controller or to scripts. The robot comes from the dataset the
// result was solved from (result.yaml's `dataset`, else RESULT_DIR itself),
// or from --dataset / --robot. A rejected result is refused (exit 3).
#include <filesystem>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/command_registry.hpp"
#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/calibrated_urdf.hpp"
#include "pointcal/datasets/dataset.hpp"
#include "pointcal/datasets/export_formats.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/result_file.hpp"
#include "pointcal/datasets/section_files.hpp"

namespace pointcal::app {
namespace {

struct ExportArgs {
  std::string result_dir;
  std::string format;
  std::string out;
  std::string dataset_dir;
  std::string robot_file;
  std::string ur_base = "auto";
};

// The robot the result belongs to, and where it was read from.
std::pair<kinematics::RobotModel, std::string> robot_of(const ExportArgs& args, const datasets::ResultFile& result,
                                                        const std::filesystem::path& result_file) {
  if (!args.robot_file.empty()) return {datasets::load_robot_file(args.robot_file), args.robot_file};
  std::filesystem::path dataset = args.dataset_dir;
  if (dataset.empty()) {
    const auto it = result.extra.find("dataset");
    if (it != result.extra.end() && it->second.IsScalar()) {
      dataset = it->second.as<std::string>();
      if (dataset.is_relative()) dataset = std::filesystem::path(args.result_dir) / dataset;
    } else {
      dataset = args.result_dir;
    }
  }
  if (!std::filesystem::exists(dataset / "dataset.yaml")) {
    throw datasets::FileError(result_file.string(), "dataset",
                              "the dataset this result was solved from is not at '" + dataset.string() +
                                  "' (no dataset.yaml): give --dataset DIR or --robot FILE");
  }
  return {datasets::read_dataset(dataset).robot, (dataset / "dataset.yaml").string()};
}

datasets::UrBaseFrame ur_base_of(const ExportArgs& args, const kinematics::RobotModel& robot) {
  if (args.ur_base == "base") return datasets::UrBaseFrame::base;
  if (args.ur_base == "base_link") return datasets::UrBaseFrame::base_link;
  if (args.ur_base != "auto")
    throw std::invalid_argument("--ur-base: expected auto, base or base_link, got '" + args.ur_base + "'");
  // A URDF chain from ROS's base_link starts there; a DH table at the controller's Base.
  return robot.urdf && robot.urdf->base_link == "base_link" ? datasets::UrBaseFrame::base_link
                                                            : datasets::UrBaseFrame::base;
}

std::string export_text(const ExportArgs& args, const datasets::ResultFile& result,
                        const kinematics::RobotModel& robot, const std::string& source) {
  datasets::check_result_of_robot(result, robot);
  if (args.format == "yaml") return datasets::offsets_table_yaml(result, robot);
  if (args.format == "csv") return datasets::offsets_table_csv(result, robot);
  if (args.format == "abb") return datasets::abb_offsets_text(result, robot, source);
  if (args.format == "urdf")
    return robot.urdf ? datasets::calibrated_urdf_of(robot, result.joint_offsets_rad)
                      : datasets::chain_urdf(robot, result.joint_offsets_rad);
  if (args.format == "ur") return datasets::ur_kinematics_yaml(robot, result.joint_offsets_rad, ur_base_of(args, robot));
  throw std::invalid_argument("--format: expected urdf, ur, abb, yaml or csv, got '" + args.format + "'");
}

const char* what_to_do(const std::string& format) {
  if (format == "urdf") return "load it in place of the robot's URDF (FK with the raw joint readings is calibrated)";
  if (format == "ur") return "give it to ur_robot_driver as kinematics_params_file (ur_description's kinematics)";
  if (format == "abb") return "the steps for the controller's technician are in the file";
  return "a table for scripts; sign: true joint angle = reading + offset";
}

int run(const ExportArgs& args) {
  const std::filesystem::path result_path = std::filesystem::path(args.result_dir) / "result.yaml";
  const datasets::ResultFile result = datasets::read_result_file(result_path);
  if (result.status.empty()) {
    throw datasets::FileError(result_path.string(), "status",
                              "no verdict (written before pointcal judged its results): run calibrate again");
  }
  if (result.status != "accepted") {
    std::cerr << "pointcal export: " << result_path.string() << ": the calibration was REJECTED ("
              << result.rejection.value_or("no reason given") << "): nothing may be exported from it\n";
    return kExitRejected;
  }
  if (result.extra.count("link_parameters"))
    throw datasets::FileError(result_path.string(), "link_parameters",
                              "a --model full result: its joint origin errors do not fit a joint-offset format; use the "
                              "calibrated.urdf that calibrate wrote beside result.yaml");
  const auto [robot, source] = robot_of(args, result, result_path);
  const std::string text = export_text(args, result, robot, result_path.string());
  datasets::write_file_atomically(args.out, text);
  std::cout << "wrote " << args.out << " (" << args.format << ", robot from " << source << "): "
            << what_to_do(args.format) << "\n";
  return 0;
}

const RegisterCommand registration{"export", 35, [](CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "export",
      "Write an accepted calibration in a controller's or a script's form (docs/EXPORT.md): urdf (the calibrated\n"
      "chain), ur (Universal Robots' kinematics calibration YAML), abb (offsets in degrees and the steps for the\n"
      "controller), yaml or csv (the table). Sign everywhere: true joint angle = controller reading + offset.");
  auto args = std::make_shared<ExportArgs>();
  cmd->add_option("RESULT_DIR", args->result_dir, "Directory holding result.yaml (calibrate's --out)")->required();
  cmd->add_option("--format", args->format, "urdf, ur, abb, yaml or csv")->required();
  cmd->add_option("--out", args->out, "The file to write")->required();
  cmd->add_option("--dataset", args->dataset_dir,
                  "The dataset the result was solved from (default: result.yaml's `dataset`, else RESULT_DIR)");
  cmd->add_option("--robot", args->robot_file, "A file holding the `robot:` section instead of the dataset's");
  cmd->add_option("--ur-base", args->ur_base,
                  "--format ur: which frame pointcal's base is, base (the controller's Base, UR's DH tables) or "
                  "base_link (ROS); auto: base_link for a URDF chain from base_link, else base")
      ->capture_default_str();
  return std::function<int()>([args]() { return run(*args); });
}};

}  // namespace
}  // namespace pointcal::app
