#include "pointcal/datasets/file_error.hpp"

namespace pointcal::datasets {
namespace {

std::string compose(const std::string& file, const std::string& key_path, const std::string& message) {
  std::string out;
  for (const std::string* part : {&file, &key_path, &message}) {
    if (part->empty()) continue;
    if (!out.empty()) out += ": ";
    out += *part;
  }
  return out;
}

}  // namespace

FileError::FileError(std::string file, std::string key_path, const std::string& message)
    : std::runtime_error(compose(file, key_path, message)), file_(std::move(file)), key_path_(std::move(key_path)) {}

}  // namespace pointcal::datasets
