#include "pointcal/datasets/export_formats.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "pointcal/datasets/yaml_scalars.hpp"
#include "pointcal/kinematics/transform.hpp"

namespace pointcal::datasets {
namespace {

constexpr double kPi = 3.141592653589793;
constexpr double kDegPerRad = 180.0 / kPi;

std::string joint_name(const kinematics::RobotModel& robot, std::size_t i) {
  const std::string& name = robot.joints[i].name;
  return name.empty() ? "joint_" + std::to_string(i + 1) : name;
}

void emit_double(YAML::Emitter& out, double value) { emit_node(out, yaml_double_node(value == 0.0 ? 0.0 : value)); }

// 17 significant digits: every double reads back as itself.
std::string g17(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.17g", v == 0.0 ? 0.0 : v);  // no "-0"
  return buffer;
}

std::string triple(const Eigen::Vector3d& v) { return g17(v.x()) + " " + g17(v.y()) + " " + g17(v.z()); }

std::string origin_element(const Eigen::Isometry3d& T_mm) {
  return "<origin xyz=\"" + triple(T_mm.translation() / 1000.0) + "\" rpy=\"" +
         triple(kinematics::rpy_from_rotation(T_mm.linear())) + "\"/>";
}

// A string safe inside an XML attribute or comment.
std::string xml_text(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '&') out += "&amp;";
    else if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '"') out += "&quot;";
    else if (c == '-' && !out.empty() && out.back() == '-') out += " -";  // no "--" in a comment
    else out += c;
  }
  return out;
}

// Why a joint was not determined, from the result's identifiability list when it has one.
std::string why_not_determined(const ResultFile& result, std::size_t i) {
  const auto it = result.extra.find("identifiability");
  if (it != result.extra.end() && it->second.IsSequence() && i < it->second.size() && it->second[i].IsScalar())
    return it->second[i].as<std::string>();
  return "not determined by the data";
}

}  // namespace

void check_result_of_robot(const ResultFile& result, const kinematics::RobotModel& robot) {
  const auto n = static_cast<std::size_t>(robot.joint_count());
  if (static_cast<std::size_t>(result.joint_offsets_rad.size()) != n || result.joint_offsets_sigma_rad.size() != n ||
      result.identifiable.size() != n) {
    throw std::invalid_argument("the result has " + std::to_string(result.joint_offsets_rad.size()) +
                                " joint offsets but the robot '" + robot.name + "' has " + std::to_string(n) +
                                " joints: this result is not of this robot");
  }
}

std::string offsets_table_yaml(const ResultFile& result, const kinematics::RobotModel& robot) {
  check_result_of_robot(result, robot);
  YAML::Emitter out;
  out.SetNullFormat(YAML::LowerNull);
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "pointcal-offsets";
  out << YAML::Key << "version" << YAML::Value << 1;
  out << YAML::Key << "robot" << YAML::Value;
  emit_node(out, yaml_string_node(robot.name));
  out << YAML::Key << "sign" << YAML::Value;
  emit_node(out, yaml_string_node("true joint angle = controller reading + offset"));
  out << YAML::Key << "status" << YAML::Value;
  emit_node(out, yaml_string_node(result.status));
  out << YAML::Key << "method" << YAML::Value;
  emit_node(out, yaml_string_node(result.method));
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginSeq;
  for (std::size_t i = 0; i < result.identifiable.size(); ++i) {
    const double offset = result.joint_offsets_rad[static_cast<Eigen::Index>(i)];
    const auto& sigma = result.joint_offsets_sigma_rad[i];
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "joint" << YAML::Value << static_cast<int>(i + 1);
    out << YAML::Key << "name" << YAML::Value;
    emit_node(out, yaml_string_node(joint_name(robot, i)));
    out << YAML::Key << "offset_rad" << YAML::Value;
    emit_double(out, offset);
    out << YAML::Key << "sigma_rad" << YAML::Value;
    if (sigma) emit_double(out, *sigma); else emit_node(out, YAML::Node(YAML::NodeType::Null));
    out << YAML::Key << "offset_deg" << YAML::Value;
    emit_double(out, offset * kDegPerRad);
    out << YAML::Key << "sigma_deg" << YAML::Value;
    if (sigma) emit_double(out, *sigma * kDegPerRad); else emit_node(out, YAML::Node(YAML::NodeType::Null));
    out << YAML::Key << "identifiable" << YAML::Value << static_cast<bool>(result.identifiable[i]);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::string offsets_table_csv(const ResultFile& result, const kinematics::RobotModel& robot) {
  check_result_of_robot(result, robot);
  std::ostringstream out;
  out << "# pointcal joint offsets (" << result.status
      << "): true joint angle = controller reading + offset; empty sigma: not estimated\n";
  out << "joint,name,offset_rad,sigma_rad,offset_deg,sigma_deg,identifiable\n";
  for (std::size_t i = 0; i < result.identifiable.size(); ++i) {
    const double offset = result.joint_offsets_rad[static_cast<Eigen::Index>(i)];
    const auto& sigma = result.joint_offsets_sigma_rad[i];
    std::string name = joint_name(robot, i);
    if (name.find_first_of(",\"\n") != std::string::npos) {  // RFC 4180 quoting
      std::string quoted = "\"";
      for (char c : name) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
      name = quoted + "\"";
    }
    out << i + 1 << ',' << name << ',' << g17(offset) << ',' << (sigma ? g17(*sigma) : "") << ','
        << g17(offset * kDegPerRad) << ',' << (sigma ? g17(*sigma * kDegPerRad) : "") << ','
        << (result.identifiable[i] ? "true" : "false") << '\n';
  }
  return out.str();
}

namespace {

// A general chain (a URDF's, or a whole-model calibration's) as it is: joint
// i's origin O_i = origin_i * Rot(axis_i, theta_offset_i + delta_i) (T_base_link0
// before the first) and its own axis; exact, where z_axis_chain's DH frames
// lose digits on near-parallel axes that a calibration has tilted.
struct UrdfJoints {
  std::vector<Eigen::Isometry3d> origins;
  std::vector<Eigen::Vector3d> axes;
  Eigen::Isometry3d T_last_flange = Eigen::Isometry3d::Identity();
};

UrdfJoints urdf_joints(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad) {
  UrdfJoints out;
  if (robot.convention != kinematics::DhConvention::general) {
    const kinematics::ZAxisChain chain = kinematics::z_axis_chain(robot, offsets_rad);
    out.origins = chain.joint_origins;
    out.axes.assign(chain.joint_origins.size(), Eigen::Vector3d::UnitZ());
    out.T_last_flange = chain.T_last_flange;
    return out;
  }
  if (offsets_rad.size() != robot.joint_count() || !offsets_rad.allFinite())
    throw std::invalid_argument("robot '" + robot.name + "': expected " + std::to_string(robot.joint_count()) +
                                " finite joint offsets, got " + std::to_string(offsets_rad.size()));
  for (std::size_t i = 0; i < robot.joints.size(); ++i) {
    const kinematics::JointDh& j = robot.joints[i];
    Eigen::Isometry3d O = Eigen::Isometry3d::Identity();
    O.translation() = j.origin_translation_mm;
    O.linear() = j.origin_rotation *
                 kinematics::axis_rotation(j.axis, j.theta_offset_rad + offsets_rad[static_cast<Eigen::Index>(i)]);
    out.origins.push_back(i == 0 ? robot.T_base_link0 * O : O);
    out.axes.push_back(j.axis.normalized());
  }
  out.T_last_flange = robot.T_linkN_flange;
  return out;
}

}  // namespace

std::string chain_urdf(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad) {
  const UrdfJoints chain = urdf_joints(robot, offsets_rad);
  std::ostringstream out;
  out << "<?xml version=\"1.0\"?>\n"
      << "<!-- The calibrated chain of '" << xml_text(robot.name) << "', written by pointcal export.\n"
      << "     Every joint zero offset is folded into its joint's origin (sign: true joint angle =\n"
      << "     controller reading + offset), so FK of this file from link 'base' to link 'flange'\n"
      << "     with the controller's raw readings is the calibrated model's. Kinematics only:\n"
      << "     effort and velocity limits are 0 because pointcal does not know them. -->\n"
      << "<robot name=\"" << xml_text(robot.name.empty() ? "pointcal_robot" : robot.name) << "\">\n";
  out << "  <link name=\"base\"/>\n";
  for (int i = 1; i <= robot.joint_count(); ++i) out << "  <link name=\"link_" << i << "\"/>\n";
  out << "  <link name=\"flange\"/>\n";
  for (std::size_t i = 0; i < robot.joints.size(); ++i) {
    const kinematics::JointDh& j = robot.joints[i];
    out << "  <joint name=\"" << xml_text(joint_name(robot, i)) << "\" type=\"revolute\">\n"
        << "    <parent link=\"" << (i == 0 ? std::string("base") : "link_" + std::to_string(i)) << "\"/>\n"
        << "    <child link=\"link_" << i + 1 << "\"/>\n"
        << "    " << origin_element(chain.origins[i]) << "\n"
        << "    <axis xyz=\"" << g17(chain.axes[i].x()) << " " << g17(chain.axes[i].y()) << " " << g17(chain.axes[i].z())
        << "\"/>\n"
        << "    <limit lower=\"" << g17(j.min_rad) << "\" upper=\"" << g17(j.max_rad)
        << "\" effort=\"0\" velocity=\"0\"/>\n"
        << "  </joint>\n";
  }
  out << "  <joint name=\"flange_fixed\" type=\"fixed\">\n"
      << "    <parent link=\"link_" << robot.joint_count() << "\"/>\n"
      << "    <child link=\"flange\"/>\n"
      << "    " << origin_element(chain.T_last_flange) << "\n"
      << "  </joint>\n"
      << "</robot>\n";
  return out.str();
}

Eigen::Isometry3d ur_wrist3_to_tool0() {
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity(), tool0 = Eigen::Isometry3d::Identity();
  flange.linear() = kinematics::rotation_from_rpy({0.0, -kPi / 2, -kPi / 2});  // wrist_3-flange
  tool0.linear() = kinematics::rotation_from_rpy({kPi / 2, 0.0, kPi / 2});     // flange-tool0
  return flange * tool0;
}

std::string ur_kinematics_yaml(const kinematics::RobotModel& robot, const Eigen::VectorXd& offsets_rad,
                               UrBaseFrame base_frame) {
  if (robot.joint_count() != 6)
    throw std::invalid_argument("--format ur: the robot '" + robot.name + "' has " +
                                std::to_string(robot.joint_count()) + " joints; a UR has 6");
  kinematics::ZAxisChain chain = kinematics::z_axis_chain(robot, offsets_rad);
  // base_link_inertia (= the controller's Base) from pointcal's base.
  if (base_frame == UrBaseFrame::base_link) {
    Eigen::Isometry3d turn = Eigen::Isometry3d::Identity();
    turn.linear() = kinematics::rotation_z(kPi);
    chain.joint_origins.front() = turn * chain.joint_origins.front();
  }
  // What is left after wrist_3 must be ur_description's wrist_3_link -> tool0
  // up to a turn about and a shift along z, which commute with Rz(q_6).
  const Eigen::Isometry3d rest = chain.T_last_flange * ur_wrist3_to_tool0().inverse();
  const double tilt = std::acos(std::clamp(rest.linear()(2, 2), -1.0, 1.0));
  const double off_axis_mm = rest.translation().head<2>().norm();
  if (tilt > 1e-9 || off_axis_mm > 1e-6) {
    char text[200];
    std::snprintf(text, sizeof text, "the flange is %.3g mm off the last joint's axis and tilted %.3g rad", off_axis_mm,
                  tilt);
    throw std::invalid_argument("--format ur: pointcal's flange frame is not UR's tool0 (" + std::string(text) +
                                " against it): give the robot with tool0 as its flange (URDF tip_link tool0, or UR's "
                                "DH table)");
  }
  chain.joint_origins.back() = chain.joint_origins.back() * rest;

  static const char* const kParts[6] = {"shoulder", "upper_arm", "forearm", "wrist_1", "wrist_2", "wrist_3"};
  std::ostringstream out;
  out << "# Universal Robots kinematics calibration (the form of ur_description's\n"
      << "# config/<ur_type>/default_kinematics.yaml and of ur_calibration's output),\n"
      << "# written by pointcal export for '" << robot.name << "'.\n"
      << "# Per joint: origin x y z (m) and roll pitch yaw (rad, R = Rz(yaw) Ry(pitch) Rx(roll))\n"
      << "# in the previous link's frame, from base_link_inertia (the controller's Base)\n"
      << "# to wrist_3_link (= tool0). The joint zero offsets are folded into the origins\n"
      << "# (sign: true joint angle = controller reading + offset), so FK with the\n"
      << "# joint angles the robot reports is pointcal's calibrated model.\n"
      << "# The hash is not the controller's: the driver will say the calibration\n"
      << "# differs from the robot's own; that is expected with this file.\n";
  YAML::Emitter yaml;
  yaml << YAML::BeginMap << YAML::Key << "kinematics" << YAML::Value << YAML::BeginMap;
  std::uint64_t hash = 1469598103934665603ULL;  // FNV-1a of the numbers, so two calibrations differ
  for (int i = 0; i < 6; ++i) {
    const Eigen::Isometry3d& O = chain.joint_origins[static_cast<std::size_t>(i)];
    const Eigen::Vector3d xyz = O.translation() / 1000.0;
    const Eigen::Vector3d rpy = kinematics::rpy_from_rotation(O.linear());
    yaml << YAML::Key << kParts[i] << YAML::Value << YAML::BeginMap;
    const double values[6] = {xyz.x(), xyz.y(), xyz.z(), rpy.x(), rpy.y(), rpy.z()};
    static const char* const kKeys[6] = {"x", "y", "z", "roll", "pitch", "yaw"};
    for (int k = 0; k < 6; ++k) {
      const std::string text = yaml_double(values[k] == 0.0 ? 0.0 : values[k]);  // no "-0.0"
      yaml << YAML::Key << kKeys[k] << YAML::Value;
      emit_node(yaml, YAML::Node(text));  // what yaml_double_node holds
      for (char c : text) hash = (hash ^ static_cast<unsigned char>(c)) * 1099511628211ULL;
    }
    yaml << YAML::EndMap;
  }
  char hash_text[40];
  std::snprintf(hash_text, sizeof hash_text, "calib_pointcal_%016llx", static_cast<unsigned long long>(hash));
  yaml << YAML::Key << "hash" << YAML::Value << hash_text;
  yaml << YAML::EndMap << YAML::EndMap;
  out << yaml.c_str() << "\n";
  return out.str();
}

std::string abb_offsets_text(const ResultFile& result, const kinematics::RobotModel& robot, const std::string& source) {
  check_result_of_robot(result, robot);
  std::ostringstream out;
  char line[64];
  out << "pointcal joint offsets for the controller of '" << robot.name << "'\n"
      << "from " << source << " (method " << result.method << ", " << result.records_used << " records, status "
      << result.status << ")\n\n"
      << "Sign: true arm angle = controller reading + offset. After the correction the\n"
      << "controller must read, at the same physical position, the offset MORE than before.\n\n";
  char cells[96];
  std::snprintf(cells, sizeof cells, "%-5s %-16s %14s %14s", "axis", "joint", "offset [deg]", "1-sigma [deg]");
  out << cells << "   what to do\n";
  for (std::size_t i = 0; i < result.identifiable.size(); ++i) {
    const double offset_deg = result.joint_offsets_rad[static_cast<Eigen::Index>(i)] * kDegPerRad;
    const auto& sigma = result.joint_offsets_sigma_rad[i];
    const std::string name = joint_name(robot, i).substr(0, 16);
    if (!result.identifiable[i] || !sigma) {
      std::snprintf(cells, sizeof cells, "%-5zu %-16s %14s %14s", i + 1, name.c_str(), "-", "-");
      out << cells << "   leave as is: " << why_not_determined(result, i) << "\n";
    } else {
      std::snprintf(cells, sizeof cells, "%-5zu %-16s %+14.5f %14.5f", i + 1, name.c_str(), offset_deg,
                    *sigma * kDegPerRad);
      std::snprintf(line, sizeof line, "   correct by %+.5f deg\n", offset_deg);
      out << cells << line;
    }
  }
  out << "\nHow to enter them (IRC5 / OmniCore): the controller keeps one calibration offset\n"
      << "per axis on the MOTOR side (FlexPendant: Calibration > the mechanical unit >\n"
      << "Calibration parameters > Edit motor calibration offset; or MOC.cfg, MOTOR_CALIB\n"
      << "-cal_offset, in motor radians). For each axis to correct:\n\n"
      << "  new motor offset = old motor offset - (offset [deg] x pi/180) x k\n\n"
      << "where k is the axis' transmission ratio in motor radians per arm radian WITH its\n"
      << "sign (MOC.cfg, TRANSMISSION -transm_joint of that axis). pointcal does not know k:\n"
      << "take it from the robot's configuration, not from a data sheet.\n"
      << "If a new value leaves 0 ... 2 pi, stop: wrapping it moves the axis by one motor\n"
      << "revolution; ask ABB service.\n\n"
      << "Check before production: write down the readings at a pose, apply, restart, jog\n"
      << "back to the same physical pose (a mark or a pointer): each corrected axis must\n"
      << "now read its offset more than before. Then re-teach the work objects and the\n"
      << "tool frame (the axes left as is are absorbed there).\n";
  return out.str();
}

}  // namespace pointcal::datasets
