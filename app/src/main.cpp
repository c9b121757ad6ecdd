// pointcal: joint zero-offset calibration with a laser, a camera and PSDs.
#include <algorithm>
#include <exception>
#include <iostream>
#include <map>

#include <glog/logging.h>

#include "pointcal/app/command_registry.hpp"

int main(int argc, char** argv) {
  // Ceres logs through glog; pointcal reports numerical outcomes itself (a
  // rank-deficient covariance is a result, not an error to print and carry on).
  google::InitGoogleLogging(argv[0]);
  FLAGS_minloglevel = google::GLOG_FATAL;
  CLI::App app{
      "pointcal: recalibrates the joint zero offsets of a serial robot from a wrist laser and camera\n"
      "and a fixture with two PSDs and AprilTags. Units: mm and rad. See CONTRACT.md for the files."};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print help for every subcommand");

  auto entries = pointcal::app::command_registry();
  std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.order < b.order; });
  std::map<const CLI::App*, std::function<int()>> actions;
  for (const auto& entry : entries) {
    // The factory adds the subcommand; find it by name to bind its action.
    auto action = entry.factory(app);
    actions[app.get_subcommand(entry.name)] = std::move(action);
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    for (const auto& [sub, action] : actions) {
      if (sub->parsed()) return action();
    }
    std::cerr << "pointcal: no command given (see pointcal --help)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "pointcal: error: " << e.what() << "\n";
    return 1;
  }
}
