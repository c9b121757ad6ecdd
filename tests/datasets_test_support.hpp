#pragma once
// Shared checks of the datasets tests: the one-error-naming-where contract
// of FileError, and bit-exact comparison of round-tripped numbers.
#include <gtest/gtest.h>

#include <bit>
#include <cstdint>
#include <functional>
#include <string>

#include <Eigen/Core>

#include "pointcal/datasets/file_error.hpp"

namespace pointcal::test {

/// Runs `f`, which must throw FileError with this file and key path and a
/// message containing `message_part`, its text starting with the file.
inline void expect_file_error(const std::function<void()>& f, const std::string& file, const std::string& key_path,
                              const std::string& message_part) {
  try {
    f();
    ADD_FAILURE() << "no FileError thrown";
  } catch (const datasets::FileError& e) {
    EXPECT_EQ(e.file(), file) << e.what();
    EXPECT_EQ(e.key_path(), key_path) << e.what();
    EXPECT_NE(std::string(e.what()).find(message_part), std::string::npos) << e.what();
    if (!file.empty()) EXPECT_EQ(std::string(e.what()).rfind(file + ": ", 0), 0u) << e.what();
  }
}

inline bool same_bits(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

inline ::testing::AssertionResult same_bits(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return ::testing::AssertionFailure() << "sizes differ";
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    if (!same_bits(a.data()[i], b.data()[i]))
      return ::testing::AssertionFailure() << "element " << i << ": " << a.data()[i] << " vs " << b.data()[i];
  }
  return ::testing::AssertionSuccess();
}

}  // namespace pointcal::test
