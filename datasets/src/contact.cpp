#include "pointcal/datasets/contact.hpp"

#include <cmath>
#include <map>

#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"

namespace pointcal::datasets {
namespace {

std::string socket_path(std::size_t index) { return "contact.sockets[" + std::to_string(index) + "]"; }
std::string distance_path(std::size_t index) { return "contact.distances[" + std::to_string(index) + "]"; }

void check_sockets(const ContactSetup& contact, const std::string& file) {
  if (contact.sockets.empty()) throw FileError(file, "contact.sockets", "expected a non-empty list of sockets");
  std::map<std::string, std::size_t> seen;
  for (std::size_t i = 0; i < contact.sockets.size(); ++i) {
    const ContactSocket& socket = contact.sockets[i];
    if (socket.id.empty()) throw FileError(file, socket_path(i) + ".id", "expected a non-empty socket id");
    if (socket.group.empty()) throw FileError(file, socket_path(i) + ".group", "expected a non-empty group name");
    if (auto it = seen.find(socket.id); it != seen.end()) {
      throw FileError(file, socket_path(i) + ".id",
                      "duplicate socket id '" + socket.id + "' (also " + socket_path(it->second) + ")");
    }
    seen.emplace(socket.id, i);
  }
}

void check_distances(const ContactSetup& contact, const std::string& file) {
  for (std::size_t i = 0; i < contact.distances.size(); ++i) {
    const SocketDistance& distance = contact.distances[i];
    for (const auto& [k, id] : {std::pair{0, &distance.socket_a}, std::pair{1, &distance.socket_b}}) {
      if (contact.socket_index(*id) < 0) {
        throw FileError(file, distance_path(i) + ".between[" + std::to_string(k) + "]",
                        "unknown socket id '" + *id + "'");
      }
    }
    if (distance.socket_a == distance.socket_b) {
      throw FileError(file, distance_path(i) + ".between", "expected two different sockets, got '" +
                                                               distance.socket_a + "' twice");
    }
    if (!std::isfinite(distance.distance_mm) || distance.distance_mm <= 0.0) {
      throw FileError(file, distance_path(i) + ".mm", "expected a finite distance > 0 mm");
    }
  }
}

}  // namespace

int ContactSetup::socket_index(const std::string& id) const {
  for (std::size_t i = 0; i < sockets.size(); ++i) {
    if (sockets[i].id == id) return static_cast<int>(i);
  }
  return -1;
}

void validate_contact(const ContactSetup& contact, const std::string& file) {
  if (!contact.tool_point_tip_mm.allFinite()) throw FileError(file, "contact.tool_point", "expected 3 finite numbers");
  if (contact.tool_tolerance_mm && !(std::isfinite(*contact.tool_tolerance_mm) && *contact.tool_tolerance_mm > 0.0)) {
    throw FileError(file, "contact.tool_tolerance_mm", "expected a finite 1-sigma > 0 mm (omit the key for an exact ball centre)");
  }
  if (contact.contact_noise_mm && !(std::isfinite(*contact.contact_noise_mm) && *contact.contact_noise_mm >= 0.0))
    throw FileError(file, "noise.contact_mm", "expected a finite number >= 0");
  check_sockets(contact, file);
  check_distances(contact, file);
}

ContactSetup read_contact(const YamlNode& node) {
  ContactSetup contact;
  contact.tool_point_tip_mm = node["tool_point"].as_vector3();
  if (auto tolerance = node.optional("tool_tolerance_mm")) {
    contact.tool_tolerance_mm = tolerance->as_double();
    if (*contact.tool_tolerance_mm <= 0.0)
      tolerance->fail("expected a 1-sigma > 0 mm (omit the key for an exact ball centre)");
  }
  const YamlNode sockets = node["sockets"];
  if (!sockets.is_sequence() || sockets.size() == 0) sockets.fail("expected a non-empty list of {id, group}");
  for (const YamlNode& socket : sockets.elements()) {
    contact.sockets.push_back({socket["id"].as_string(), socket["group"].as_string()});
  }
  if (auto distances = node.optional("distances")) {
    for (const YamlNode& distance : distances->elements()) {
      const YamlNode between = distance["between"];
      if (!between.is_sequence() || between.size() != 2) between.fail("expected two socket ids");
      contact.distances.push_back({between.at(0).as_string(), between.at(1).as_string(), distance["mm"].as_double()});
    }
  }
  validate_contact(contact, node.file());
  return contact;
}

void read_contact_noise(const YamlNode& node, double& joint_rad, ContactSetup& contact) {
  auto non_negative = [](const YamlNode& value) {
    const double x = value.as_double();
    if (x < 0.0) value.fail("expected a finite number >= 0");
    return x;
  };
  if (auto joint = node.optional("joint_rad")) joint_rad = non_negative(*joint);
  if (auto play = node.optional("contact_mm")) contact.contact_noise_mm = non_negative(*play);
}

void emit_contact_noise(YAML::Emitter& out, std::optional<double> joint_rad, const ContactSetup& contact) {
  out << YAML::Flow << YAML::BeginMap;
  if (joint_rad) {
    out << YAML::Key << "joint_rad" << YAML::Value;
    emit_double(out, *joint_rad);
  }
  if (contact.contact_noise_mm) {
    out << YAML::Key << "contact_mm" << YAML::Value;
    emit_double(out, *contact.contact_noise_mm);
  }
  out << YAML::EndMap;
}

void emit(YAML::Emitter& out, const ContactSetup& contact) {
  out << YAML::BeginMap;
  out << YAML::Key << "tool_point" << YAML::Value;
  emit_doubles(out, contact.tool_point_tip_mm);
  if (contact.tool_tolerance_mm) {
    out << YAML::Key << "tool_tolerance_mm" << YAML::Value;
    emit_double(out, *contact.tool_tolerance_mm);
  }
  out << YAML::Key << "sockets" << YAML::Value << YAML::BeginSeq;
  for (const ContactSocket& socket : contact.sockets) {
    out << YAML::Flow << YAML::BeginMap << YAML::Key << "id" << YAML::Value;
    emit_string(out, socket.id);
    out << YAML::Key << "group" << YAML::Value;
    emit_string(out, socket.group);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  if (!contact.distances.empty()) {
    out << YAML::Key << "distances" << YAML::Value << YAML::BeginSeq;
    for (const SocketDistance& distance : contact.distances) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "between" << YAML::Value << YAML::Flow << YAML::BeginSeq;
      emit_string(out, distance.socket_a);
      emit_string(out, distance.socket_b);
      out << YAML::EndSeq << YAML::Key << "mm" << YAML::Value;
      emit_double(out, distance.distance_mm);
      out << YAML::EndMap;
    }
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;
}

}  // namespace pointcal::datasets
