#include "pointcal/solver/parameters.hpp"

#include <stdexcept>

#include "pointcal/solver/link_errors.hpp"

namespace pointcal::solver {
namespace {

const char* const kAxes[3] = {"x", "y", "z"};
const char* const kPsdComponents[4] = {"centre_x_mm", "centre_y_mm", "tilt_x_rad", "tilt_y_rad"};
const char* const kLaserComponents[4] = {"origin_e1_mm", "origin_e2_mm", "tilt_e1_rad", "tilt_e2_rad"};

void check_component(const ParameterId& id, int count) {
  if (id.component < 0 || id.component >= count)
    throw std::out_of_range("parameter_label: component " + std::to_string(id.component) + " of a kind that has " +
                            std::to_string(count));
}

std::string pose_label(const char* pose, bool rotation, const ParameterId& id) {
  check_component(id, 3);
  return std::string(pose) + (rotation ? ".rot_" : ".") + kAxes[id.component] + (rotation ? "_rad" : "_mm");
}

}  // namespace

std::string offset_label(int joint) { return "delta_" + std::to_string(joint + 1); }

std::string parameter_label(const ParameterId& id, const kinematics::Fixture& fixture) {
  switch (id.kind) {
    case ParameterKind::unknown:
      break;
    case ParameterKind::joint_offset:
      return offset_label(id.index);
    case ParameterKind::fixture_rotation:
    case ParameterKind::fixture_translation:
      return pose_label("T_base_fixture", id.kind == ParameterKind::fixture_rotation, id);
    case ParameterKind::fixture_2_rotation:
    case ParameterKind::fixture_2_translation:
      return pose_label("T_base_fixture_2", id.kind == ParameterKind::fixture_2_rotation, id);
    case ParameterKind::psd_deviation:
      check_component(id, 4);
      return fixture.psds.at(static_cast<std::size_t>(id.index)).id + "." + kPsdComponents[id.component];
    case ParameterKind::laser_deviation:
      check_component(id, 4);
      return std::string("laser.") + kLaserComponents[id.component];
    case ParameterKind::origin_error:
      check_component(id, kLinkComponents);
      return link_parameter_name(id.index, id.component);
  }
  throw std::out_of_range("parameter_label: a parameter without its kind (ParameterId not set)");
}

bool is_length(const ParameterId& id) {
  switch (id.kind) {
    case ParameterKind::fixture_translation:
    case ParameterKind::fixture_2_translation:
      return true;
    case ParameterKind::psd_deviation:
    case ParameterKind::laser_deviation:
      return id.component < 2;
    case ParameterKind::origin_error:
      return id.component < 3;
    default:
      return false;
  }
}

}  // namespace pointcal::solver
