#pragma once
/// The reports' one model: a report is a list of sections, each built once
/// by one function from the results, then rendered for every output:
/// report.html (section_html), report.md (section_markdown) and the
/// terminal summary (section_terminal, the blocks marked for it). The PSD
/// calibration's report (report.hpp) and the contact calibration's
/// (contact_report.hpp) are both built this way.
///
/// Text is plain (UTF-8: σ, µm, χ²); the HTML renderer escapes it. Table
/// cells that read as numbers ("+0.1234", "1.2e-05", "n/a", "—") are
/// right-aligned, the others left-aligned.

#include <string>
#include <vector>

#include "pointcal/solver/link_errors.hpp"

namespace pointcal::app {

struct ReportBlock {
  enum class Kind {
    paragraph,
    warning,  ///< something the reader must act on or know (HTML class warn, "warning: " in the terminal)
    note,     ///< small print
    list,
    table,
    figure,   ///< an SVG chart: HTML only
  };
  Kind kind = Kind::paragraph;
  std::string text;                            ///< paragraph, warning, note, figure (the SVG)
  std::vector<std::string> items;              ///< list
  std::vector<std::vector<std::string>> rows;  ///< table: the first row is the header
  bool in_reports = true;                      ///< in report.html and report.md
  bool in_terminal = false;                    ///< in the terminal summary
  std::string terminal_prefix;                 ///< begins each line of this block in the terminal
};

/// One section: a title (empty: no heading) and its blocks, in order. The
/// builders append a block and return the section, so a section reads as
/// what it shows.
struct ReportSection {
  std::string title;
  std::vector<ReportBlock> blocks;

  ReportSection& paragraph(std::string text, bool terminal = false);
  ReportSection& warning(std::string text, bool terminal = false);
  ReportSection& note(std::string text);
  ReportSection& list(std::vector<std::string> items, bool terminal = false, std::string terminal_prefix = "");
  ReportSection& table(std::vector<std::vector<std::string>> rows, bool terminal = false);
  ReportSection& figure(std::string svg);
  /// A line of the terminal summary that the reports leave out (they show
  /// the same in full elsewhere).
  ReportSection& terminal_line(std::string text);
};

/// `v` printed with a printf `format` for one number ("%+.4f"); "n/a" when
/// it is not finite, which no report prints as a number.
std::string report_number(const char* format, double v);

/// The joint origin errors of `--model full` (contact or PSD data); with
/// `kept_in_terminal` the terminal lists the ones estimated (not held) too.
ReportSection origin_errors_section(const std::vector<solver::LinkParameter>& parameters, bool kept_in_terminal = false);

/// One section as an HTML fragment, as Markdown ("## title", paragraphs,
/// lists, tables; no figures), and as terminal lines (its terminal blocks
/// only: tables in aligned columns, the first one under "title:").
std::string section_html(const ReportSection& section);
std::string section_markdown(const ReportSection& section);
std::string section_terminal(const ReportSection& section);

/// `title` and the sections as one self-contained HTML page (inline style,
/// no scripts, no network), as Markdown, and as the terminal summary.
std::string sections_html(const std::string& title, const std::vector<ReportSection>& sections);
std::string sections_markdown(const std::string& title, const std::vector<ReportSection>& sections);
std::string sections_terminal(const std::vector<ReportSection>& sections);

/// The reports' stylesheet (inline in every HTML page pointcal writes).
const char* report_style();

}  // namespace pointcal::app
