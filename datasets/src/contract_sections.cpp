#include "pointcal/datasets/contract_sections.hpp"

#include <charconv>
#include <filesystem>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>

#include "pointcal/datasets/camera_forms.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/yaml_scalars.hpp"
#include "pointcal/datasets/urdf_robot.hpp"

namespace pointcal::datasets {
namespace {

constexpr double kUnitTolerance = 1e-6;  // CONTRACT.md §1: quaternion norm; §3: beam direction

std::string format_number(double value) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

double read_positive(const YamlNode& node) {
  const double value = node.as_double();
  if (!(value > 0.0)) node.fail("expected a positive number, got " + format_number(value));
  return value;
}

double read_non_negative(const YamlNode& node) {
  const double value = node.as_double();
  if (value < 0.0) node.fail("expected a number >= 0, got " + format_number(value));
  return value;
}

kinematics::MountTolerance read_tolerance(const YamlNode& node) {
  kinematics::MountTolerance tolerance;
  tolerance.position_mm = read_non_negative(node["position_mm"]);
  tolerance.angle_rad = read_non_negative(node["angle_rad"]);
  return tolerance;
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& item : items) out += (out.empty() ? "" : ", ") + item;
  return out.empty() ? "none" : out;
}

void emit_tolerance(YAML::Emitter& out, const kinematics::MountTolerance& tolerance) {
  out << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "position_mm" << YAML::Value;
  emit_double(out, tolerance.position_mm);
  out << YAML::Key << "angle_rad" << YAML::Value;
  emit_double(out, tolerance.angle_rad);
  out << YAML::EndMap;
}

void emit_key_double(YAML::Emitter& out, const char* key, double value) {
  out << YAML::Key << key << YAML::Value;
  emit_double(out, value);
}

/// §2b: {urdf: FILE (relative to the file holding the section), base_link, tip_link, name}.
kinematics::RobotModel read_robot_urdf_form(const YamlNode& node) {
  const YamlNode file_node = node["urdf"];
  std::filesystem::path urdf_file = file_node.as_string();
  if (urdf_file.is_relative()) urdf_file = std::filesystem::path(node.file()).parent_path() / urdf_file;
  const std::string base_link = node.optional("base_link") ? node["base_link"].as_string() : std::string();
  const std::string tip_link = node["tip_link"].as_string();
  const std::string name = node.optional("name") ? node["name"].as_string() : std::string();
  try {
    return read_urdf_robot(urdf_file, base_link, tip_link, name);
  } catch (const FileError& e) {
    file_node.fail(e.what());
  }
}

/// The URDF form back, the file as an absolute path (the emitter does not know where its output goes).
void emit_robot_urdf_form(YAML::Emitter& out, const kinematics::RobotModel& robot) {
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value;
  emit_string(out, robot.name);
  out << YAML::Key << "urdf" << YAML::Value;
  emit_string(out, robot.urdf->file);
  out << YAML::Key << "base_link" << YAML::Value;
  emit_string(out, robot.urdf->base_link);
  out << YAML::Key << "tip_link" << YAML::Value;
  emit_string(out, robot.urdf->tip_link);
  out << YAML::EndMap;
}

}  // namespace

Eigen::Isometry3d read_transform(const YamlNode& node) {
  const Eigen::Vector3d translation = node["translation"].as_vector3();
  const YamlNode quat_node = node["quat_wxyz"];
  const Eigen::VectorXd wxyz = quat_node.as_doubles(4);
  const double norm = wxyz.norm();
  if (std::abs(norm - 1.0) > kUnitTolerance) {
    quat_node.fail("expected a unit quaternion [w, x, y, z] (norm within 1e-6 of 1), got norm " + format_number(norm));
  }
  // Within the tolerance (values written with 7 digits, say) normalise so the
  // rotation matrix is orthonormal to the last bit.
  const Eigen::Quaterniond q = Eigen::Quaterniond(wxyz[0], wxyz[1], wxyz[2], wxyz[3]).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.toRotationMatrix();
  T.translation() = translation;
  return T;
}

kinematics::RobotModel read_robot(const YamlNode& node) {
  if (node.has("urdf")) return read_robot_urdf_form(node);
  kinematics::RobotModel robot;
  if (auto name = node.optional("name")) robot.name = name->as_string();
  const YamlNode convention = node["convention"];
  const std::string text = convention.as_string();
  if (text == "dh") {
    robot.convention = kinematics::DhConvention::standard;
  } else if (text == "mdh") {
    robot.convention = kinematics::DhConvention::modified;
  } else {
    convention.fail("expected dh or mdh, got '" + text + "'");
  }
  const YamlNode joints = node["joints"];
  if (!joints.is_sequence() || joints.size() == 0) joints.fail("expected a non-empty list of joints");
  for (const YamlNode& j : joints.elements()) {
    kinematics::JointDh joint;
    joint.d_mm = j["d"].as_double();
    joint.a_mm = j["a"].as_double();
    joint.alpha_rad = j["alpha"].as_double();
    joint.theta_offset_rad = j["theta_offset"].as_double();
    joint.min_rad = j["min"].as_double();
    joint.max_rad = j["max"].as_double();
    if (joint.min_rad > joint.max_rad) {
      j.fail("expected min <= max, got min " + format_number(joint.min_rad) + " > max " + format_number(joint.max_rad));
    }
    robot.joints.push_back(joint);
  }
  if (auto T = node.optional("T_base_link0")) robot.T_base_link0 = read_transform(*T);
  if (auto T = node.optional("T_linkN_flange")) robot.T_linkN_flange = read_transform(*T);
  try {
    robot.validate();
  } catch (const std::invalid_argument& e) {
    node.fail(e.what());
  }
  return robot;
}

double read_laser_colour(const YamlNode& node) {
  static const std::map<std::string, double> named = {{"red", 650.0},   {"orange", 605.0}, {"yellow", 589.0},
                                                      {"green", 532.0}, {"blue", 450.0},   {"violet", 405.0}};
  const std::string text = node.as_string();
  if (const auto it = named.find(text); it != named.end()) return it->second;
  double nm = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), nm);
  if (error != std::errc() || end != text.data() + text.size() || !(nm >= 380.0 && nm <= 780.0))
    node.fail("expected a wavelength in nm from 380 to 780 or one of red, orange, yellow, green, blue, violet, got '" +
              text + "'");
  return nm;
}

kinematics::LaserBeam read_laser(const YamlNode& node) {
  kinematics::LaserBeam laser;
  laser.origin_flange_mm = node["origin"].as_vector3();
  const YamlNode direction = node["direction"];
  laser.direction_flange = direction.as_vector3();
  const double norm = laser.direction_flange.norm();
  if (std::abs(norm - 1.0) > kUnitTolerance) {
    direction.fail("expected a unit vector (norm within 1e-6 of 1), got norm " + format_number(norm));
  }
  if (auto tolerance = node.optional("tolerance")) laser.tolerance = read_tolerance(*tolerance);
  if (auto colour = node.optional("colour")) laser.wavelength_nm = read_laser_colour(*colour);
  return laser;
}

vision::CameraModel read_camera(const YamlNode& node) {
  // Contract 1.1: intrinsics in ROS / OpenCV keys, or in a file of another tool (camera_forms.hpp).
  if (auto other = read_camera_other_form(node)) return *other;
  vision::CameraModel camera;
  for (auto [key, target] : {std::pair{"width", &camera.width_px}, std::pair{"height", &camera.height_px}}) {
    const YamlNode child = node[key];
    *target = child.as_int();
    if (*target <= 0) child.fail("expected a positive number of pixels, got " + std::to_string(*target));
  }
  camera.fx_px = read_positive(node["fx"]);
  camera.fy_px = read_positive(node["fy"]);
  camera.cx_px = node["cx"].as_double();
  camera.cy_px = node["cy"].as_double();
  if (auto distortion = node.optional("distortion")) {
    const Eigen::VectorXd d = distortion->as_doubles(5);
    for (int i = 0; i < 5; ++i) camera.distortion[static_cast<std::size_t>(i)] = d[i];
  }
  if (auto T = node.optional("T_flange_camera")) camera.T_flange_camera = read_transform(*T);
  return camera;
}

kinematics::Fixture read_fixture(const YamlNode& node) {
  kinematics::Fixture fixture;
  if (auto name = node.optional("name")) fixture.name = name->as_string();

  const YamlNode psds = node["psds"];
  if (!psds.is_sequence() || psds.size() == 0) psds.fail("expected a non-empty list of PSDs");
  std::map<std::string, std::string> psd_paths;
  for (const YamlNode& p : psds.elements()) {
    kinematics::Psd psd;
    const YamlNode id = p["id"];
    psd.id = id.as_string();
    if (psd.id.empty()) id.fail("expected a non-empty PSD id");
    if (auto [it, inserted] = psd_paths.emplace(psd.id, p.path()); !inserted) {
      id.fail("duplicate PSD id '" + psd.id + "' (also " + it->second + ")");
    }
    psd.T_fixture_psd = read_transform(p["T_fixture_psd"]);
    const YamlNode size = p["active_size"];
    psd.active_size_mm = size.as_vector2();
    if (!(psd.active_size_mm.minCoeff() > 0.0)) size.fail("expected two positive sizes in mm");
    if (auto reflectance = p.optional("reflectance")) {
      psd.reflectance = reflectance->as_double();
      if (psd.reflectance < 0.0 || psd.reflectance > 1.0) {
        reflectance->fail("expected a fraction in [0, 1], got " + format_number(psd.reflectance));
      }
    }
    if (auto tolerance = p.optional("tolerance")) psd.tolerance = read_tolerance(*tolerance);
    fixture.psds.push_back(psd);
  }

  if (auto tags = node.optional("tags")) {
    std::map<int, std::string> tag_paths;
    for (const YamlNode& t : tags->elements()) {
      kinematics::FixtureTag tag;
      const YamlNode id = t["id"];
      tag.id = id.as_int();
      if (tag.id < 0) id.fail("expected a tag id >= 0, got " + std::to_string(tag.id));
      if (auto [it, inserted] = tag_paths.emplace(tag.id, t.path()); !inserted) {
        id.fail("duplicate tag id " + std::to_string(tag.id) + " (also " + it->second + ")");
      }
      const YamlNode family = t["family"];
      tag.family = family.as_string();
      if (tag.family != "tag36h11") family.fail("expected tag36h11, got '" + tag.family + "'");
      tag.size_mm = read_positive(t["size"]);
      tag.T_fixture_tag = read_transform(t["T_fixture_tag"]);
      fixture.tags.push_back(tag);
    }
  }

  const YamlNode targets = node["targets"];
  if (!targets.is_sequence() || targets.size() == 0) targets.fail("expected a non-empty list of targets");
  std::map<std::string, std::string> target_paths;
  std::vector<std::string> psd_ids;
  for (const auto& psd : fixture.psds) psd_ids.push_back(psd.id);
  for (const YamlNode& t : targets.elements()) {
    kinematics::Target target;
    const YamlNode id = t["id"];
    target.id = id.as_string();
    if (target.id.empty()) id.fail("expected a non-empty target id");
    if (auto [it, inserted] = target_paths.emplace(target.id, t.path()); !inserted) {
      id.fail("duplicate target id '" + target.id + "' (also " + it->second + ")");
    }
    const YamlNode chain = t["chain"];
    if (!chain.is_sequence() || chain.size() == 0) chain.fail("expected a non-empty list of PSD ids");
    for (const YamlNode& link : chain.elements()) {
      const std::string psd_id = link.as_string();
      const int index = fixture.psd_index(psd_id);
      if (index < 0) {
        link.fail("target '" + target.id + "': unknown PSD id '" + psd_id + "' (declared: " + join(psd_ids) + ")");
      }
      if (!target.chain.empty()) {
        const kinematics::Psd& previous = fixture.psds[static_cast<std::size_t>(fixture.psd_index(target.chain.back()))];
        if (previous.id == psd_id) link.fail("target '" + target.id + "': PSD '" + psd_id + "' follows itself");
        // The light reaches the next PSD only as a reflection off the previous one.
        if (!(previous.reflectance > 0.0)) {
          link.fail("target '" + target.id + "': the chain continues after PSD '" + previous.id +
                    "', which reflects nothing (reflectance 0)");
        }
      }
      target.chain.push_back(psd_id);
    }
    fixture.targets.push_back(target);
  }
  return fixture;
}

records::HardwareNoise read_noise(const YamlNode& node) {
  records::HardwareNoise noise;
  noise.joint_rad = read_non_negative(node["joint_rad"]);
  noise.psd_mm = read_non_negative(node["psd_mm"]);
  return noise;
}

void emit_double(YAML::Emitter& out, double value) { out << yaml_double(value); }

void emit_string(YAML::Emitter& out, const std::string& value) {
  // yaml-cpp quotes what cannot be a plain scalar at all; these would be
  // plain but read back as null, a boolean or a number by one reader or another.
  if (yaml_string_needs_quotes(value)) {
    out << YAML::DoubleQuoted << value;
  } else {
    out << value;
  }
}

void emit_doubles(YAML::Emitter& out, const Eigen::VectorXd& values) {
  out << YAML::Flow << YAML::BeginSeq;
  for (Eigen::Index i = 0; i < values.size(); ++i) emit_double(out, values[i]);
  out << YAML::EndSeq;
}

void emit(YAML::Emitter& out, const Eigen::Isometry3d& T_a_b) {
  Eigen::Quaterniond q(T_a_b.rotation());
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  out << YAML::Flow << YAML::BeginMap;
  out << YAML::Key << "translation" << YAML::Value;
  emit_doubles(out, T_a_b.translation());
  out << YAML::Key << "quat_wxyz" << YAML::Value;
  emit_doubles(out, Eigen::Vector4d(q.w(), q.x(), q.y(), q.z()));
  out << YAML::EndMap;
}

void emit(YAML::Emitter& out, const kinematics::RobotModel& robot) {
  if (robot.urdf) {
    emit_robot_urdf_form(out, robot);
    return;
  }
  if (robot.convention == kinematics::DhConvention::general) {  // no URDF behind it: its DH equivalent
    emit(out, kinematics::to_standard_dh(robot));
    return;
  }
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value;
  emit_string(out, robot.name);
  out << YAML::Key << "convention" << YAML::Value
      << (robot.convention == kinematics::DhConvention::standard ? "dh" : "mdh");
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginSeq;
  for (const auto& joint : robot.joints) {
    out << YAML::Flow << YAML::BeginMap;
    emit_key_double(out, "d", joint.d_mm);
    emit_key_double(out, "a", joint.a_mm);
    emit_key_double(out, "alpha", joint.alpha_rad);
    emit_key_double(out, "theta_offset", joint.theta_offset_rad);
    emit_key_double(out, "min", joint.min_rad);
    emit_key_double(out, "max", joint.max_rad);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "T_base_link0" << YAML::Value;
  emit(out, robot.T_base_link0);
  out << YAML::Key << "T_linkN_flange" << YAML::Value;
  emit(out, robot.T_linkN_flange);
  out << YAML::EndMap;
}

void emit(YAML::Emitter& out, const kinematics::LaserBeam& laser) {
  out << YAML::BeginMap;
  out << YAML::Key << "origin" << YAML::Value;
  emit_doubles(out, laser.origin_flange_mm);
  out << YAML::Key << "direction" << YAML::Value;
  emit_doubles(out, laser.direction_flange);
  if (laser.tolerance) {
    out << YAML::Key << "tolerance" << YAML::Value;
    emit_tolerance(out, *laser.tolerance);
  }
  if (laser.wavelength_nm) emit_key_double(out, "colour", *laser.wavelength_nm);
  out << YAML::EndMap;
}

void emit(YAML::Emitter& out, const vision::CameraModel& camera) {
  out << YAML::BeginMap;
  out << YAML::Key << "width" << YAML::Value << camera.width_px;
  out << YAML::Key << "height" << YAML::Value << camera.height_px;
  emit_key_double(out, "fx", camera.fx_px);
  emit_key_double(out, "fy", camera.fy_px);
  emit_key_double(out, "cx", camera.cx_px);
  emit_key_double(out, "cy", camera.cy_px);
  out << YAML::Key << "distortion" << YAML::Value;
  emit_doubles(out, Eigen::Map<const Eigen::Matrix<double, 5, 1>>(camera.distortion.data()));
  out << YAML::Key << "T_flange_camera" << YAML::Value;
  emit(out, camera.T_flange_camera);
  out << YAML::EndMap;
}

void emit(YAML::Emitter& out, const kinematics::Fixture& fixture) {
  out << YAML::BeginMap;
  out << YAML::Key << "name" << YAML::Value;
  emit_string(out, fixture.name);
  out << YAML::Key << "psds" << YAML::Value << YAML::BeginSeq;
  for (const auto& psd : fixture.psds) {
    out << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value;
    emit_string(out, psd.id);
    out << YAML::Key << "T_fixture_psd" << YAML::Value;
    emit(out, psd.T_fixture_psd);
    out << YAML::Key << "active_size" << YAML::Value;
    emit_doubles(out, psd.active_size_mm);
    emit_key_double(out, "reflectance", psd.reflectance);
    if (psd.tolerance) {
      out << YAML::Key << "tolerance" << YAML::Value;
      emit_tolerance(out, *psd.tolerance);
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "tags" << YAML::Value;
  if (fixture.tags.empty()) out << YAML::Flow;  // "tags: []", not a dangling block
  out << YAML::BeginSeq;
  for (const auto& tag : fixture.tags) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value << tag.id;
    out << YAML::Key << "family" << YAML::Value;
    emit_string(out, tag.family);
    emit_key_double(out, "size", tag.size_mm);
    out << YAML::Key << "T_fixture_tag" << YAML::Value;
    emit(out, tag.T_fixture_tag);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "targets" << YAML::Value << YAML::BeginSeq;
  for (const auto& target : fixture.targets) {
    out << YAML::Flow << YAML::BeginMap;
    out << YAML::Key << "id" << YAML::Value;
    emit_string(out, target.id);
    out << YAML::Key << "chain" << YAML::Value << YAML::Flow << YAML::BeginSeq;
    for (const auto& id : target.chain) emit_string(out, id);
    out << YAML::EndSeq << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::EndMap;
}

void emit(YAML::Emitter& out, const records::HardwareNoise& noise) {
  out << YAML::Flow << YAML::BeginMap;
  emit_key_double(out, "joint_rad", noise.joint_rad);
  emit_key_double(out, "psd_mm", noise.psd_mm);
  out << YAML::EndMap;
}

}  // namespace pointcal::datasets
