#pragma once
// Reads a YAML file with two independent readers and lists every scalar
// they disagree on: Python's yaml.safe_load (PyYAML, a YAML 1.1 resolver, as
// ROS tools use it; run as a child process) and yaml-cpp resolved by the
// YAML 1.2 core schema (what pointcal's own readers see). Floats are
// compared as exact doubles (their bits), strings byte for byte.
#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "command_runner.hpp"

namespace pointcal::test {

/// One scalar as a reader typed it: null, bool, int, float, str (or another
/// Python type, e.g. date). `value`: bool true/false, int in decimal, float
/// as its 64 bits in hex, str as its UTF-8 bytes in hex; `shown` for people.
struct TypedScalar {
  std::string type, value, shown;
};
using ScalarMap = std::map<std::string, TypedScalar>;  // by path "#doc.key[i].key"

// Python: one line per scalar, "path \t type \t value" (floats as float.hex()).
inline const char* python_walker() {
  return R"PY(
import sys, yaml
def key_name(k):
    return k if isinstance(k, str) else '!' + type(k).__name__ + ':' + str(k)
def walk(v, path, out):
    if isinstance(v, dict):
        for k, x in v.items():
            walk(x, path + '.' + key_name(k), out)
    elif isinstance(v, list):
        for i, x in enumerate(v):
            walk(x, '%s[%d]' % (path, i), out)
    else:
        if v is None: t, s = 'null', ''
        elif isinstance(v, bool): t, s = 'bool', 'true' if v else 'false'
        elif isinstance(v, int): t, s = 'int', str(v)
        elif isinstance(v, float): t, s = 'float', v.hex()
        elif isinstance(v, str): t, s = 'str', v.encode('utf-8').hex()
        else: t, s = type(v).__name__, str(v).encode('utf-8').hex()
        out.append('%s\t%s\t%s' % (path, t, s))
out = []
with open(sys.argv[1], encoding='utf-8') as f:
    for n, doc in enumerate(yaml.safe_load_all(f)):
        walk(doc, '#%d' % n, out)
sys.stdout.write('\n'.join(out) + '\n')
)PY";
}

inline std::string hex_of(const std::string& bytes) {
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (unsigned char c : bytes) {
    out += digits[c >> 4];
    out += digits[c & 15];
  }
  return out;
}

inline std::string unhex(const std::string& hex) {
  std::string out;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) out += static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16));
  return out;
}

inline std::string bits_of(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(std::bit_cast<std::uint64_t>(v)));
  return buf;
}

inline std::string shown_double(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// "+007" -> "7", "-0" -> "0": integers compared by value.
inline std::string canonical_integer(std::string text) {
  bool negative = false;
  if (!text.empty() && (text[0] == '+' || text[0] == '-')) {
    negative = text[0] == '-';
    text.erase(0, 1);
  }
  const auto first = text.find_first_not_of('0');
  text = first == std::string::npos ? "0" : text.substr(first);
  return (negative && text != "0" ? "-" : "") + text;
}

/// The scalars PyYAML reads from `file`; `error` set when Python failed.
inline ScalarMap python_scalars(const std::filesystem::path& file, std::string& error) {
  ScalarMap out;
  const CommandOutcome r = run_command("/usr/bin/python3", {"-c", python_walker(), file.string()}, 60.0);
  if (!r.exited || r.status != 0) {
    error = "python3 yaml.safe_load failed on " + file.string() + ": " + r.err;
    return out;
  }
  std::istringstream lines(r.out);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty()) continue;
    const auto tab1 = line.find('\t'), tab2 = line.find('\t', tab1 + 1);
    TypedScalar s{line.substr(tab1 + 1, tab2 - tab1 - 1), line.substr(tab2 + 1), ""};
    s.shown = s.value;
    if (s.type == "float") {
      const double v = std::strtod(s.value.c_str(), nullptr);  // float.hex() text, exact
      s.value = bits_of(v);
      s.shown = shown_double(v);
    } else if (s.type == "int") {
      s.value = canonical_integer(s.value);
    } else if (s.type != "null" && s.type != "bool") {
      s.shown = "'" + unhex(s.value) + "'";
    }
    out[line.substr(0, tab1)] = s;
  }
  return out;
}

/// A scalar as yaml-cpp gives it, typed by the YAML 1.2 core schema.
inline TypedScalar core_schema_scalar(const YAML::Node& node) {
  const std::string& text = node.Scalar();
  if (node.Tag() == "!") return {"str", hex_of(text), "'" + text + "'"};
  static const std::regex null_re("~|null|Null|NULL|"), bool_re("true|True|TRUE|false|False|FALSE"),
      int_re("[-+]?[0-9]+"),
      float_re("[-+]?(\\.[0-9]+|[0-9]+(\\.[0-9]*)?)([eE][-+]?[0-9]+)?|[-+]?\\.(inf|Inf|INF)|\\.(nan|NaN|NAN)");
  if (std::regex_match(text, null_re)) return {"null", "", "null"};
  if (std::regex_match(text, bool_re)) {
    const bool v = node.as<bool>();
    return {"bool", v ? "true" : "false", text};
  }
  if (std::regex_match(text, int_re)) return {"int", canonical_integer(text), text};
  if (std::regex_match(text, float_re)) {
    const double v = node.as<double>();  // yaml-cpp's own conversion, as pointcal's readers use it
    return {"float", bits_of(v), shown_double(v)};
  }
  return {"str", hex_of(text), "'" + text + "'"};
}

inline void walk_yaml_cpp(const YAML::Node& node, const std::string& path, ScalarMap& out) {
  if (node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      const TypedScalar key = core_schema_scalar(it->first);
      const std::string name = key.type == "str" ? it->first.Scalar() : "!" + key.type + ":" + it->first.Scalar();
      walk_yaml_cpp(it->second, path + "." + name, out);
    }
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i) walk_yaml_cpp(node[i], path + "[" + std::to_string(i) + "]", out);
  } else if (node.IsNull()) {
    out[path] = {"null", "", "null"};
  } else {
    out[path] = core_schema_scalar(node);
  }
}

inline ScalarMap yaml_cpp_scalars(const std::filesystem::path& file) {
  ScalarMap out;
  const std::vector<YAML::Node> docs = YAML::LoadAllFromFile(file.string());
  for (std::size_t n = 0; n < docs.size(); ++n) walk_yaml_cpp(docs[n], "#" + std::to_string(n), out);
  return out;
}

// The last key name of a path: "#0.records[3].joints[2]" -> "joints".
inline std::string last_key(const std::string& path) {
  std::string p = path;
  while (!p.empty() && p.back() == ']') p.erase(p.rfind('['));
  return p.substr(p.rfind('.') + 1);
}

/// Keys whose values are integers in pointcal's files (CONTRACT.md and the
/// extensions in README.md). A value read as an integer under any other key
/// is a float written without its '.', which PyYAML hands out as an int.
inline const std::set<std::string>& integer_keys() {
  static const std::set<std::string> keys{
      "version", "id",     "width",      "height",     "records_used", "reads",          "moves",
      "pose",    "seed",   "trials",     "solved",     "accepted",   "joint",        "trials_identified", "trial",
      "iterations", "vision_frames_used", "downweighted_records", "tags_used", "image_width", "image_height",
      "rows",    "cols"};
  return keys;
}

/// Every disagreement between the two readers on `file`, one line each
/// ("path: PyYAML float 0.0002 vs yaml-cpp str '2e-04'"), plus floats written
/// as integers; empty when they agree on every scalar.
inline std::vector<std::string> reader_disagreements(const std::filesystem::path& file) {
  std::vector<std::string> out;
  std::string error;
  const ScalarMap py = python_scalars(file, error);
  if (!error.empty()) return {error};
  ScalarMap cpp;
  try {
    cpp = yaml_cpp_scalars(file);
  } catch (const YAML::Exception& e) {
    return {"yaml-cpp cannot read " + file.string() + ": " + e.what()};
  }
  std::set<std::string> paths;
  for (const auto& [path, s] : py) paths.insert(path);
  for (const auto& [path, s] : cpp) paths.insert(path);
  for (const std::string& path : paths) {
    const auto p = py.find(path);
    const auto c = cpp.find(path);
    if (p == py.end() || c == cpp.end()) {
      out.push_back(path + ": only " + (p == py.end() ? std::string("yaml-cpp") : "PyYAML") + " has it");
      continue;
    }
    if (p->second.type != c->second.type || p->second.value != c->second.value) {
      out.push_back(path + ": PyYAML " + p->second.type + " " + p->second.shown + " vs yaml-cpp " + c->second.type +
                    " " + c->second.shown);
    } else if (p->second.type == "int" && !integer_keys().count(last_key(path))) {
      out.push_back(path + ": a float key written as the integer " + p->second.shown + " (PyYAML: int)");
    }
  }
  return out;
}

/// The disagreements as one message, at most `limit` lines of them.
inline std::string summary_of(const std::vector<std::string>& lines, std::size_t limit = 30) {
  std::string s = std::to_string(lines.size()) + " disagreement(s):\n";
  for (std::size_t i = 0; i < lines.size() && i < limit; ++i) s += "  " + lines[i] + "\n";
  if (lines.size() > limit) s += "  ...\n";
  return s;
}

}  // namespace pointcal::test
