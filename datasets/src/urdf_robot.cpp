#include "pointcal/datasets/urdf_robot.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <vector>

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include "pointcal/datasets/file_error.hpp"

namespace pointcal::datasets {
namespace {

constexpr double kMmPerMetre = 1000.0;
constexpr double kPi = 3.141592653589793;

/// Collects urdfdom's console_bridge messages during one parse, so that its
/// diagnosis goes into our one error line instead of onto stderr.
class CapturedLog : public console_bridge::OutputHandler {
 public:
  CapturedLog() {
    previous_ = console_bridge::getOutputHandler();
    console_bridge::useOutputHandler(this);
  }
  ~CapturedLog() override { console_bridge::useOutputHandler(previous_); }
  CapturedLog(const CapturedLog&) = delete;
  CapturedLog& operator=(const CapturedLog&) = delete;

  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR && first_error_.empty()) first_error_ = text;
  }
  const std::string& first_error() const { return first_error_; }

 private:
  console_bridge::OutputHandler* previous_ = nullptr;
  std::string first_error_;
};

bool has_xacro_left(const std::string& text) {
  return text.find("<xacro:") != std::string::npos || text.find("xmlns:xacro") != std::string::npos ||
         text.find("${") != std::string::npos || text.find("$(") != std::string::npos;
}

Eigen::Isometry3d to_isometry_mm(const urdf::Pose& pose) {
  double x, y, z, w;
  pose.rotation.getQuaternion(x, y, z, w);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  T.translation() = kMmPerMetre * Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return T;
}

const char* type_name(int type) {
  switch (type) {
    case urdf::Joint::REVOLUTE: return "revolute";
    case urdf::Joint::CONTINUOUS: return "continuous";
    case urdf::Joint::PRISMATIC: return "prismatic";
    case urdf::Joint::FLOATING: return "floating";
    case urdf::Joint::PLANAR: return "planar";
    case urdf::Joint::FIXED: return "fixed";
    default: return "unknown";
  }
}

/// The joints from base_link down to tip_link, base first.
std::vector<urdf::JointConstSharedPtr> chain_joints(const urdf::ModelInterface& model, const std::string& file,
                                                    const std::string& base_link, const std::string& tip_link) {
  if (!model.getLink(base_link)) throw FileError(file, "link '" + base_link + "'", "base_link not in the URDF");
  urdf::LinkConstSharedPtr link = model.getLink(tip_link);
  if (!link) throw FileError(file, "link '" + tip_link + "'", "tip_link not in the URDF");
  std::vector<urdf::JointConstSharedPtr> joints;
  while (link->name != base_link) {
    if (!link->parent_joint) {
      throw FileError(file, "link '" + tip_link + "'",
                      "tip_link is not below base_link '" + base_link + "' (the chain reaches the root '" +
                          link->name + "')");
    }
    joints.push_back(link->parent_joint);
    link = model.getLink(link->parent_joint->parent_link_name);
  }
  return {joints.rbegin(), joints.rend()};
}

/// One moving joint: its origin after the fixed transforms `pending`, axis and limits.
kinematics::JointDh moving_joint(const urdf::Joint& joint, const Eigen::Isometry3d& pending, const std::string& file) {
  const std::string where = "joint '" + joint.name + "'";
  kinematics::JointDh out;
  out.name = joint.name;
  const Eigen::Isometry3d T_origin = pending * to_isometry_mm(joint.parent_to_joint_origin_transform);
  out.origin_rotation = T_origin.linear();
  out.origin_translation_mm = T_origin.translation();
  const Eigen::Vector3d axis(joint.axis.x, joint.axis.y, joint.axis.z);
  if (!axis.allFinite() || axis.norm() < 1e-9) throw FileError(file, where, "expected a non-zero <axis xyz>");
  out.axis = axis.normalized();
  if (joint.type == urdf::Joint::CONTINUOUS) {
    out.min_rad = -kPi;
    out.max_rad = kPi;
    return out;
  }
  if (!joint.limits) throw FileError(file, where, "a revolute joint needs <limit lower upper>");
  out.min_rad = joint.limits->lower;
  out.max_rad = joint.limits->upper;
  if (!std::isfinite(out.min_rad) || !std::isfinite(out.max_rad) || out.min_rad >= out.max_rad) {
    throw FileError(file, where + ".limit",
                    "expected finite lower < upper (rad), got lower " + std::to_string(out.min_rad) + ", upper " +
                        std::to_string(out.max_rad));
  }
  return out;
}

kinematics::RobotModel build_model(const std::vector<urdf::JointConstSharedPtr>& joints, const std::string& file,
                                   const std::string& base_link, const std::string& tip_link) {
  kinematics::RobotModel robot;
  robot.convention = kinematics::DhConvention::general;
  Eigen::Isometry3d pending = Eigen::Isometry3d::Identity();  // fixed transforms since the last moving joint
  for (const urdf::JointConstSharedPtr& joint : joints) {
    if (joint->type == urdf::Joint::FIXED) {
      pending = pending * to_isometry_mm(joint->parent_to_joint_origin_transform);
    } else if (joint->type == urdf::Joint::REVOLUTE || joint->type == urdf::Joint::CONTINUOUS) {
      if (robot.joints.empty()) {
        robot.T_base_link0 = pending;
        pending = Eigen::Isometry3d::Identity();
      }
      robot.joints.push_back(moving_joint(*joint, pending, file));
      pending = Eigen::Isometry3d::Identity();
    } else {
      throw FileError(file, "joint '" + joint->name + "'",
                      std::string("is ") + type_name(joint->type) + " on the chain from '" + base_link + "' to '" +
                          tip_link + "'; pointcal's chains hold revolute, continuous and fixed joints only");
    }
  }
  if (robot.joints.empty()) {
    throw FileError(file, "link '" + tip_link + "'",
                    "no revolute or continuous joint between '" + base_link + "' and '" + tip_link + "'");
  }
  robot.T_linkN_flange = pending;
  return robot;
}

}  // namespace

kinematics::RobotModel read_urdf_robot_text(const std::string& urdf_text, const std::string& file,
                                            const std::string& base_link, const std::string& tip_link,
                                            const std::string& name) {
  if (has_xacro_left(urdf_text)) {
    throw FileError(file, "", "holds xacro macros; run xacro first (xacro FILE.xacro > robot.urdf) and name its output");
  }
  if (tip_link.empty()) throw FileError(file, "", "no tip_link given");
  urdf::ModelInterfaceSharedPtr model;
  std::string diagnosis;
  {
    CapturedLog log;
    model = urdf::parseURDF(urdf_text);
    diagnosis = log.first_error();
  }
  if (!model) throw FileError(file, "", "not a valid URDF" + (diagnosis.empty() ? "" : " (" + diagnosis + ")"));
  const std::string base = base_link.empty() ? model->getRoot()->name : base_link;
  kinematics::RobotModel robot = build_model(chain_joints(*model, file, base, tip_link), file, base, tip_link);
  robot.name = name.empty() ? model->getName() : name;
  robot.urdf = kinematics::UrdfSource{file, base, tip_link};
  try {
    robot.validate();
  } catch (const std::invalid_argument& e) {
    throw FileError(file, "", e.what());
  }
  return robot;
}

kinematics::RobotModel read_urdf_robot(const std::filesystem::path& urdf_file, const std::string& base_link,
                                       const std::string& tip_link, const std::string& name) {
  const std::string file = urdf_file.string();
  if (urdf_file.extension() == ".xacro") {
    throw FileError(file, "", "is a xacro file; run xacro first (xacro " + file + " > robot.urdf) and name its output");
  }
  std::ifstream in(urdf_file, std::ios::binary);
  if (!in) throw FileError(file, "", "cannot open the URDF file");
  std::ostringstream text;
  text << in.rdbuf();
  std::error_code ec;
  const std::filesystem::path absolute = std::filesystem::absolute(urdf_file, ec);
  return read_urdf_robot_text(text.str(), ec ? file : absolute.lexically_normal().string(), base_link, tip_link, name);
}

}  // namespace pointcal::datasets
