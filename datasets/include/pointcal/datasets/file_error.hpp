#pragma once
/// The one exception every contract file reader and writer throws: it names
/// the file, the key path inside it and what was wrong (CONTRACT.md §1).

#include <stdexcept>
#include <string>

namespace pointcal::datasets {

/// A bad or unreadable contract file. what() is
/// "<file>: <key.path[2].x>: <message>", empty parts omitted.
class FileError : public std::runtime_error {
 public:
  FileError(std::string file, std::string key_path, const std::string& message);

  /// The file as it was given to the reader or writer (may be empty).
  const std::string& file() const noexcept { return file_; }
  /// Where in the file, e.g. "records[3] (id 7).joints" (may be empty).
  const std::string& key_path() const noexcept { return key_path_; }

 private:
  std::string file_;
  std::string key_path_;
};

}  // namespace pointcal::datasets
