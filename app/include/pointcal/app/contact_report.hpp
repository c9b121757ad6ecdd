#pragma once
/// The report of a contact (ball-in-socket) calibration: report.md and
/// report.html with the same sections, built once (contact_report_sections)
/// and rendered twice: the verdict, the offsets, the joint origin errors
/// (`--model full`), the ball centre, the per-socket scatter, the distance
/// errors, the postures set aside, the warnings, and what to hand the robot.

#include <filesystem>
#include <string>
#include <vector>

#include "pointcal/app/contact_job.hpp"

namespace pointcal::app {

/// One section: a title, paragraphs, an optional table (first row the header).
struct ReportSection {
  std::string title;
  std::vector<std::string> paragraphs;
  std::vector<std::vector<std::string>> table;
};

/// The joint origin errors of `--model full` (contact or PSD data) as a section.
ReportSection origin_errors_section(const std::vector<solver::LinkParameter>& parameters);

/// One section as Markdown ("## title", paragraphs, a table) and as an HTML fragment.
std::string section_markdown(const ReportSection& section);
std::string section_html(const ReportSection& section);

std::vector<ReportSection> contact_report_sections(const ContactJob& job, const std::filesystem::path& dataset_dir);

/// `title` and the sections as Markdown, and as one self-contained HTML page.
std::string sections_markdown(const std::string& title, const std::vector<ReportSection>& sections);
std::string sections_html(const std::string& title, const std::vector<ReportSection>& sections);

}  // namespace pointcal::app
