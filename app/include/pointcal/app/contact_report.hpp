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
#include "pointcal/app/report_section.hpp"

namespace pointcal::app {

/// The report's sections (report_section.hpp renders them).
std::vector<ReportSection> contact_report_sections(const ContactJob& job, const std::filesystem::path& dataset_dir);

}  // namespace pointcal::app
