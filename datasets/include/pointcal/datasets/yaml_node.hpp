#pragma once
/// Path-tracked, validating access to a YAML (or JSON) document: every value
/// read through a YamlNode knows its file and key path, so every error names
/// both (CONTRACT.md §1). Unknown keys are simply never looked at.

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <yaml-cpp/yaml.h>

namespace pointcal::datasets {

class YamlNode {
 public:
  /// Parses a file. Missing or unreadable file, or malformed YAML (with line
  /// and column), -> FileError naming the file.
  static YamlNode load_file(const std::filesystem::path& path);
  /// Parses text; `name` stands for the file in error messages.
  static YamlNode from_string(const std::string& text, const std::string& name);

  /// Wraps an existing node (for documents built in memory).
  YamlNode(YAML::Node node, std::string file, std::string path);
  YamlNode(const YamlNode& other);
  YamlNode& operator=(const YamlNode& other);  // rebinds; never writes into the tree (yaml-cpp's Node::operator= would)

  const std::string& file() const { return file_; }
  /// The key path from the document root, e.g. "robot.joints[2].d"; empty at the root.
  const std::string& path() const { return path_; }
  const YAML::Node& node() const { return node_; }

  bool is_map() const;
  bool is_sequence() const;
  bool is_null() const;

  /// True when this is a map holding `key` (a null value counts as present).
  bool has(const std::string& key) const;
  /// A required child: not a map -> "expected a map"; absent -> "missing required key".
  YamlNode operator[](const std::string& key) const;
  /// An optional child: std::nullopt when absent or null. Not a map -> error.
  std::optional<YamlNode> optional(const std::string& key) const;
  /// Number of elements of a sequence or entries of a map; otherwise an error.
  std::size_t size() const;
  /// Element i of a sequence; its path gets "[i]".
  YamlNode at(std::size_t i) const;
  /// All elements of a sequence (error unless a sequence).
  std::vector<YamlNode> elements() const;
  /// All (key, value) entries of a map, in document order (error unless a map).
  std::vector<std::pair<std::string, YamlNode>> entries() const;
  /// The same node with `suffix` appended to its path, e.g. " (id 7)" for messages.
  YamlNode labelled(const std::string& suffix) const;

  /// A finite number (.nan and .inf -> "expected a finite number").
  double as_double() const;
  /// An integer (1.5 or 1e3 -> error).
  int as_int() const;
  /// A scalar as written (null, maps and sequences -> error).
  std::string as_string() const;
  /// true/false (also YAML 1.1 yes/no/on/off).
  bool as_bool() const;
  /// A sequence of finite numbers; with `expected_size`, any other length ->
  /// "expected N values, got M".
  Eigen::VectorXd as_doubles(std::optional<std::size_t> expected_size = std::nullopt) const;
  Eigen::Vector3d as_vector3() const;
  Eigen::Vector2d as_vector2() const;

  /// Throws FileError(file, path, what_was_expected + " (line L, column C)").
  [[noreturn]] void fail(const std::string& what_was_expected) const;

 private:
  YAML::Node node_;
  std::string file_;
  std::string path_;
};

}  // namespace pointcal::datasets
