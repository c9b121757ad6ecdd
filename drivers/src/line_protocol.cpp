#include "pointcal/drivers/line_protocol.hpp"

#include <charconv>
#include <cmath>
#include <system_error>

#include "pointcal/drivers/driver_error.hpp"

namespace pointcal::drivers::line {

std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    auto end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string one = text.substr(start, end - start);
    if (!one.empty() && one.back() == '\r') one.pop_back();
    if (!one.empty()) lines.push_back(std::move(one));
    start = end + 1;
  }
  return lines;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> words;
  std::string word;
  for (char c : line) {
    if (c == ' ' || c == '\t') {
      if (!word.empty()) words.push_back(std::move(word));
      word.clear();
    } else {
      word.push_back(c);
    }
  }
  if (!word.empty()) words.push_back(std::move(word));
  return words;
}

double to_double(const std::string& word, const std::string& device, const std::string& what) {
  double v = 0.0;
  const char* begin = word.data() + (!word.empty() && word[0] == '+' ? 1 : 0);
  const char* end = word.data() + word.size();
  const auto r = std::from_chars(begin, end, v);
  if (r.ec != std::errc() || r.ptr != end || !std::isfinite(v)) {
    throw DriverError(DriverErrorKind::protocol, device, what + ": '" + word + "' is not a finite number");
  }
  return v;
}

unsigned long long to_uint(const std::string& word, const std::string& device, const std::string& what) {
  unsigned long long v = 0;
  const auto r = std::from_chars(word.data(), word.data() + word.size(), v);
  if (r.ec != std::errc() || r.ptr != word.data() + word.size()) {
    throw DriverError(DriverErrorKind::protocol, device, what + ": '" + word + "' is not an unsigned integer");
  }
  return v;
}

std::string format(double value) {
  char buffer[64];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, r.ptr);
}

std::string format(const Eigen::VectorXd& values) {
  std::string out;
  for (Eigen::Index i = 0; i < values.size(); ++i) out += " " + format(values[i]);
  return out;
}

}  // namespace pointcal::drivers::line
