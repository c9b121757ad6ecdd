#include "pointcal/datasets/contact_import.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <string>

#include "pointcal/datasets/file_error.hpp"

namespace pointcal::datasets {
namespace {

std::string trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string::npos) return "";
  return text.substr(first, text.find_last_not_of(" \t\r") - first + 1);
}

// One row "q1,q2,...": exactly `joint_count` finite numbers.
Eigen::VectorXd parse_row(const std::string& line, int joint_count, const std::string& file, int line_number) {
  std::vector<double> values;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    const std::string item = trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start));
    const std::string where = "line " + std::to_string(line_number);
    double value = 0.0;
    const char* begin = item.data() + (!item.empty() && item[0] == '+' ? 1 : 0);
    const auto parsed = std::from_chars(begin, item.data() + item.size(), value);
    if (item.empty() || parsed.ec != std::errc() || parsed.ptr != item.data() + item.size() || !std::isfinite(value)) {
      throw FileError(file, where, "value " + std::to_string(values.size() + 1) + " '" + item +
                                       "' is not a finite number (joint readings in rad)");
    }
    values.push_back(value);
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  if (static_cast<int>(values.size()) != joint_count) {
    throw FileError(file, "line " + std::to_string(line_number),
                    "expected " + std::to_string(joint_count) + " comma-separated joint readings, got " +
                        std::to_string(values.size()));
  }
  return Eigen::Map<Eigen::VectorXd>(values.data(), joint_count);
}

// The socket index k of "hole_<k>.csv", or -1 for any other file name.
int hole_index(const std::filesystem::path& file) {
  const std::string name = file.filename().string();
  const std::string prefix = "hole_", suffix = ".csv";
  if (name.size() <= prefix.size() + suffix.size() || name.rfind(prefix, 0) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0)
    return -1;
  const std::string digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  int k = -1;
  const auto parsed = std::from_chars(digits.data(), digits.data() + digits.size(), k);
  return parsed.ec == std::errc() && parsed.ptr == digits.data() + digits.size() && k >= 0 ? k : -1;
}

// Placement name -> (k -> file), sorted.
std::map<std::string, std::map<int, std::filesystem::path>> find_socket_files(const std::filesystem::path& folder) {
  std::error_code error;
  if (!std::filesystem::is_directory(folder, error))
    throw FileError(folder.string(), "", "not a directory (expected <placement>/hole_<k>.csv inside)");
  std::map<std::string, std::map<int, std::filesystem::path>> placements;
  for (const auto& entry : std::filesystem::directory_iterator(folder)) {
    if (!entry.is_directory()) continue;
    for (const auto& file : std::filesystem::directory_iterator(entry.path())) {
      const int k = hole_index(file.path());
      if (k >= 0 && file.is_regular_file()) placements[entry.path().filename().string()][k] = file.path();
    }
  }
  if (placements.empty())
    throw FileError(folder.string(), "", "no placement found: expected <placement>/hole_<k>.csv files inside");
  return placements;
}

}  // namespace

std::vector<Eigen::VectorXd> read_joint_csv(const std::filesystem::path& file, int joint_count) {
  std::ifstream in(file);
  if (!in) throw FileError(file.string(), "", "cannot open the file for reading");
  std::vector<Eigen::VectorXd> rows;
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    const std::string text = trim(line);
    if (text.empty() || text[0] == '#') continue;
    rows.push_back(parse_row(text, joint_count, file.string(), line_number));
  }
  if (in.bad()) throw FileError(file.string(), "line " + std::to_string(line_number + 1), "read error");
  if (rows.empty()) throw FileError(file.string(), "", "no joint readings in the file");
  return rows;
}

Dataset import_contact_folder(const std::filesystem::path& folder, const kinematics::RobotModel& robot,
                              const ContactImportOptions& options) {
  Dataset dataset;
  dataset.robot = robot;
  if (options.joint_noise_rad) {
    records::HardwareNoise noise;
    noise.joint_rad = *options.joint_noise_rad;
    dataset.noise = noise;
  }
  ContactSetup contact;
  contact.tool_point_tip_mm = options.tool_point_tip_mm;
  contact.tool_tolerance_mm = options.tool_tolerance_mm;
  contact.contact_noise_mm = options.contact_noise_mm;
  int next_id = 0;
  for (const auto& [placement, files] : find_socket_files(folder)) {
    std::string previous;
    for (const auto& [k, file] : files) {
      const std::string socket = placement + "." + std::to_string(k);
      contact.sockets.push_back({socket, placement});
      if (options.socket_distance_mm && !previous.empty())
        contact.distances.push_back({previous, socket, *options.socket_distance_mm});
      previous = socket;
      for (const Eigen::VectorXd& joints : read_joint_csv(file, robot.joint_count())) {
        records::Record record;
        record.id = next_id++;
        record.target = socket;
        record.joints = joints;
        dataset.records.push_back(std::move(record));
      }
    }
  }
  dataset.contact = std::move(contact);
  validate_dataset(dataset, folder / "dataset.yaml");
  return dataset;
}

}  // namespace pointcal::datasets
