// pointcal: joint zero-offset calibration with a laser, a camera and PSDs.
#include <algorithm>
#include <exception>
#include <iostream>
#include <map>
#include <string>

#include <glog/logging.h>
#include <opencv2/core/utils/logger.hpp>

#include "pointcal/app/command_registry.hpp"

namespace {

// CONTRACT.md §7: a failure is exactly one line on stderr. A message may
// quote input that spans lines (a YAML scalar, a file name): fold it.
std::string one_line(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else out += c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

// CLI11's own failure message is two lines (the error, then "Run with --help").
std::string one_line_failure(const CLI::App*, const CLI::Error& e) {
  return "pointcal: error: " + one_line(e.what()) + " (see pointcal --help)\n";
}

}  // namespace

int main(int argc, char** argv) {
  // Ceres logs through glog; pointcal reports numerical outcomes itself (a
  // rank-deficient covariance is a result, not an error to print and carry on).
  google::InitGoogleLogging(argv[0]);
  FLAGS_minloglevel = google::GLOG_FATAL;
  // OpenCV's warnings (an unreadable image, say) would be a second line; pointcal reports them itself.
  cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
  CLI::App app{
      "pointcal: recalibrates the joint zero offsets of a serial robot from a wrist laser and camera\n"
      "and a fixture with two PSDs and AprilTags. Units: mm and rad. See CONTRACT.md for the files."};
  app.require_subcommand(1);
  app.set_help_all_flag("--help-all", "Print help for every subcommand");
  app.failure_message(one_line_failure);  // before the subcommands, which copy it

  auto entries = pointcal::app::command_registry();
  std::sort(entries.begin(), entries.end(), [](const auto& a, const auto& b) { return a.order < b.order; });
  std::map<const CLI::App*, std::function<int()>> actions;
  for (const auto& entry : entries) {
    // The factory adds the subcommand; find it by name to bind its action.
    auto action = entry.factory(app);
    actions[app.get_subcommand(entry.name)] = std::move(action);
  }

  // CLI11 calls an unknown first word "A subcommand is required"; name it.
  if (argc >= 2 && argv[1][0] != '-' &&
      std::none_of(entries.begin(), entries.end(), [&](const auto& e) { return e.name == argv[1]; })) {
    std::string names;
    for (const auto& e : entries) names += (names.empty() ? "" : ", ") + e.name;
    std::cerr << "pointcal: error: unknown command '" << one_line(argv[1]) << "' (commands: " << names << ")\n";
    return 2;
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
    std::cerr << "pointcal: error: " << one_line(e.what()) << "\n";
    return 1;
  } catch (...) {
    std::cerr << "pointcal: error: unexpected failure of unknown type\n";
    return 1;
  }
}
