#include "pointcal/datasets/calibrated_urdf.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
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

/// The joint element whose `<child link="...">` is `child`, outside comments:
/// its name and whether it is fixed.
std::pair<std::string, bool> joint_with_child(const std::string& text, const std::string& child,
                                              const std::vector<Range>& comments, const std::string& file) {
  for (std::size_t at = find_tag(text, "joint", 0, text.size(), comments); at != std::string::npos;
       at = find_tag(text, "joint", at + 1, text.size(), comments)) {
    const std::size_t tag_end = text.find('>', at);
    const std::size_t close = tag_end == std::string::npos ? std::string::npos : text.find("</joint>", tag_end);
    if (close == std::string::npos) break;
    const std::size_t child_tag = find_tag(text, "child", tag_end, close, comments);
    if (child_tag == std::string::npos) continue;
    const auto link = attribute(text.substr(child_tag, text.find('>', child_tag) - child_tag), "link");
    const auto name = attribute(text.substr(at, tag_end - at), "name");
    const auto type = attribute(text.substr(at, tag_end - at), "type");
    if (!link || link->first != child || !name) continue;
    return {name->first, type && type->first == "fixed"};
  }
  throw FileError(file, "link '" + child + "'", "no joint has it as its child");
}

/// Adds, before `</robot>`, a fixed joint from `parent` to a new link `child` at `xyz_mm`.
void add_fixed_link(std::string& text, const std::string& file, const std::string& parent, const std::string& child,
                    const Eigen::Vector3d& xyz_mm) {
  const std::size_t end = text.rfind("</robot>");
  if (end == std::string::npos) throw FileError(file, "robot", "no closing </robot> tag");
  text.insert(end, "  <!-- pointcal: the estimated ball centre (the tip link is moved by a joint) -->\n"
                   "  <joint name=\"" + child + "_joint\" type=\"fixed\">\n    <parent link=\"" + parent +
                       "\"/>\n    <child link=\"" + child + "\"/>\n    <origin xyz=\"" + format_triple(xyz_mm / 1000.0) +
                       "\" rpy=\"0 0 0\"/>\n  </joint>\n  <link name=\"" + child + "\"/>\n");
}

/// Rewrites (in `text`) the origin of joint `name`: origin' = origin * P.
/// Only the attributes that change are rewritten: rpy when P turns, xyz when
/// it moves the origin (an absent attribute is added, an absent element added).
void fold_into_origin(std::string& text, const std::string& file, const std::string& name, const Eigen::Isometry3d& P) {
  const std::vector<Range> comments = comments_of(text);
  const JointElement element = find_joint(text, name, comments, file);
  const std::string where = "joint '" + name + "'.origin";
  const bool turns = !P.linear().isIdentity(0.0), moves = !P.translation().isZero(0.0);
  const std::size_t origin = find_tag(text, "origin", element.start_tag.end, element.element.end, comments);
  if (origin == std::string::npos) {  // URDF default origin: identity
    const std::string added = "<origin xyz=\"" + format_triple(P.translation() / 1000.0) + "\" rpy=\"" +
                              format_triple(kinematics::rpy_from_rotation(P.linear())) + "\"/>";
    text.insert(element.start_tag.end, added);
    return;
  }
  const std::size_t tag_end = text.find('>', origin);
  const std::string tag_text = text.substr(origin, tag_end - origin);
  const auto rpy = attribute(tag_text, "rpy");
  const auto xyz = attribute(tag_text, "xyz");
  const Eigen::Vector3d rpy_old = rpy ? parse_triple(rpy->first, file, where + ".rpy") : Eigen::Vector3d::Zero();
  const Eigen::Vector3d xyz_old = xyz ? parse_triple(xyz->first, file, where + ".xyz") : Eigen::Vector3d::Zero();
  const Eigen::Matrix3d R_old = kinematics::rotation_from_rpy(rpy_old);
  const Eigen::Matrix3d R_new = R_old * P.linear();
  const Eigen::Vector3d rpy_new = kinematics::rpy_from_rotation(R_new);
  if ((kinematics::rotation_from_rpy(rpy_new) - R_new).norm() > 1e-13) throw std::logic_error("calibrated_urdf: rpy round trip lost digits");
  const Eigen::Vector3d xyz_new = xyz_old + R_old * P.translation() / 1000.0;  // URDF metres, pointcal mm
  // Rewrite the later attribute first so that the earlier one's position holds.
  struct Edit {
    std::optional<std::pair<std::string, Range>> attribute;
    const char* key;
    std::string value;
    bool wanted;
  };
  std::vector<Edit> edits{{rpy, "rpy", format_triple(rpy_new), turns}, {xyz, "xyz", format_triple(xyz_new), moves}};
  std::sort(edits.begin(), edits.end(), [](const Edit& a, const Edit& b) {
    return (a.attribute ? a.attribute->second.begin : 0) > (b.attribute ? b.attribute->second.begin : 0);
  });
  for (const Edit& e : edits) {
    if (!e.wanted) continue;
    if (e.attribute) {
      text.replace(origin + e.attribute->second.begin, e.attribute->second.end - e.attribute->second.begin, e.value);
    } else {
      text.insert(origin + std::string("<origin").size(), std::string(" ") + e.key + "=\"" + e.value + "\"");
    }
  }
}

}  // namespace

std::string calibrated_urdf_text(const std::string& urdf_text, const std::string& file,
                                 const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad) {
  return calibrated_urdf_text(urdf_text, file, robot, offsets_rad, {}, std::nullopt);
}

std::string calibrated_urdf_text(const std::string& urdf_text, const std::string& file,
                                 const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad,
                                 const std::vector<Eigen::Isometry3d>& origin_corrections,
                                 const std::optional<Eigen::Vector3d>& tool_point_tip_mm) {
  if (offsets_rad.size() != robot.joint_count()) {
    throw std::invalid_argument("calibrated_urdf: " + std::to_string(offsets_rad.size()) + " offsets for " +
                                std::to_string(robot.joint_count()) + " joints");
  }
  if (!offsets_rad.allFinite()) throw std::invalid_argument("calibrated_urdf: an offset is not finite");
  if (!origin_corrections.empty() && static_cast<int>(origin_corrections.size()) != robot.joint_count())
    throw std::invalid_argument("calibrated_urdf: expected one origin correction per joint");
  for (const Eigen::Isometry3d& E : origin_corrections)
    if (!E.matrix().allFinite()) throw std::invalid_argument("calibrated_urdf: an origin correction is not finite");
  if (tool_point_tip_mm && !tool_point_tip_mm->allFinite()) throw std::invalid_argument("calibrated_urdf: the tool point is not finite");
  std::string text = urdf_text;
  for (int i = 0; i < robot.joint_count(); ++i) {
    const kinematics::JointDh& joint = robot.joints[static_cast<std::size_t>(i)];
    if (joint.name.empty()) throw std::invalid_argument("calibrated_urdf: joint " + std::to_string(i + 1) + " has no name");
    Eigen::Isometry3d P = origin_corrections.empty() ? Eigen::Isometry3d::Identity() : origin_corrections[static_cast<std::size_t>(i)];
    if (offsets_rad[i] != 0.0) P.linear() = P.linear() * Eigen::AngleAxisd(offsets_rad[i], joint.axis).toRotationMatrix();
    if (!P.matrix().isIdentity(0.0)) fold_into_origin(text, file, joint.name, P);
  }
  if (tool_point_tip_mm && !tool_point_tip_mm->isZero(0.0)) {
    if (!robot.urdf) throw std::invalid_argument("calibrated_urdf: the robot was not read from a URDF (no tip link)");
    Eigen::Isometry3d shift = Eigen::Isometry3d::Identity();
    shift.translation() = *tool_point_tip_mm;
    const auto [joint, fixed] = joint_with_child(text, robot.urdf->tip_link, comments_of(text), file);
    if (fixed) {
      fold_into_origin(text, file, joint, shift);
    } else {
      add_fixed_link(text, file, robot.urdf->tip_link, ball_link_name(robot), *tool_point_tip_mm);
    }
  }
  return text;
}

std::string calibrated_urdf_of(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad,
                               const std::vector<Eigen::Isometry3d>& origin_corrections,
                               const std::optional<Eigen::Vector3d>& tool_point_tip_mm) {
  if (!robot.urdf) throw std::invalid_argument("calibrated_urdf: robot '" + robot.name + "' was not read from a URDF");
  std::ifstream in(robot.urdf->file, std::ios::binary);
  if (!in) throw FileError(robot.urdf->file, "", "cannot open the URDF file");
  std::ostringstream text;
  text << in.rdbuf();
  return calibrated_urdf_text(text.str(), robot.urdf->file, robot, offsets_rad, origin_corrections, tool_point_tip_mm);
}

std::string calibrated_urdf_of(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad) {
  return calibrated_urdf_of(robot, offsets_rad, {}, std::nullopt);
}

std::string ball_link_name(const kinematics::RobotModel& robot) {
  return robot.urdf ? robot.urdf->tip_link + "_ball" : std::string("flange");
}

}  // namespace pointcal::datasets
