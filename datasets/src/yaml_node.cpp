#include "pointcal/datasets/yaml_node.hpp"

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "pointcal/datasets/file_error.hpp"

namespace pointcal::datasets {
namespace {

std::string child_path(const std::string& parent, const std::string& key) {
  return parent.empty() ? key : parent + "." + key;
}

std::string type_name(const YAML::Node& node) {
  switch (node.Type()) {
    case YAML::NodeType::Null: return "null";
    case YAML::NodeType::Scalar: return "'" + node.Scalar() + "'";
    case YAML::NodeType::Sequence: return "a sequence";
    case YAML::NodeType::Map: return "a map";
    default: return "nothing";
  }
}

}  // namespace

YamlNode YamlNode::load_file(const std::filesystem::path& path) {
  const std::string file = path.string();
  std::error_code error;
  // An ifstream opens a directory and then reads nothing: say what it is.
  if (std::filesystem::is_directory(path, error)) throw FileError(file, "", "cannot read: is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    const int err = errno;
    throw FileError(file, "", std::string("cannot open: ") + (err ? std::strerror(err) : "unreadable"));
  }
  std::stringstream text;
  text << in.rdbuf();
  if (in.bad()) throw FileError(file, "", "cannot read");
  return from_string(text.str(), file);
}

YamlNode YamlNode::from_string(const std::string& text, const std::string& name) {
  try {
    return YamlNode(YAML::Load(text), name, "");
  } catch (const YAML::Exception& e) {
    // yaml-cpp's marks are 0-based.
    throw FileError(name, "",
                    "malformed YAML at line " + std::to_string(e.mark.line + 1) + ", column " +
                        std::to_string(e.mark.column + 1) + ": " + e.msg);
  }
}

YamlNode::YamlNode(YAML::Node node, std::string file, std::string path)
    : node_(node), file_(std::move(file)), path_(std::move(path)) {}

YamlNode::YamlNode(const YamlNode& other) : node_(other.node_), file_(other.file_), path_(other.path_) {}

YamlNode& YamlNode::operator=(const YamlNode& other) {
  if (this != &other) {
    node_.reset(other.node_);
    file_ = other.file_;
    path_ = other.path_;
  }
  return *this;
}

bool YamlNode::is_map() const { return node_.IsMap(); }
bool YamlNode::is_sequence() const { return node_.IsSequence(); }
bool YamlNode::is_null() const { return !node_.IsDefined() || node_.IsNull(); }

void YamlNode::fail(const std::string& what_was_expected) const {
  std::string message = what_was_expected;
  const YAML::Mark mark = node_.Mark();
  if (!mark.is_null()) {
    message += " (line " + std::to_string(mark.line + 1) + ", column " + std::to_string(mark.column + 1) + ")";
  }
  throw FileError(file_, path_, message);
}

bool YamlNode::has(const std::string& key) const {
  if (!node_.IsMap()) return false;
  const YAML::Node& self = node_;
  return static_cast<bool>(self[key]);
}

YamlNode YamlNode::operator[](const std::string& key) const {
  if (!node_.IsMap()) fail("expected a map with key '" + key + "', got " + type_name(node_));
  const YAML::Node& self = node_;
  YAML::Node child = self[key];
  if (!child) throw FileError(file_, child_path(path_, key), "missing required key");
  return YamlNode(child, file_, child_path(path_, key));
}

std::optional<YamlNode> YamlNode::optional(const std::string& key) const {
  if (!node_.IsMap()) fail("expected a map, got " + type_name(node_));
  const YAML::Node& self = node_;
  YAML::Node child = self[key];
  if (!child || child.IsNull()) return std::nullopt;
  return YamlNode(child, file_, child_path(path_, key));
}

std::size_t YamlNode::size() const {
  if (!node_.IsSequence() && !node_.IsMap()) fail("expected a sequence or a map, got " + type_name(node_));
  return node_.size();
}

YamlNode YamlNode::at(std::size_t i) const {
  if (!node_.IsSequence()) fail("expected a sequence, got " + type_name(node_));
  if (i >= node_.size()) {
    fail("index " + std::to_string(i) + " out of range (" + std::to_string(node_.size()) + " elements)");
  }
  const YAML::Node& self = node_;
  return YamlNode(self[i], file_, path_ + "[" + std::to_string(i) + "]");
}

std::vector<YamlNode> YamlNode::elements() const {
  if (!node_.IsSequence()) fail("expected a sequence, got " + type_name(node_));
  std::vector<YamlNode> out;
  out.reserve(node_.size());
  for (std::size_t i = 0; i < node_.size(); ++i) out.push_back(at(i));
  return out;
}

std::vector<std::pair<std::string, YamlNode>> YamlNode::entries() const {
  if (!node_.IsMap()) fail("expected a map, got " + type_name(node_));
  std::vector<std::pair<std::string, YamlNode>> out;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    if (!it->first.IsScalar()) YamlNode(it->first, file_, path_).fail("expected a scalar key");
    const std::string key = it->first.Scalar();
    out.emplace_back(key, YamlNode(it->second, file_, child_path(path_, key)));
  }
  return out;
}

YamlNode YamlNode::labelled(const std::string& suffix) const { return YamlNode(node_, file_, path_ + suffix); }

double YamlNode::as_double() const {
  if (!node_.IsScalar()) fail("expected a number, got " + type_name(node_));
  double value = 0.0;
  try {
    value = node_.as<double>();
  } catch (const YAML::Exception&) {
    fail("expected a number, got " + type_name(node_));
  }
  if (!std::isfinite(value)) fail("expected a finite number, got " + type_name(node_));
  return value;
}

int YamlNode::as_int() const {
  if (!node_.IsScalar()) fail("expected an integer, got " + type_name(node_));
  long long value = 0;
  try {
    value = node_.as<long long>();
  } catch (const YAML::Exception&) {
    fail("expected an integer, got " + type_name(node_));
  }
  if (value < std::numeric_limits<int>::min() || value > std::numeric_limits<int>::max()) {
    fail("integer out of range, got " + type_name(node_));
  }
  return static_cast<int>(value);
}

std::string YamlNode::as_string() const {
  if (!node_.IsScalar()) fail("expected a string, got " + type_name(node_));
  return node_.Scalar();
}

bool YamlNode::as_bool() const {
  if (!node_.IsScalar()) fail("expected true or false, got " + type_name(node_));
  try {
    return node_.as<bool>();
  } catch (const YAML::Exception&) {
    fail("expected true or false, got " + type_name(node_));
  }
}

Eigen::VectorXd YamlNode::as_doubles(std::optional<std::size_t> expected_size) const {
  const std::string expected =
      expected_size ? "expected " + std::to_string(*expected_size) + " values" : std::string("expected a list of numbers");
  if (!node_.IsSequence()) fail(expected + ", got " + type_name(node_));
  if (expected_size && node_.size() != *expected_size) {
    fail(expected + ", got " + std::to_string(node_.size()));
  }
  Eigen::VectorXd out(static_cast<Eigen::Index>(node_.size()));
  for (std::size_t i = 0; i < node_.size(); ++i) out[static_cast<Eigen::Index>(i)] = at(i).as_double();
  return out;
}

Eigen::Vector3d YamlNode::as_vector3() const { return as_doubles(3); }
Eigen::Vector2d YamlNode::as_vector2() const { return as_doubles(2); }

}  // namespace pointcal::datasets
