#include "pointcal/app/report_section.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "pointcal/app/svg_chart.hpp"

namespace pointcal::app {
namespace {

const char* const kStyle = R"(body{font-family:Helvetica,Arial,sans-serif;max-width:1000px;margin:24px auto;color:#222;line-height:1.4}
h1{font-size:22px;margin-bottom:4px}h2{font-size:17px;border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:28px}
table{border-collapse:collapse;margin:8px 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f2f2f2}td.l,th.l{text-align:left}.warn{color:#a40}.bad{color:#b00;font-weight:bold}.ok{color:#070}
.note{font-size:12px;color:#555}svg.chart{display:block;margin:6px 0;max-width:100%;height:auto}
@media print{body{margin:0;max-width:none}h2{page-break-after:avoid}svg.chart{page-break-inside:avoid}})";

ReportBlock block(ReportBlock::Kind kind, std::string text, bool terminal) {
  ReportBlock b;
  b.kind = kind;
  b.text = std::move(text);
  b.in_terminal = terminal;
  return b;
}

// A cell that reads as a number, or stands for a missing one: right-aligned.
bool numeric_cell(const std::string& cell) {
  if (cell.empty() || cell == "n/a" || cell == "—") return true;
  char* end = nullptr;
  std::strtod(cell.c_str(), &end);
  return end != cell.c_str() && *end == '\0';
}

// The display width of UTF-8 text: its code points (σ and µ are one column each).
std::size_t columns(const std::string& text) {
  return static_cast<std::size_t>(std::count_if(text.begin(), text.end(), [](char c) {
    return (static_cast<unsigned char>(c) & 0xC0) != 0x80;
  }));
}

std::string markdown_cell(const std::string& cell) {
  std::string out;
  for (char c : cell) {
    if (c == '|') out += '\\';
    out += c;
  }
  return out;
}

void table_html(std::ostringstream& h, const std::vector<std::vector<std::string>>& rows) {
  h << "<table>";
  for (std::size_t r = 0; r < rows.size(); ++r) {
    h << "<tr>";
    for (const std::string& cell : rows[r]) {
      const char* tag = r == 0 ? "th" : "td";
      h << '<' << tag << (numeric_cell(cell) && r > 0 ? "" : " class=\"l\"") << '>' << html_escape(cell) << "</"
        << tag << '>';
    }
    h << "</tr>\n";
  }
  h << "</table>\n";
}

void table_markdown(std::ostringstream& m, const std::vector<std::vector<std::string>>& rows) {
  for (std::size_t r = 0; r < rows.size(); ++r) {
    m << "|";
    for (const std::string& cell : rows[r]) m << ' ' << markdown_cell(cell) << " |";
    m << "\n";
    if (r == 0) {
      m << "|";
      for (std::size_t c = 0; c < rows[r].size(); ++c) m << "---|";
      m << "\n";
    }
  }
  m << "\n";
}

void table_terminal(std::ostringstream& s, const std::vector<std::vector<std::string>>& rows, const std::string& prefix) {
  std::vector<std::size_t> width;
  for (const auto& row : rows)
    for (std::size_t c = 0; c < row.size(); ++c) {
      if (width.size() <= c) width.push_back(0);
      width[c] = std::max(width[c], columns(row[c]));
    }
  for (const auto& row : rows) {
    std::string line = prefix;
    for (std::size_t c = 0; c < row.size(); ++c) {
      const std::string pad(width[c] - columns(row[c]), ' ');
      const bool right = numeric_cell(row[c]) && &row != &rows.front();
      line += (c ? "  " : "") + (right ? pad + row[c] : row[c] + (c + 1 < row.size() ? pad : ""));
    }
    s << line.substr(0, line.find_last_not_of(' ') + 1) << "\n";
  }
}

}  // namespace

ReportSection& ReportSection::paragraph(std::string text, bool terminal) {
  blocks.push_back(block(ReportBlock::Kind::paragraph, std::move(text), terminal));
  return *this;
}

ReportSection& ReportSection::warning(std::string text, bool terminal) {
  blocks.push_back(block(ReportBlock::Kind::warning, std::move(text), terminal));
  return *this;
}

ReportSection& ReportSection::note(std::string text) {
  blocks.push_back(block(ReportBlock::Kind::note, std::move(text), false));
  return *this;
}

ReportSection& ReportSection::list(std::vector<std::string> items, bool terminal, std::string terminal_prefix) {
  ReportBlock b = block(ReportBlock::Kind::list, "", terminal);
  b.items = std::move(items);
  b.terminal_prefix = std::move(terminal_prefix);
  blocks.push_back(std::move(b));
  return *this;
}

ReportSection& ReportSection::table(std::vector<std::vector<std::string>> rows, bool terminal) {
  ReportBlock b = block(ReportBlock::Kind::table, "", terminal);
  b.rows = std::move(rows);
  blocks.push_back(std::move(b));
  return *this;
}

ReportSection& ReportSection::figure(std::string svg) {
  blocks.push_back(block(ReportBlock::Kind::figure, std::move(svg), false));
  return *this;
}

ReportSection& ReportSection::terminal_line(std::string text) {
  ReportBlock b = block(ReportBlock::Kind::paragraph, std::move(text), true);
  b.in_reports = false;
  blocks.push_back(std::move(b));
  return *this;
}

std::string report_number(const char* format, double v) {
  if (!std::isfinite(v)) return "n/a";
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

ReportSection origin_errors_section(const std::vector<solver::LinkParameter>& parameters, bool kept_in_terminal) {
  ReportSection s{"Joint origin errors (--model full)", {}};
  int held = 0, identified = 0;
  for (const solver::LinkParameter& p : parameters) {
    held += p.held;
    identified += p.identifiable;
  }
  s.paragraph("model full: " + std::to_string(static_cast<int>(parameters.size()) - held) + " of " +
                  std::to_string(parameters.size()) + " joint origin errors estimated (" + std::to_string(identified) +
                  " identified, the rest weak or mostly their priors), " + std::to_string(held) +
                  " held (the records cannot determine them)",
              true);
  s.paragraph("Per joint, the translation of its origin frame (x, y, z) and the tilt of its axis (tilt_u, tilt_v); "
              "held ones are combinations of the others the data cannot tell apart.");
  std::vector<std::vector<std::string>> rows{{"parameter", "value", "sigma", "unit", "status"}}, kept{rows.front()};
  for (const solver::LinkParameter& p : parameters) {
    rows.push_back({p.name, report_number("%+.4f", p.value),
                    p.held ? "held" : p.sigma ? report_number("%.4f", *p.sigma) : "no sigma", p.component < 3 ? "mm" : "rad",
                    p.identifiability});
    if (!p.held) kept.push_back(rows.back());
  }
  s.table(std::move(rows));
  if (kept_in_terminal && kept.size() > 1) {
    s.table(std::move(kept), true);
    s.blocks.back().in_reports = false;  // the reports show every row above
  }
  return s;
}

std::string section_html(const ReportSection& section) {
  std::ostringstream h;
  if (!section.title.empty()) h << "<h2>" << html_escape(section.title) << "</h2>\n";
  for (const ReportBlock& b : section.blocks) {
    if (!b.in_reports) continue;
    switch (b.kind) {
      case ReportBlock::Kind::paragraph: h << "<p>" << html_escape(b.text) << "</p>\n"; break;
      case ReportBlock::Kind::warning: h << "<p class=\"warn\">" << html_escape(b.text) << "</p>\n"; break;
      case ReportBlock::Kind::note: h << "<p class=\"note\">" << html_escape(b.text) << "</p>\n"; break;
      case ReportBlock::Kind::list:
        h << "<ul>";
        for (const std::string& item : b.items) h << "<li>" << html_escape(item) << "</li>";
        h << "</ul>\n";
        break;
      case ReportBlock::Kind::table: table_html(h, b.rows); break;
      case ReportBlock::Kind::figure: h << b.text; break;
    }
  }
  return h.str();
}

std::string section_markdown(const ReportSection& section) {
  std::ostringstream m;
  if (!section.title.empty()) m << "## " << section.title << "\n\n";
  for (const ReportBlock& b : section.blocks) {
    if (!b.in_reports) continue;
    switch (b.kind) {
      case ReportBlock::Kind::paragraph:
      case ReportBlock::Kind::note: m << b.text << "\n\n"; break;
      case ReportBlock::Kind::warning: m << "> warning: " << b.text << "\n\n"; break;
      case ReportBlock::Kind::list:
        for (const std::string& item : b.items) m << "- " << item << "\n";
        m << "\n";
        break;
      case ReportBlock::Kind::table: table_markdown(m, b.rows); break;
      case ReportBlock::Kind::figure: break;
    }
  }
  return m.str();
}

std::string section_terminal(const ReportSection& section) {
  std::ostringstream s;
  bool titled = section.title.empty();
  for (const ReportBlock& b : section.blocks) {
    if (!b.in_terminal) continue;
    if (b.kind == ReportBlock::Kind::table && !titled) {  // a table says what it is
      s << section.title << ":\n";
      titled = true;
    }
    switch (b.kind) {
      case ReportBlock::Kind::paragraph:
      case ReportBlock::Kind::note: s << b.terminal_prefix << b.text << "\n"; break;
      case ReportBlock::Kind::warning: s << "warning: " << b.text << "\n"; break;
      case ReportBlock::Kind::list:
        for (const std::string& item : b.items) s << b.terminal_prefix << item << "\n";
        break;
      case ReportBlock::Kind::table: table_terminal(s, b.rows, b.terminal_prefix); break;
      case ReportBlock::Kind::figure: break;
    }
  }
  return s.str();
}

std::string sections_html(const std::string& title, const std::vector<ReportSection>& sections) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << html_escape(title)
    << "</title>\n<style>" << kStyle << "</style></head><body>\n<h1>" << html_escape(title) << "</h1>\n";
  for (const ReportSection& s : sections) h << section_html(s);
  h << "<p class=\"note\">pointcal · units mm and rad · T_a_b maps frame b to frame a.</p>\n</body></html>\n";
  return h.str();
}

std::string sections_markdown(const std::string& title, const std::vector<ReportSection>& sections) {
  std::string out = "# " + title + "\n\n";
  for (const ReportSection& s : sections) out += section_markdown(s);
  return out;
}

std::string sections_terminal(const std::vector<ReportSection>& sections) {
  std::string out;
  for (const ReportSection& s : sections) out += section_terminal(s);
  return out;
}

const char* report_style() { return kStyle; }

}  // namespace pointcal::app
