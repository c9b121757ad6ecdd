// `pointcal import-contacts FOLDER --robot FILE --out DIR [...]` (issue 19):
// ball-in-socket recordings as per-socket CSV files of joint readings
// (FOLDER/<placement>/hole_<k>.csv) to a contact dataset (CONTRACT.md §5b),
// ready for `pointcal calibrate DIR`.
#include <cmath>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/contact_import.hpp"
#include "pointcal/datasets/section_files.hpp"

namespace pointcal::app {
namespace {

struct ImportArgs {
  std::string folder;
  std::string robot_file;
  std::string out_dir;
  std::vector<double> tool_point{0.0, 0.0, 0.0};
  std::optional<double> tool_tolerance_mm;
  std::optional<double> socket_distance_mm;
  std::optional<double> joint_noise_rad;
  std::optional<double> contact_noise_mm;
};

void check_positive(const std::optional<double>& value, const char* name, bool allow_zero) {
  if (!value) return;
  if (std::isfinite(*value) && (allow_zero ? *value >= 0.0 : *value > 0.0)) return;
  throw std::invalid_argument(std::string(name) + ": expected a finite number " + (allow_zero ? ">= 0" : "> 0") +
                              ", got " + std::to_string(*value));
}

int run(const ImportArgs& args) {
  check_positive(args.tool_tolerance_mm, "--tool-tolerance-mm", false);
  check_positive(args.socket_distance_mm, "--socket-distance-mm", false);
  check_positive(args.joint_noise_rad, "--joint-noise", true);
  check_positive(args.contact_noise_mm, "--contact-noise-mm", false);
  if (args.tool_point.size() != 3)
    throw std::invalid_argument("--tool-point: expected 3 values x,y,z in mm, got " + std::to_string(args.tool_point.size()));
  for (double v : args.tool_point)
    if (!std::isfinite(v)) throw std::invalid_argument("--tool-point: expected finite numbers (mm)");
  datasets::check_output_directory(args.out_dir);
  datasets::ContactImportOptions options;
  options.tool_point_tip_mm = Eigen::Vector3d(args.tool_point[0], args.tool_point[1], args.tool_point[2]);
  options.tool_tolerance_mm = args.tool_tolerance_mm;
  options.socket_distance_mm = args.socket_distance_mm;
  if (args.joint_noise_rad || args.contact_noise_mm) {
    options.joint_noise_rad = args.joint_noise_rad.value_or(1.0e-4);
    options.contact_noise_mm = args.contact_noise_mm.value_or(0.05);
  }
  const kinematics::RobotModel robot = datasets::load_robot_file(args.robot_file);
  const datasets::Dataset dataset = datasets::import_contact_folder(args.folder, robot, options);
  datasets::write_dataset(args.out_dir, dataset);
  std::cout << "imported " << dataset.records.size() << " postures, " << dataset.contact->sockets.size()
            << " sockets, " << dataset.contact->distances.size() << " distances into "
            << (std::filesystem::path(args.out_dir) / "dataset.yaml").string() << "\n";
  return 0;
}

const RegisterCommand registration{"import-contacts", 35, [](CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "import-contacts",
      "Ball-in-socket recordings, FOLDER/<placement>/hole_<k>.csv (one row of joint readings in rad per posture),\n"
      "to a contact dataset (CONTRACT.md section 5b): sockets <placement>.<k> grouped by placement.");
  auto args = std::make_shared<ImportArgs>();
  cmd->add_option("FOLDER", args->folder, "Folder of placements, each holding hole_<k>.csv files")->required();
  cmd->add_option("--robot", args->robot_file, "YAML/JSON file holding a `robot:` section; its flange is the tip frame")
      ->required();
  cmd->add_option("--out", args->out_dir, "Dataset directory to write (dataset.yaml)")->required();
  cmd->add_option("--tool-point", args->tool_point, "Nominal ball centre x,y,z in the tip frame, mm (default 0,0,0)")
      ->delimiter(',')
      ->expected(3);
  cmd->add_option("--tool-tolerance-mm", args->tool_tolerance_mm,
                  "1-sigma prior of the ball centre per axis, mm (absent: the ball centre is exact)");
  cmd->add_option("--socket-distance-mm", args->socket_distance_mm,
                  "Known distance between consecutive sockets of a placement, mm (absent: none)");
  cmd->add_option("--joint-noise", args->joint_noise_rad, "noise.joint_rad to record (rad; default 1e-4 when a noise is given)");
  cmd->add_option("--contact-noise-mm", args->contact_noise_mm, "noise.contact_mm to record: the ball's play, mm (default 0.05)");
  return std::function<int()>([args]() { return run(*args); });
}};

}  // namespace
}  // namespace pointcal::app
