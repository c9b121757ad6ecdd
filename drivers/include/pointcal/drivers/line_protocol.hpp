#pragma once
/// Helpers shared by the line-based protocols (docs/protocols/robot-tcp.md,
/// docs/protocols/psd-box.md): splitting a line into words, numbers in the
/// C locale written so that they read back exactly.

#include <string>
#include <vector>

#include <Eigen/Core>

namespace pointcal::drivers::line {

/// The lines of a block of text ("\n" separated, a trailing "\r" dropped, empty lines skipped).
std::vector<std::string> split_lines(const std::string& text);
/// Words separated by spaces or tabs; empty words dropped.
std::vector<std::string> split(const std::string& line);
/// A finite number; throws DriverError(protocol) naming `device` and `what` otherwise.
double to_double(const std::string& word, const std::string& device, const std::string& what);
/// An unsigned integer; throws DriverError(protocol) otherwise.
unsigned long long to_uint(const std::string& word, const std::string& device, const std::string& what);
/// Shortest text that reads back to the same double ("%.17g" at worst).
std::string format(double value);
/// " v1 v2 ... vn" (leading space), each by format().
std::string format(const Eigen::VectorXd& values);

}  // namespace pointcal::drivers::line
