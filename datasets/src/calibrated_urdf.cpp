#include "pointcal/datasets/calibrated_urdf.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <Eigen/Geometry>

#include "pointcal/datasets/file_error.hpp"
#include "pointcal/kinematics/transform.hpp"

namespace pointcal::datasets {
namespace {

struct Range {
  std::size_t begin = std::string::npos, end = std::string::npos;  // [begin, end)
};

/// The `<!-- ... -->` comments of the text, so that a commented-out joint is not edited.
std::vector<Range> comments_of(const std::string& text) {
  std::vector<Range> out;
  for (std::size_t at = text.find("<!--"); at != std::string::npos; at = text.find("<!--", at)) {
    const std::size_t close = text.find("-->", at + 4);
    const std::size_t end = close == std::string::npos ? text.size() : close + 3;
    out.push_back({at, end});
    at = end;
  }
  return out;
}

bool in_comment(const std::vector<Range>& comments, std::size_t at) {
  for (const Range& c : comments)
    if (at >= c.begin && at < c.end) return true;
  return false;
}

/// The next `<tag` (followed by space, '/' or '>') at or after `from`, outside comments, before `limit`.
std::size_t find_tag(const std::string& text, const std::string& tag, std::size_t from, std::size_t limit,
                     const std::vector<Range>& comments) {
  const std::string open = "<" + tag;
  for (std::size_t at = text.find(open, from); at != std::string::npos && at < limit; at = text.find(open, at + 1)) {
    const char next = at + open.size() < text.size() ? text[at + open.size()] : '>';
    if ((next == ' ' || next == '\t' || next == '\n' || next == '\r' || next == '/' || next == '>') &&
        !in_comment(comments, at))
      return at;
  }
  return std::string::npos;
}

/// The value of attribute `name` in the start tag `tag_text`, with its position in tag_text.
std::optional<std::pair<std::string, Range>> attribute(const std::string& tag_text, const std::string& name) {
  const std::regex pattern("[\\s]" + name + "\\s*=\\s*(\"([^\"]*)\"|'([^']*)')");
  std::smatch m;
  if (!std::regex_search(tag_text, m, pattern)) return std::nullopt;
  const int group = m[2].matched ? 2 : 3;
  const std::size_t begin = static_cast<std::size_t>(m.position(group));
  return std::pair{m[group].str(), Range{begin, begin + static_cast<std::size_t>(m.length(group))}};
}

/// The joint element named `name`: its start tag and the whole element.
struct JointElement {
  Range start_tag, element;
};

JointElement find_joint(const std::string& text, const std::string& name, const std::vector<Range>& comments,
                        const std::string& file) {
  for (std::size_t at = find_tag(text, "joint", 0, text.size(), comments); at != std::string::npos;
       at = find_tag(text, "joint", at + 1, text.size(), comments)) {
    const std::size_t tag_end = text.find('>', at);
    if (tag_end == std::string::npos) break;
    const auto value = attribute(text.substr(at, tag_end - at), "name");
    if (!value || value->first != name) continue;
    const std::size_t close = text.find("</joint>", tag_end);
    if (text[tag_end - 1] == '/' || close == std::string::npos) return {{at, tag_end + 1}, {at, tag_end + 1}};
    return {{at, tag_end + 1}, {at, close + 8}};
  }
  throw FileError(file, "joint '" + name + "'", "not found in the URDF text");
}

Eigen::Vector3d parse_triple(const std::string& value, const std::string& file, const std::string& where) {
  std::istringstream in(value);
  Eigen::Vector3d v;
  if (!(in >> v.x() >> v.y() >> v.z()) || !v.allFinite()) throw FileError(file, where, "expected three numbers, got '" + value + "'");
  std::string rest;
  if (in >> rest) throw FileError(file, where, "expected three numbers, got '" + value + "'");
  return v;
}

std::string format_triple(const Eigen::Vector3d& v) {
  char buffer[128];
  std::snprintf(buffer, sizeof buffer, "%.17g %.17g %.17g", v.x(), v.y(), v.z());
  return buffer;
}

/// Rewrites (in `text`) the origin of the joint `joint` turned by `offset_rad` about its axis.
void fold_offset(std::string& text, const std::string& file, const kinematics::JointDh& joint, double offset_rad) {
  const std::vector<Range> comments = comments_of(text);
  const JointElement element = find_joint(text, joint.name, comments, file);
  const std::string where = "joint '" + joint.name + "'.origin";
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(offset_rad, joint.axis).toRotationMatrix();
  const std::size_t origin = find_tag(text, "origin", element.start_tag.end, element.element.end, comments);
  if (origin == std::string::npos) {  // URDF default origin: identity
    const std::string added = "<origin xyz=\"0 0 0\" rpy=\"" + format_triple(kinematics::rpy_from_rotation(turn)) + "\"/>";
    text.insert(element.start_tag.end, added);
    return;
  }
  const std::size_t tag_end = text.find('>', origin);
  const std::string tag_text = text.substr(origin, tag_end - origin);
  const auto rpy = attribute(tag_text, "rpy");
  const Eigen::Vector3d rpy_old = rpy ? parse_triple(rpy->first, file, where + ".rpy") : Eigen::Vector3d::Zero();
  if (const auto xyz = attribute(tag_text, "xyz")) parse_triple(xyz->first, file, where + ".xyz");  // must be readable
  const Eigen::Matrix3d R_new = kinematics::rotation_from_rpy(rpy_old) * turn;
  const Eigen::Vector3d rpy_new = kinematics::rpy_from_rotation(R_new);
  if ((kinematics::rotation_from_rpy(rpy_new) - R_new).norm() > 1e-13) throw std::logic_error("calibrated_urdf: rpy round trip lost digits");
  if (rpy) {
    text.replace(origin + rpy->second.begin, rpy->second.end - rpy->second.begin, format_triple(rpy_new));
  } else {
    text.insert(origin + std::string("<origin").size(), " rpy=\"" + format_triple(rpy_new) + "\"");
  }
}

}  // namespace

std::string calibrated_urdf_text(const std::string& urdf_text, const std::string& file,
                                 const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad) {
  if (offsets_rad.size() != robot.joint_count()) {
    throw std::invalid_argument("calibrated_urdf: " + std::to_string(offsets_rad.size()) + " offsets for " +
                                std::to_string(robot.joint_count()) + " joints");
  }
  if (!offsets_rad.allFinite()) throw std::invalid_argument("calibrated_urdf: an offset is not finite");
  std::string text = urdf_text;
  for (int i = 0; i < robot.joint_count(); ++i) {
    const kinematics::JointDh& joint = robot.joints[static_cast<std::size_t>(i)];
    if (joint.name.empty()) throw std::invalid_argument("calibrated_urdf: joint " + std::to_string(i + 1) + " has no name");
    if (offsets_rad[i] != 0.0) fold_offset(text, file, joint, offsets_rad[i]);
  }
  return text;
}

std::string calibrated_urdf_of(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad) {
  if (!robot.urdf) throw std::invalid_argument("calibrated_urdf: robot '" + robot.name + "' was not read from a URDF");
  std::ifstream in(robot.urdf->file, std::ios::binary);
  if (!in) throw FileError(robot.urdf->file, "", "cannot open the URDF file");
  std::ostringstream text;
  text << in.rdbuf();
  return calibrated_urdf_text(text.str(), robot.urdf->file, robot, offsets_rad);
}

}  // namespace pointcal::datasets
