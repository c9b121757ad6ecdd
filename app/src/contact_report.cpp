#include "pointcal/app/contact_report.hpp"

#include <cstdio>
#include <sstream>

#include "pointcal/app/report.hpp"
#include "pointcal/app/svg_chart.hpp"

namespace pointcal::app {
namespace {

std::string fmt(const char* format, double v) {
  char text[64];
  std::snprintf(text, sizeof text, format, v);
  return text;
}

std::string sigma_text(const std::optional<double>& sigma, const char* format) {
  return sigma ? fmt(format, *sigma) : "held";
}

ReportSection verdict_section(const ContactJob& job, const std::filesystem::path& dataset_dir) {
  const solver::ContactResult& r = job.result;
  ReportSection s{"Verdict", {}, {}};
  s.paragraphs.push_back(job.accepted() ? "ACCEPTED: the fit agrees with the stated noise."
                                        : "REJECTED: do not apply these results. " + job.rejection);
  std::ostringstream text;
  text << "Dataset " << dataset_dir.string() << ": " << job.problem.records.size() << " postures, "
       << job.problem.socket_names.size() << " sockets; model " << (r.link_parameters.empty() ? "offsets" : "full")
       << "; " << r.status << " in " << r.iterations << " iterations; reduced chi2 " << fmt("%.3g", r.reduced_chi2)
       << " (" << r.dof << " degrees of freedom); noise: joints " << fmt("%.3g", job.problem.joint_noise_rad)
       << " rad, ball play " << fmt("%.3g", job.problem.contact_noise_mm) << " mm.";
  s.paragraphs.push_back(text.str());
  if (job.held_out)
    s.paragraphs.push_back("Held out (" + std::to_string(job.held_out->folds) + " " + job.held_out->scheme +
                           " folds, mean distance of the balls the fit did not see): full " +
                           fmt("%.3f", job.held_out->full_mm) + " mm, offsets " + fmt("%.3f", job.held_out->offsets_mm) +
                           " mm" + (job.held_out->full_is_worse() ? ": the full model is worse and is rejected." : "."));
  return s;
}

ReportSection offsets_section(const solver::ContactResult& r) {
  ReportSection s{"Joint offsets (true angle = reading + offset)", {}, {{"joint", "offset rad", "sigma rad", "status"}}};
  for (int i = 0; i < static_cast<int>(r.offsets_rad.size()); ++i)
    s.table.push_back({std::to_string(i + 1), fmt("%+.6f", r.offsets_rad[i]), sigma_text(r.offsets_sigma_rad[i], "%.6f"),
                       r.identifiability[static_cast<std::size_t>(i)]});
  return s;
}

}  // namespace

ReportSection origin_errors_section(const std::vector<solver::LinkParameter>& parameters) {
  ReportSection s{"Joint origin errors (--model full)", {}, {{"parameter", "value", "sigma", "unit", "status"}}};
  s.paragraphs.push_back("Per joint, the translation of its origin frame (x, y, z) and the tilt of its axis (tilt_u, "
                         "tilt_v); held ones are combinations of the others the data cannot tell apart.");
  for (const solver::LinkParameter& p : parameters)
    s.table.push_back({p.name, fmt("%+.4f", p.value), p.held ? "held" : p.sigma ? fmt("%.4f", *p.sigma) : "no sigma",
                       p.component < 3 ? "mm" : "rad", p.identifiability});
  return s;
}

namespace {

ReportSection ball_section(const ContactJob& job) {
  const solver::ContactResult& r = job.result;
  ReportSection s{"Ball centre (tip frame)", {}, {{"axis", "mm", "sigma mm"}}};
  const char* axes[3] = {"x", "y", "z"};
  const char* no_sigma = job.problem.tool_tolerance_mm ? "no sigma (covariance failed)" : "exact (not estimated)";
  for (int c = 0; c < 3; ++c)
    s.table.push_back({axes[c], fmt("%+.4f", r.tool_point_tip_mm[c]),
                       r.tool_point_sigma_mm ? fmt("%.4f", (*r.tool_point_sigma_mm)[c]) : no_sigma});
  return s;
}

ReportSection sockets_section(const solver::ContactResult& r) {
  ReportSection s{"Sockets: how well the postures agree",
                  {"Scatter: the mean distance of a socket's balls from their own mean (the recordings' usual metric)."},
                  {{"socket", "postures", "x mm", "y mm", "z mm", "scatter mm", "rms mm"}}};
  for (const solver::SocketScatter& k : r.sockets)
    s.table.push_back({k.socket, std::to_string(k.records), fmt("%.3f", k.position_base_mm.x()),
                       fmt("%.3f", k.position_base_mm.y()), fmt("%.3f", k.position_base_mm.z()),
                       fmt("%.4f", k.mean_distance_mm), fmt("%.4f", k.rms_residual_mm)});
  return s;
}

ReportSection distances_section(const solver::ContactResult& r) {
  ReportSection s{"Known distances", {}, {{"between", "nominal mm", "estimated mm", "error mm"}}};
  if (r.distances.empty()) s.paragraphs.push_back("No known distances in the dataset.");
  for (const solver::DistanceError& d : r.distances)
    s.table.push_back({d.socket_a + " - " + d.socket_b, fmt("%.3f", d.nominal_mm), fmt("%.4f", d.estimated_mm),
                       fmt("%+.4f", d.estimated_mm - d.nominal_mm)});
  return s;
}

ReportSection outliers_section(const ContactJob& job) {
  ReportSection s{"Postures set aside", {}, {}};
  if (job.outliers.empty()) s.paragraphs.push_back("None: every posture agrees with the others within the noise.");
  if (!job.outliers.empty()) s.table.push_back({"record", "why"});
  for (const solver::SetAside& o : job.outliers) s.table.push_back({std::to_string(o.record_id), o.reason});
  return s;
}

ReportSection handover_section(const ContactJob& job) {
  ReportSection s{"Hand it to the robot", {}, {}};
  if (!job.accepted()) {
    s.paragraphs.push_back("Nothing: a rejected result is not handed over (no calibrated.urdf).");
    return s;
  }
  s.paragraphs.push_back(job.calibrated_urdf_path.string() + ": the robot's URDF with every estimate folded in; its tip "
                         "link is the ball centre. FK with the raw joint readings is the calibrated model's.");
  if (!job.result.gauges.empty()) {
    std::string gauges;
    for (const std::string& g : job.result.gauges) gauges += (gauges.empty() ? "" : ", ") + g;
    s.paragraphs.push_back("Not determined by these data (" + gauges + "): re-teach the work object and the tool "
                           "frame, which absorb them.");
  }
  return s;
}

}  // namespace

std::vector<ReportSection> contact_report_sections(const ContactJob& job, const std::filesystem::path& dataset_dir) {
  const solver::ContactResult& r = job.result;
  std::vector<ReportSection> sections{verdict_section(job, dataset_dir), offsets_section(r)};
  if (!r.link_parameters.empty()) sections.push_back(origin_errors_section(r.link_parameters));
  sections.push_back(ball_section(job));
  sections.push_back(sockets_section(r));
  sections.push_back(distances_section(r));
  sections.push_back(outliers_section(job));
  if (!r.warnings.empty()) sections.push_back({"Warnings", r.warnings, {}});
  sections.push_back(handover_section(job));
  return sections;
}

std::string section_markdown(const ReportSection& s) {
  std::ostringstream out;
  out << "\n## " << s.title << "\n\n";
  for (const std::string& p : s.paragraphs) out << p << "\n\n";
  for (std::size_t row = 0; row < s.table.size(); ++row) {
    out << "|";
    for (const std::string& cell : s.table[row]) out << " " << cell << " |";
    out << "\n";
    if (row == 0) {
      out << "|";
      for (std::size_t c = 0; c < s.table[row].size(); ++c) out << "---|";
      out << "\n";
    }
  }
  return out.str();
}

std::string section_html(const ReportSection& s) {
  std::ostringstream h;
  h << "<h2>" << html_escape(s.title) << "</h2>\n";
  for (const std::string& p : s.paragraphs) h << "<p>" << html_escape(p) << "</p>\n";
  if (s.table.empty()) return h.str();
  h << "<table>";
  for (std::size_t row = 0; row < s.table.size(); ++row) {
    h << "<tr>";
    for (const std::string& cell : s.table[row])
      h << (row == 0 ? "<th class=\"l\">" : "<td class=\"l\">") << html_escape(cell) << (row == 0 ? "</th>" : "</td>");
    h << "</tr>";
  }
  h << "</table>\n";
  return h.str();
}

std::string sections_markdown(const std::string& title, const std::vector<ReportSection>& sections) {
  std::string out = "# " + title + "\n";
  for (const ReportSection& s : sections) out += section_markdown(s);
  return out;
}

std::string sections_html(const std::string& title, const std::vector<ReportSection>& sections) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" << html_escape(title)
    << "</title>\n<style>" << report_style() << "</style></head><body>\n<h1>" << html_escape(title) << "</h1>\n";
  for (const ReportSection& s : sections) h << section_html(s);
  h << "</body></html>\n";
  return h.str();
}

}  // namespace pointcal::app
