#include "pointcal/vision/image_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>
#include <vector>

namespace pointcal::vision {
namespace {

bool starts_with(const std::vector<unsigned char>& bytes, std::initializer_list<unsigned char> prefix) {
  return bytes.size() >= prefix.size() && std::equal(prefix.begin(), prefix.end(), bytes.begin());
}

// True when `marker` occurs in the last 4 KiB: the end marker of a complete
// file, allowing for the odd trailer some writers append after it.
bool ends_near(const std::vector<unsigned char>& bytes, std::initializer_list<unsigned char> marker) {
  const std::size_t window = std::min<std::size_t>(bytes.size(), 4096);
  const auto tail = bytes.end() - static_cast<long>(window);
  return std::search(tail, bytes.end(), marker.begin(), marker.end()) != bytes.end();
}

// libpng's default error handler (the one OpenCV's PNG decoder uses) and
// libjpeg's message output print to stderr before OpenCV reports failure;
// neither can be replaced through OpenCV. Point fd 2 at /dev/null while a
// decoder runs; the mutex keeps two decoders from racing on the swap.
class QuietStderr {
 public:
  QuietStderr() : lock_(mutex()) {
    std::fflush(stderr);
    saved_ = ::dup(2);
    const int null_fd = ::open("/dev/null", O_WRONLY | O_CLOEXEC);
    if (saved_ >= 0 && null_fd >= 0) ::dup2(null_fd, 2);
    if (null_fd >= 0) ::close(null_fd);
  }
  ~QuietStderr() {
    std::fflush(stderr);
    if (saved_ >= 0) {
      ::dup2(saved_, 2);
      ::close(saved_);
    }
  }
  QuietStderr(const QuietStderr&) = delete;
  QuietStderr& operator=(const QuietStderr&) = delete;

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::lock_guard<std::mutex> lock_;
  int saved_ = -1;
};

}  // namespace

ImageFile read_image_file(const std::filesystem::path& path, int imread_flags) {
  ImageFile result;
  std::error_code error;
  const auto status = std::filesystem::status(path, error);
  if (!std::filesystem::exists(status)) {
    result.problem = "no such file";
    return result;
  }
  if (std::filesystem::is_directory(status)) {
    result.problem = "is a directory, not an image file";
    return result;
  }
  if (!std::filesystem::is_regular_file(status)) {
    result.problem = "not a regular file";
    return result;
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    result.problem = std::string("cannot open: ") + std::strerror(errno);
    return result;
  }
  std::vector<unsigned char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    result.problem = "cannot read";
    return result;
  }
  if (bytes.empty()) {
    result.problem = "empty file (0 bytes), not an image";
    return result;
  }
  if (starts_with(bytes, {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'}) &&
      !ends_near(bytes, {'I', 'E', 'N', 'D', 0xae, 0x42, 0x60, 0x82})) {
    result.problem = "truncated PNG (it does not end with the IEND chunk)";
    return result;
  }
  if (starts_with(bytes, {0xff, 0xd8, 0xff}) && !ends_near(bytes, {0xff, 0xd9})) {
    result.problem = "truncated JPEG (it does not end with the EOI marker)";
    return result;
  }
  cv::Mat image;
  {
    QuietStderr quiet;
    try {
      image = cv::imdecode(bytes, imread_flags);
    } catch (const cv::Exception&) {
      image.release();
    }
  }
  if (image.empty()) {
    result.problem = "not a readable image (PNG, PGM, JPEG, ...): unknown format or corrupt data";
    return result;
  }
  result.image = image;
  return result;
}

}  // namespace pointcal::vision
