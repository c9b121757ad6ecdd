#include "pointcal/datasets/yaml_scalars.hpp"

#include <cctype>
#include <charconv>
#include <cmath>
#include <set>
#include <stdexcept>

namespace pointcal::datasets {

std::string yaml_double(double value) {
  if (!std::isfinite(value)) throw std::invalid_argument("refusing to write a non-finite number (NaN or infinity)");
  char buffer[64];
  // Shortest round trip; to_chars picks fixed or scientific, whichever is
  // shorter, and writes the exponent as printf does (e+20, e-04: signed).
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  std::string text(buffer, result.ptr);
  const std::size_t e = text.find('e');
  const std::string mantissa = text.substr(0, e);
  if (mantissa.find('.') != std::string::npos) return text;
  // YAML 1.1 floats need a '.' (and a signed exponent, which to_chars gives).
  return mantissa + ".0" + (e == std::string::npos ? "" : text.substr(e));
}

bool yaml_string_needs_quotes(const std::string& text) {
  if (text.empty()) return true;
  // Null and boolean words of YAML 1.2's core schema and of YAML 1.1
  // (PyYAML's resolver: y and n alone are strings there).
  static const std::set<std::string> words{"~",    "null", "Null",  "NULL",  "true", "True", "TRUE", "false",
                                           "False", "FALSE", "yes",  "Yes",   "YES",  "no",   "No",   "NO",
                                           "on",    "On",    "ON",   "off",   "Off",  "OFF",  "y",    "Y",
                                           "n",     "N",     "=",    "<<"};
  if (words.count(text)) return true;
  // Anything that could be a number of either schema (int, float, hex, octal,
  // binary, 1.1's sexagesimal 1:30 and 1_000, .inf, .nan) or a YAML 1.1
  // timestamp starts with a digit, a sign or a '.': quote it.
  const char c = text.front();
  return std::isdigit(static_cast<unsigned char>(c)) || c == '+' || c == '-' || c == '.';
}

YAML::Node yaml_double_node(double value) { return YAML::Node(yaml_double(value)); }

YAML::Node yaml_string_node(const std::string& text) {
  YAML::Node node(text);
  node.SetTag("!");
  return node;
}

void emit_node(YAML::Emitter& out, const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Scalar:
      if (node.Tag() == "!" && yaml_string_needs_quotes(node.Scalar())) {
        out << YAML::DoubleQuoted << node.Scalar();
      } else {
        out << node.Scalar();
      }
      return;
    case YAML::NodeType::Sequence:
      if (node.Style() == YAML::EmitterStyle::Flow || node.size() == 0) out << YAML::Flow;
      out << YAML::BeginSeq;
      for (const YAML::Node& element : node) emit_node(out, element);
      out << YAML::EndSeq;
      return;
    case YAML::NodeType::Map:
      if (node.Style() == YAML::EmitterStyle::Flow || node.size() == 0) out << YAML::Flow;
      out << YAML::BeginMap;
      for (auto it = node.begin(); it != node.end(); ++it) {
        out << YAML::Key;
        emit_node(out, it->first);
        out << YAML::Value;
        emit_node(out, it->second);
      }
      out << YAML::EndMap;
      return;
    default:
      out << YAML::Null;
      return;
  }
}

}  // namespace pointcal::datasets
