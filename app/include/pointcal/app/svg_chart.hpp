#pragma once
/// Small inline-SVG charts for the self-contained report: no scripts, no
/// external files, readable printed.

#include <string>
#include <vector>

namespace pointcal::app {

struct Series {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
};

struct ChartOptions {
  std::string title;
  std::string x_label;
  std::string y_label;
  int width_px = 720;
  int height_px = 260;
  bool log_y = false;  ///< log10 axis; values <= 0 are left out of a log chart
};

/// Vertical bars, one per value, labelled below when there are few.
std::string svg_bar_chart(const std::vector<std::string>& labels, const std::vector<double>& values,
                          const ChartOptions& options);

/// Polylines, one per series (points joined in the order given).
std::string svg_line_chart(const std::vector<Series>& series, const ChartOptions& options);

/// Histogram of `values` in `bins` equal bins over their range.
std::string svg_histogram(const std::vector<double>& values, int bins, const ChartOptions& options);

/// Escapes &, <, >, " for HTML and SVG text.
std::string html_escape(const std::string& text);

}  // namespace pointcal::app
