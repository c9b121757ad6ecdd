#include "pointcal/app/contact_report.hpp"

#include <sstream>

namespace pointcal::app {
namespace {

std::string fmt(const char* format, double v) { return report_number(format, v); }

std::string sigma_text(const std::optional<double>& sigma, const char* format) {
  return sigma ? fmt(format, *sigma) : "held";
}

ReportSection verdict_section(const ContactJob& job, const std::filesystem::path& dataset_dir) {
  const solver::ContactResult& r = job.result;
  ReportSection s{"Verdict", {}};
  s.paragraph(job.accepted() ? "ACCEPTED: the fit agrees with the stated noise."
                             : "REJECTED: do not apply these results. " + job.rejection,
              true);
  std::ostringstream text;
  text << "Dataset " << dataset_dir.string() << ": " << job.problem.records.size() << " postures, "
       << job.problem.socket_names.size() << " sockets; --model " << (r.link_parameters.empty() ? "offsets" : "full")
       << "; " << r.status << " in " << r.iterations << " iterations; reduced chi2 " << fmt("%.3g", r.reduced_chi2)
       << " (" << r.dof << " degrees of freedom); noise: joints " << fmt("%.3g", job.problem.joint_noise_rad)
       << " rad, ball play " << fmt("%.3g", job.problem.contact_noise_mm) << " mm.";
  s.paragraph(text.str(), true);
  if (job.held_out)
    s.paragraph("Held out (" + std::to_string(job.held_out->folds) + " " + job.held_out->scheme +
                " folds, mean distance of the balls the fit did not see): full " + fmt("%.3f", job.held_out->full_mm) +
                " mm, offsets " + fmt("%.3f", job.held_out->offsets_mm) + " mm" +
                (job.held_out->full_is_worse() ? ": the full model is worse and is rejected." : "."),
                true);
  return s;
}

ReportSection offsets_section(const solver::ContactResult& r) {
  std::vector<std::vector<std::string>> rows{{"joint", "offset rad", "sigma rad", "status"}};
  for (int i = 0; i < static_cast<int>(r.offsets_rad.size()); ++i)
    rows.push_back({std::to_string(i + 1), fmt("%+.6f", r.offsets_rad[i]), sigma_text(r.offsets_sigma_rad[i], "%.6f"),
                    r.identifiability[static_cast<std::size_t>(i)]});
  return ReportSection{"Joint offsets (true angle = reading + offset)", {}}.table(std::move(rows), true);
}


ReportSection ball_section(const ContactJob& job) {
  const solver::ContactResult& r = job.result;
  std::vector<std::vector<std::string>> rows{{"axis", "mm", "sigma mm"}};
  const char* axes[3] = {"x", "y", "z"};
  const char* no_sigma = job.problem.tool_tolerance_mm ? "no sigma (covariance failed)" : "exact (not estimated)";
  for (int c = 0; c < 3; ++c)
    rows.push_back({axes[c], fmt("%+.4f", r.tool_point_tip_mm[c]),
                    r.tool_point_sigma_mm ? fmt("%.4f", (*r.tool_point_sigma_mm)[c]) : no_sigma});
  return ReportSection{"Ball centre (tip frame)", {}}.table(std::move(rows), true);
}

ReportSection sockets_section(const solver::ContactResult& r) {
  std::vector<std::vector<std::string>> rows{{"socket", "postures", "x mm", "y mm", "z mm", "scatter mm", "rms mm"}};
  for (const solver::SocketScatter& k : r.sockets)
    rows.push_back({k.socket, std::to_string(k.records), fmt("%.3f", k.position_base_mm.x()),
                    fmt("%.3f", k.position_base_mm.y()), fmt("%.3f", k.position_base_mm.z()),
                    fmt("%.4f", k.mean_distance_mm), fmt("%.4f", k.rms_residual_mm)});
  return ReportSection{"Sockets: how well the postures agree", {}}
      .paragraph("Scatter: the mean distance of a socket's balls from their own mean (the recordings' usual metric).")
      .table(std::move(rows), true);
}

ReportSection distances_section(const solver::ContactResult& r) {
  ReportSection s{"Known distances", {}};
  if (r.distances.empty()) return s.paragraph("No known distances in the dataset.");
  std::vector<std::vector<std::string>> rows{{"between", "nominal mm", "estimated mm", "error mm"}};
  for (const solver::DistanceError& d : r.distances)
    rows.push_back({"distance " + d.socket_a + " - " + d.socket_b, fmt("%.3f", d.nominal_mm),
                    fmt("%.4f", d.estimated_mm), fmt("%+.4f", d.estimated_mm - d.nominal_mm)});
  return s.table(std::move(rows), true);
}

ReportSection outliers_section(const ContactJob& job) {
  ReportSection s{"Postures set aside", {}};
  if (job.outliers.empty()) return s.paragraph("None: every posture agrees with the others within the noise.");
  std::vector<std::vector<std::string>> rows{{"record", "why"}};
  for (const solver::SetAside& o : job.outliers) rows.push_back({std::to_string(o.record_id), o.reason});
  return s.table(std::move(rows), true);
}

ReportSection handover_section(const ContactJob& job) {
  ReportSection s{"Hand it to the robot", {}};
  if (!job.accepted()) return s.paragraph("Nothing: a rejected result is not handed over (no calibrated.urdf).");
  s.paragraph(job.calibrated_urdf_path.string() + ": the robot's URDF with every estimate folded in; its tip "
              "link is the ball centre. FK with the raw joint readings is the calibrated model's.");
  if (!job.result.gauges.empty()) {
    std::string gauges;
    for (const std::string& g : job.result.gauges) gauges += (gauges.empty() ? "" : ", ") + g;
    s.paragraph("Not determined by these data (" + gauges + "): re-teach the work object and the tool frame, which "
                "absorb them.");
  }
  return s;
}

}  // namespace

std::vector<ReportSection> contact_report_sections(const ContactJob& job, const std::filesystem::path& dataset_dir) {
  const solver::ContactResult& r = job.result;
  std::vector<ReportSection> sections{verdict_section(job, dataset_dir), offsets_section(r)};
  if (!r.link_parameters.empty()) sections.push_back(origin_errors_section(r.link_parameters, true));
  sections.push_back(ball_section(job));
  sections.push_back(sockets_section(r));
  sections.push_back(distances_section(r));
  sections.push_back(outliers_section(job));
  if (!r.warnings.empty()) {
    ReportSection warnings{"Warnings", {}};
    for (const std::string& w : r.warnings) warnings.warning(w, true);
    sections.push_back(std::move(warnings));
  }
  sections.push_back(handover_section(job));
  return sections;
}

}  // namespace pointcal::app
