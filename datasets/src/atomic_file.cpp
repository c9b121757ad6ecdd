#include "pointcal/datasets/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>
#include <system_error>

#include "pointcal/datasets/file_error.hpp"

namespace pointcal::datasets {
namespace {

std::string errno_text(int err) { return std::strerror(err); }

// Closes and removes the temporary file unless released: whatever throws
// between open and rename leaves no debris behind.
struct TempFile {
  std::filesystem::path path;
  int fd = -1;
  bool keep = false;
  ~TempFile() {
    if (fd >= 0) ::close(fd);
    if (!keep) {
      std::error_code ignored;
      std::filesystem::remove(path, ignored);
    }
  }
};

}  // namespace

void write_file_atomically(const std::filesystem::path& path, std::string_view content,
                           const std::function<void()>& before_rename) {
  const std::string name = path.string();
  if (!path.has_filename()) throw FileError(name, "", "not a file name");
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  // Hidden, in the same folder (rename is atomic only within one file
  // system), unique per process and per call.
  static std::atomic<unsigned long> counter{0};
  TempFile temp;
  temp.path = dir / ("." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                     std::to_string(counter.fetch_add(1)));
  temp.fd = ::open(temp.path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (temp.fd < 0) {
    temp.keep = true;  // nothing was created
    throw FileError(name, "", "cannot create temporary file " + temp.path.string() + ": " + errno_text(errno));
  }
  const char* data = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(temp.fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw FileError(name, "", "cannot write temporary file " + temp.path.string() + ": " + errno_text(errno));
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  if (::fsync(temp.fd) != 0) throw FileError(name, "", "cannot fsync " + temp.path.string() + ": " + errno_text(errno));
  const int fd = temp.fd;
  temp.fd = -1;
  if (::close(fd) != 0) throw FileError(name, "", "cannot close " + temp.path.string() + ": " + errno_text(errno));

  if (before_rename) before_rename();

  if (::rename(temp.path.c_str(), path.c_str()) != 0) {
    throw FileError(name, "", "cannot rename " + temp.path.string() + " over it: " + errno_text(errno));
  }
  temp.keep = true;
  // The rename is durable only once the folder's entry is on disk.
  const int dir_fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dir_fd < 0) throw FileError(name, "", "cannot open its folder to fsync: " + errno_text(errno));
  const int rc = ::fsync(dir_fd);
  const int err = errno;
  ::close(dir_fd);
  if (rc != 0) throw FileError(name, "", "cannot fsync its folder: " + errno_text(err));
}

void check_output_directory(const std::filesystem::path& dir) {
  const std::string name = dir.string();
  if (dir.empty()) throw FileError(name, "", "no output directory given");
  std::filesystem::path existing = std::filesystem::absolute(dir).lexically_normal();
  std::error_code error;
  while (!std::filesystem::exists(std::filesystem::symlink_status(existing, error))) {
    if (!existing.has_relative_path()) break;  // reached the root
    existing = existing.parent_path();
  }
  if (!std::filesystem::is_directory(existing, error)) {
    throw FileError(name, "", "cannot create the output directory: " + existing.string() + " is not a directory");
  }
  if (::access(existing.c_str(), W_OK | X_OK) != 0) {
    throw FileError(name, "", "cannot write the output directory (in " + existing.string() + "): " + errno_text(errno));
  }
}

void write_output_set(const std::filesystem::path& out_dir,
                      const std::vector<std::pair<std::filesystem::path, std::string>>& outputs,
                      const std::vector<std::filesystem::path>& stale) {
  std::error_code error;
  const bool out_dir_existed = std::filesystem::exists(out_dir, error);
  std::filesystem::create_directories(out_dir, error);
  if (error) throw FileError(out_dir.string(), "", "cannot create the output directory: " + error.message());
  std::size_t written = 0;
  try {
    for (; written < outputs.size(); ++written) write_file_atomically(outputs[written].first, outputs[written].second);
  } catch (...) {
    for (std::size_t k = 0; k < written; ++k) std::filesystem::remove(outputs[k].first, error);
    if (!out_dir_existed) std::filesystem::remove(out_dir, error);  // only if empty
    throw;
  }
  for (const std::filesystem::path& path : stale) {
    std::filesystem::remove(path, error);
    if (error) throw FileError(path.string(), "", "cannot remove the earlier run's file: " + error.message());
  }
}

}  // namespace pointcal::datasets
