// pointcal sim-render: the image the simulated wrist camera takes at given
// joint readings, for a person to look at a scenario.
#include <sstream>
#include <stdexcept>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "pointcal/app/command_registry.hpp"
#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/sim/scenario.hpp"

namespace {

Eigen::VectorXd parse_joints(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    std::size_t used = 0;
    double v = 0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used == 0 || used != item.size() || !std::isfinite(v))
      throw std::invalid_argument("--joints: '" + item + "' is not a finite number (rad)");
    values.push_back(v);
  }
  return Eigen::Map<Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

const pointcal::app::RegisterCommand register_sim_render(
    "sim-render", 60, [](CLI::App& app) -> std::function<int()> {
      auto* cmd = app.add_subcommand("sim-render", "Write the image the simulated camera sees at given joint readings");
      auto scenario = std::make_shared<std::string>();
      auto joints = std::make_shared<std::string>();
      auto out = std::make_shared<std::string>();
      auto laser = std::make_shared<std::string>("on");
      cmd->add_option("--scenario", *scenario, "scenario file (CONTRACT.md §8)")->required();
      cmd->add_option("--joints", *joints, "joint readings q1,...,qN in rad")->required();
      cmd->add_option("--out", *out, "output image (PNG)")->required();
      cmd->add_option("--laser", *laser, "on | off")->check(CLI::IsMember({"on", "off"}));
      return [=]() {
        const auto s = pointcal::sim::load_scenario(*scenario);
        const Eigen::VectorXd q = parse_joints(*joints);
        if (q.size() != s.robot.joint_count())
          throw std::invalid_argument("--joints: the robot of " + *scenario + " has " +
                                      std::to_string(s.robot.joint_count()) + " joints, got " +
                                      std::to_string(q.size()) + " values");
        auto world = pointcal::sim::make_world(s);
        world->arm().move_to(q);  // refuses a wrong count or a reading outside the limits
        world->laser().set_on(*laser == "on");
        const cv::Mat image = world->camera().grab();
        std::vector<unsigned char> png;
        if (!cv::imencode(".png", image, png)) throw std::runtime_error(*out + ": PNG encoding failed");
        pointcal::datasets::write_file_atomically(*out, std::string(png.begin(), png.end()));
        return 0;
      };
    });

}  // namespace
