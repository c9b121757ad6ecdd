#include "pointcal/datasets/result_file.hpp"

#include <cmath>
#include <set>
#include <string>

#include "pointcal/datasets/atomic_file.hpp"
#include "pointcal/datasets/contract_sections.hpp"
#include "pointcal/datasets/file_error.hpp"
#include "pointcal/datasets/yaml_node.hpp"
#include "pointcal/datasets/yaml_scalars.hpp"

namespace pointcal::datasets {
namespace {

constexpr const char* kFormat = "pointcal-result";
constexpr int kVersion = 1;

const std::set<std::string>& contract_keys() {
  static const std::set<std::string> keys{"format",         "version",        "joint_offsets", "joint_offsets_sigma",
                                          "identifiable",   "T_base_fixture", "residual_rms",  "records_used",
                                          "method",         "status",         "rejection",     "outliers"};
  return keys;
}

void validate(const ResultFile& result, const std::string& file) {
  const auto n = static_cast<std::size_t>(result.joint_offsets_rad.size());
  if (n == 0) throw FileError(file, "joint_offsets", "expected one value per joint, got none");
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(result.joint_offsets_rad[static_cast<Eigen::Index>(i)])) {
      throw FileError(file, "joint_offsets[" + std::to_string(i) + "]", "expected a finite number");
    }
  }
  if (result.joint_offsets_sigma_rad.size() != n) {
    throw FileError(file, "joint_offsets_sigma",
                    "expected " + std::to_string(n) + " values, got " + std::to_string(result.joint_offsets_sigma_rad.size()));
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto& sigma = result.joint_offsets_sigma_rad[i];
    if (sigma && !(std::isfinite(*sigma) && *sigma >= 0.0)) {
      throw FileError(file, "joint_offsets_sigma[" + std::to_string(i) + "]", "expected a finite number >= 0 or null");
    }
  }
  if (result.identifiable.size() != n) {
    throw FileError(file, "identifiable",
                    "expected " + std::to_string(n) + " values, got " + std::to_string(result.identifiable.size()));
  }
  if (!result.T_base_fixture.matrix().allFinite()) throw FileError(file, "T_base_fixture", "expected a finite transform");
  if (!(std::isfinite(result.residual_rms_mm) && result.residual_rms_mm >= 0.0)) {
    throw FileError(file, "residual_rms", "expected a finite number >= 0");
  }
  if (result.records_used < 0) throw FileError(file, "records_used", "expected a count >= 0");
  if (result.method.empty()) throw FileError(file, "method", "expected a non-empty method name");
  if (result.status != "accepted" && result.status != "rejected")
    throw FileError(file, "status", "expected accepted or rejected, got '" + result.status + "'");
  if ((result.status == "rejected") != (result.rejection.has_value() && !result.rejection->empty()))
    throw FileError(file, "rejection", "a rejected result says why in rejection; an accepted one has none");
  for (std::size_t i = 0; i < result.outliers.size(); ++i)
    if (result.outliers[i].reason.empty())
      throw FileError(file, "outliers[" + std::to_string(i) + "].reason", "expected why the record was set aside");
  for (const auto& [key, value] : result.extra) {
    if (key.empty() || contract_keys().count(key)) {
      throw FileError(file, key, "an extra key must be non-empty and not one of the contract's keys");
    }
  }
}

std::string to_yaml(const ResultFile& result, const std::string& file) {
  validate(result, file);
  YAML::Emitter out;
  out.SetNullFormat(YAML::LowerNull);  // the contract writes `null`
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  out << YAML::Key << "version" << YAML::Value << kVersion;
  out << YAML::Key << "joint_offsets" << YAML::Value;
  emit_doubles(out, result.joint_offsets_rad);
  out << YAML::Key << "joint_offsets_sigma" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& sigma : result.joint_offsets_sigma_rad) {
    if (sigma) {
      emit_double(out, *sigma);
    } else {
      out << YAML::Null;
    }
  }
  out << YAML::EndSeq;
  out << YAML::Key << "identifiable" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (bool identifiable : result.identifiable) out << (identifiable ? "true" : "false");
  out << YAML::EndSeq;
  out << YAML::Key << "T_base_fixture" << YAML::Value;
  emit(out, result.T_base_fixture);
  out << YAML::Key << "residual_rms" << YAML::Value;
  emit_double(out, result.residual_rms_mm);
  out << YAML::Key << "records_used" << YAML::Value << result.records_used;
  out << YAML::Key << "method" << YAML::Value;
  emit_string(out, result.method);
  out << YAML::Key << "status" << YAML::Value << result.status;
  out << YAML::Key << "rejection" << YAML::Value;
  if (result.rejection) emit_string(out, *result.rejection);
  else out << YAML::Null;
  out << YAML::Key << "outliers" << YAML::Value << YAML::BeginSeq;
  for (const SetAsideRecord& o : result.outliers) {
    out << YAML::BeginMap << YAML::Key << "id" << YAML::Value << o.id << YAML::Key << "reason" << YAML::Value;
    emit_string(out, o.reason);
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  for (const auto& [key, value] : result.extra) {
    out << YAML::Key;
    emit_string(out, key);
    out << YAML::Value;
    emit_node(out, value);
  }
  out << YAML::EndMap;
  if (!out.good()) throw std::logic_error("result emitter: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

// The 1.1 keys: optional on reading (version-1 files written before verdicts lack them).
void read_verdict_keys(const YamlNode& root, ResultFile& result) {
  if (const auto status = root.optional("status")) {
    result.status = status->as_string();
    if (result.status != "accepted" && result.status != "rejected")
      status->fail("expected accepted or rejected, got '" + result.status + "'");
  }
  if (const auto rejection = root.optional("rejection"); rejection && !rejection->is_null())
    result.rejection = rejection->as_string();
  if (result.status == "rejected" && !result.rejection) root["rejection"].fail("a rejected result must say why");
  if (const auto outliers = root.optional("outliers"); outliers && !outliers->is_null()) {
    if (!outliers->is_sequence()) outliers->fail("expected a list of {id, reason}");
    for (const YamlNode& o : outliers->elements()) result.outliers.push_back({o["id"].as_int(), o["reason"].as_string()});
  }
}

}  // namespace

std::string result_to_yaml(const ResultFile& result) { return to_yaml(result, "result.yaml"); }

void write_result_file(const std::filesystem::path& path, const ResultFile& result) {
  write_file_atomically(path, to_yaml(result, path.string()));
}

ResultFile read_result_file(const std::filesystem::path& path) {
  const YamlNode root = YamlNode::load_file(path);
  if (!root.is_map()) root.fail("expected a map with format: pointcal-result");
  const YamlNode format = root["format"];
  if (format.as_string() != kFormat) format.fail(std::string("expected ") + kFormat + ", got '" + format.as_string() + "'");
  const YamlNode version = root["version"];
  if (version.as_int() != kVersion) {
    version.fail("unsupported version " + version.as_string() + " (this build reads version 1)");
  }
  ResultFile result;
  result.joint_offsets_rad = root["joint_offsets"].as_doubles();
  const auto n = static_cast<std::size_t>(result.joint_offsets_rad.size());
  if (n == 0) root["joint_offsets"].fail("expected one value per joint, got none");
  const YamlNode sigma = root["joint_offsets_sigma"];
  if (!sigma.is_sequence() || sigma.size() != n) {
    sigma.fail("expected " + std::to_string(n) + " values (numbers or null), got " +
               (sigma.is_sequence() ? std::to_string(sigma.size()) : std::string("no list")));
  }
  for (const YamlNode& s : sigma.elements()) {
    if (s.is_null()) {
      result.joint_offsets_sigma_rad.push_back(std::nullopt);
    } else {
      const double value = s.as_double();
      if (value < 0.0) s.fail("expected a number >= 0 or null");
      result.joint_offsets_sigma_rad.push_back(value);
    }
  }
  const YamlNode identifiable = root["identifiable"];
  if (!identifiable.is_sequence() || identifiable.size() != n) {
    identifiable.fail("expected " + std::to_string(n) + " true/false values");
  }
  for (const YamlNode& flag : identifiable.elements()) result.identifiable.push_back(flag.as_bool());
  result.T_base_fixture = read_transform(root["T_base_fixture"]);
  const YamlNode rms = root["residual_rms"];
  result.residual_rms_mm = rms.as_double();
  if (result.residual_rms_mm < 0.0) rms.fail("expected a number >= 0");
  const YamlNode used = root["records_used"];
  result.records_used = used.as_int();
  if (result.records_used < 0) used.fail("expected a count >= 0");
  const YamlNode method = root["method"];
  result.method = method.as_string();
  if (result.method.empty()) method.fail("expected a non-empty method name");
  read_verdict_keys(root, result);
  for (const auto& [key, value] : root.entries()) {
    if (contract_keys().count(key)) continue;
    result.extra.emplace(key, YAML::Clone(value.node()));
  }
  return result;
}

}  // namespace pointcal::datasets
