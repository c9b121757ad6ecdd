#include "pointcal/app/svg_chart.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace pointcal::app {
namespace {

const char* const kPalette[] = {"#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"};

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

struct Frame {
  double left = 64, right = 16, top = 28, bottom = 44;
  double width, height;
  double plot_w() const { return width - left - right; }
  double plot_h() const { return height - top - bottom; }
};

// Axis range with a little headroom; a degenerate range is widened.
void padded_range(double& lo, double& hi) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) { lo = 0; hi = 1; }
  if (hi - lo < 1e-300) { lo -= 0.5; hi += 0.5; }
}

std::string open_svg(const Frame& f, const ChartOptions& o) {
  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" class=\"chart\" width=\"" << f.width << "\" height=\"" << f.height
    << "\" viewBox=\"0 0 " << f.width << ' ' << f.height << "\" role=\"img\" aria-label=\"" << html_escape(o.title)
    << "\">\n<rect x=\"0\" y=\"0\" width=\"" << f.width << "\" height=\"" << f.height << "\" fill=\"#fff\"/>\n"
    << "<text x=\"" << f.width / 2 << "\" y=\"16\" text-anchor=\"middle\" font-size=\"13\" font-weight=\"bold\">"
    << html_escape(o.title) << "</text>\n"
    << "<text x=\"" << f.left + f.plot_w() / 2 << "\" y=\"" << f.height - 6
    << "\" text-anchor=\"middle\" font-size=\"11\">" << html_escape(o.x_label) << "</text>\n"
    << "<text transform=\"translate(12," << f.top + f.plot_h() / 2 << ") rotate(-90)\" text-anchor=\"middle\" "
    << "font-size=\"11\">" << html_escape(o.y_label) << "</text>\n"
    << "<rect x=\"" << f.left << "\" y=\"" << f.top << "\" width=\"" << f.plot_w() << "\" height=\"" << f.plot_h()
    << "\" fill=\"none\" stroke=\"#888\"/>\n";
  return s.str();
}

// Y axis ticks: 5 linear ticks, or one per decade on a log axis.
std::string y_ticks(const Frame& f, double lo, double hi, bool log_y) {
  std::ostringstream s;
  auto y_of = [&](double v) { return f.top + f.plot_h() * (1.0 - (v - lo) / (hi - lo)); };
  std::vector<double> ticks;
  if (log_y) {
    for (double e = std::ceil(lo); e <= std::floor(hi) + 1e-9; e += 1.0) ticks.push_back(e);
  } else {
    for (int i = 0; i <= 4; ++i) ticks.push_back(lo + (hi - lo) * i / 4.0);
  }
  for (double t : ticks) {
    const double y = y_of(t);
    s << "<line x1=\"" << f.left << "\" x2=\"" << f.left + f.plot_w() << "\" y1=\"" << y << "\" y2=\"" << y
      << "\" stroke=\"#e4e4e4\"/>\n<text x=\"" << f.left - 4 << "\" y=\"" << y + 4
      << "\" text-anchor=\"end\" font-size=\"10\">" << (log_y ? number(std::pow(10.0, t)) : number(t))
      << "</text>\n";
  }
  return s.str();
}

}  // namespace

std::string html_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string svg_bar_chart(const std::vector<std::string>& labels, const std::vector<double>& values,
                          const ChartOptions& options) {
  Frame f{.width = double(options.width_px), .height = double(options.height_px)};
  double lo = 0.0, hi = 0.0;
  for (double v : values) {
    if (std::isfinite(v)) { lo = std::min(lo, v); hi = std::max(hi, v); }
  }
  padded_range(lo, hi);
  std::ostringstream s;
  s << open_svg(f, options) << y_ticks(f, lo, hi, false);
  const double n = std::max<double>(1.0, double(values.size()));
  const double slot = f.plot_w() / n, bar = std::max(1.0, 0.8 * slot);
  auto y_of = [&](double v) { return f.top + f.plot_h() * (1.0 - (v - lo) / (hi - lo)); };
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) continue;
    const double x = f.left + slot * double(i) + 0.5 * (slot - bar);
    const double y0 = y_of(0.0), y1 = y_of(values[i]);
    s << "<rect class=\"bar\" x=\"" << x << "\" y=\"" << std::min(y0, y1) << "\" width=\"" << bar << "\" height=\""
      << std::max(0.5, std::abs(y1 - y0)) << "\" fill=\"" << kPalette[0] << "\"><title>"
      << html_escape(i < labels.size() ? labels[i] : std::to_string(i)) << ": " << number(values[i])
      << "</title></rect>\n";
    if (values.size() <= 40 && i < labels.size()) {
      s << "<text x=\"" << x + bar / 2 << "\" y=\"" << f.top + f.plot_h() + 12
        << "\" text-anchor=\"middle\" font-size=\"9\">" << html_escape(labels[i]) << "</text>\n";
    }
  }
  s << "</svg>\n";
  return s.str();
}

std::string svg_line_chart(const std::vector<Series>& series, const ChartOptions& options) {
  Frame f{.width = double(options.width_px), .height = double(options.height_px)};
  auto ty = [&](double v) { return options.log_y ? std::log10(v) : v; };
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (const auto& s : series) {
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (options.log_y && s.y[i] <= 0)) continue;
      xlo = std::min(xlo, s.x[i]); xhi = std::max(xhi, s.x[i]);
      ylo = std::min(ylo, ty(s.y[i])); yhi = std::max(yhi, ty(s.y[i]));
    }
  }
  padded_range(xlo, xhi);
  padded_range(ylo, yhi);
  if (options.log_y) { ylo = std::floor(ylo); yhi = std::ceil(yhi); }
  std::ostringstream out;
  out << open_svg(f, options) << y_ticks(f, ylo, yhi, options.log_y);
  for (int i = 0; i <= 4; ++i) {
    const double v = xlo + (xhi - xlo) * i / 4.0, x = f.left + f.plot_w() * i / 4.0;
    out << "<text x=\"" << x << "\" y=\"" << f.top + f.plot_h() + 14 << "\" text-anchor=\"middle\" font-size=\"10\">"
        << number(v) << "</text>\n";
  }
  for (std::size_t k = 0; k < series.size(); ++k) {
    const auto& s = series[k];
    std::ostringstream points;
    int count = 0;
    for (std::size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
      if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i]) || (options.log_y && s.y[i] <= 0)) continue;
      const double x = f.left + f.plot_w() * (s.x[i] - xlo) / (xhi - xlo);
      const double y = f.top + f.plot_h() * (1.0 - (ty(s.y[i]) - ylo) / (yhi - ylo));
      points << x << ',' << y << ' ';
      ++count;
    }
    if (count == 0) continue;
    const char* colour = kPalette[k % (sizeof kPalette / sizeof *kPalette)];
    out << "<polyline class=\"line\" fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.2\" points=\""
        << points.str() << "\"><title>" << html_escape(s.label) << "</title></polyline>\n";
  }
  out << "</svg>\n";
  return out.str();
}

std::string svg_histogram(const std::vector<double>& values, int bins, const ChartOptions& options) {
  bins = std::max(1, bins);
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (double v : values) {
    if (std::isfinite(v)) { lo = std::min(lo, v); hi = std::max(hi, v); }
  }
  padded_range(lo, hi);
  std::vector<double> counts(static_cast<std::size_t>(bins), 0.0);
  for (double v : values) {
    if (!std::isfinite(v)) continue;
    auto b = static_cast<int>((v - lo) / (hi - lo) * bins);
    counts[static_cast<std::size_t>(std::clamp(b, 0, bins - 1))] += 1.0;
  }
  std::vector<std::string> labels;
  for (int b = 0; b < bins; ++b) labels.push_back(number(lo + (hi - lo) * (b + 0.5) / bins));
  return svg_bar_chart(labels, counts, options);
}

}  // namespace pointcal::app
