#pragma once
/// Session progress on the terminal: one line rewritten in place per pose on
/// a TTY, plain lines otherwise (logs, CI).

#include <cstdio>
#include <string>

#include "pointcal/servo/session.hpp"

namespace pointcal::app {

class ProgressPrinter {
 public:
  explicit ProgressPrinter(std::FILE* stream);
  ~ProgressPrinter();
  void operator()(const servo::PoseProgress& progress);
  /// Ends an in-place line before other output.
  void finish_line();

 private:
  std::FILE* stream_;
  bool tty_;
  bool open_line_ = false;
};

}  // namespace pointcal::app
