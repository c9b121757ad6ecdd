#include "pointcal/app/progress_printer.hpp"

#include <unistd.h>

#include <cmath>

namespace pointcal::app {

ProgressPrinter::ProgressPrinter(std::FILE* stream) : stream_(stream), tty_(::isatty(::fileno(stream)) == 1) {}

ProgressPrinter::~ProgressPrinter() { finish_line(); }

void ProgressPrinter::finish_line() {
  if (open_line_) std::fputc('\n', stream_);
  open_line_ = false;
  std::fflush(stream_);
}

void ProgressPrinter::operator()(const servo::PoseProgress& p) {
  const bool final_stage = p.stage == "aligned" || p.stage == "failed";
  if (!tty_ && !final_stage) return;  // a log gets one line per pose, with its outcome
  // A pose that failed before any reading has no residual.
  char residual[40] = "residual       n/a";
  if (p.residual_mm) std::snprintf(residual, sizeof residual, "residual %9.2f um", *p.residual_mm * 1e3);
  char line[320];
  std::snprintf(line, sizeof line, "pose %3d/%-3d target %-4s %-8s iterations %3d  %s%s%s", p.pose_index + 1,
                p.pose_count, p.target.c_str(), p.stage.c_str(), p.iterations, residual,
                p.message.empty() ? "" : "  ", p.message.c_str());
  if (tty_) {
    std::fprintf(stream_, "\r\033[K%s", line);
    open_line_ = true;
    if (final_stage) finish_line();
  } else {
    std::fprintf(stream_, "%s\n", line);
  }
  std::fflush(stream_);
}

}  // namespace pointcal::app
