#pragma once
/// The one scalar format of every YAML document pointcal writes (files and
/// command output), so that YAML 1.2 readers (yaml-cpp) and YAML 1.1 readers
/// (PyYAML, the ROS tools) read the same values (CONTRACT.md §1):
///
/// - a double is written with the fewest digits that read back to the same
///   double (std::to_chars), always with a '.' in the mantissa: `0.0002` stays,
///   `2e-04` becomes `2.0e-04`, `0` becomes `0.0`, `1e+20` becomes `1.0e+20`.
///   A double is never written as an integer, so a float key always reads as
///   a float (in PyYAML too, where `0` would be an int and `-0` would lose
///   its sign). NaN and infinities are never written: std::invalid_argument.
/// - integer keys are written by the emitter as integers (`24`).
/// - a string is quoted when, written plain, either kind of reader would take
///   it for something else (null, a boolean such as YAML 1.1's `on`/`no`, a
///   number, a YAML 1.1 sexagesimal, octal, hex or timestamp).

#include <string>

#include <yaml-cpp/yaml.h>

namespace pointcal::datasets {

/// `value` in the format above; non-finite -> std::invalid_argument.
std::string yaml_double(double value);

/// True when `text`, written as a plain (unquoted) scalar, would be read by
/// yaml-cpp's core schema or by a YAML 1.1 resolver as anything but this
/// string.
bool yaml_string_needs_quotes(const std::string& text);

/// A scalar node holding yaml_double(value), for documents built as YAML::Node
/// (yaml-cpp's own conversion of a double is not this format).
YAML::Node yaml_double_node(double value);

/// A scalar node holding a string, tagged "!" (non-plain) so that emit_node
/// writes it as a string, quoted where yaml_string_needs_quotes says so.
YAML::Node yaml_string_node(const std::string& text);

/// Writes a node built in memory (or read from a file) through this format:
/// a scalar tagged "!" (yaml_string_node, or quoted in the file it was read
/// from) as a string, quoted where needed; any other scalar as its text
/// (numbers from yaml_double_node, integers, true/false); null as `null`.
/// Maps and sequences keep their flow or block style.
void emit_node(YAML::Emitter& out, const YAML::Node& node);

}  // namespace pointcal::datasets
