#include "pointcal/app/report.hpp"
#include "report_verdict.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>
#include <sstream>
#include <stdexcept>

#include "pointcal/app/contact_report.hpp"
#include "pointcal/app/svg_chart.hpp"

namespace pointcal::app {
namespace {

constexpr double kMrad = 1e3;
constexpr double kDeg = 180.0 / M_PI;
constexpr double kUm = 1e3;

std::string fmt(const char* format, double v) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

void require(const ReportInputs& in) {
  if (!in.dataset || !in.result) throw std::invalid_argument("report: a dataset and a result are required");
}

std::optional<Eigen::VectorXd> true_offsets(const ReportInputs& in) {
  if (in.dataset->ground_truth && in.dataset->ground_truth->joint_offsets_rad.size() == in.result->offsets_rad.size())
    return in.dataset->ground_truth->joint_offsets_rad;
  return std::nullopt;
}

// One row of the offsets table, shared by every output format.
struct OffsetRow {
  int joint;
  double offset_rad;
  std::optional<double> sigma_rad;
  bool identifiable;
  std::string why;
  std::optional<double> truth_rad;
};

std::vector<OffsetRow> offset_rows(const ReportInputs& in) {
  const auto& r = *in.result;
  const auto truth = true_offsets(in);
  std::vector<OffsetRow> rows;
  for (Eigen::Index i = 0; i < r.offsets_rad.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    rows.push_back({static_cast<int>(i) + 1, r.offsets_rad[i], k < r.offsets_sigma_rad.size() ? r.offsets_sigma_rad[k] : std::nullopt,
                    k < r.identifiable.size() && r.identifiable[k], k < r.identifiability.size() ? r.identifiability[k] : "",
                    truth ? std::optional<double>((*truth)[i]) : std::nullopt});
  }
  return rows;
}

std::string error_over_sigma(const OffsetRow& row) {
  if (!row.truth_rad || !row.sigma_rad || !row.identifiable || *row.sigma_rad <= 0) return "";
  return fmt("%+.2f", (row.offset_rad - *row.truth_rad) / *row.sigma_rad);
}

// Session totals from the records' alignment blocks.
struct SessionTotals {
  int poses_with_log = 0;
  int moves = 0;
  double seconds = 0.0;
  std::vector<int> moves_per_pose;
};

SessionTotals session_totals(const datasets::Dataset& d) {
  SessionTotals t;
  for (const auto& rec : d.records) {
    if (!rec.alignment) continue;
    ++t.poses_with_log;
    t.moves += rec.alignment->moves;
    t.seconds += rec.alignment->seconds;
    t.moves_per_pose.push_back(rec.alignment->moves);
  }
  return t;
}

double median(std::vector<int> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string translation_text(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d t = T.translation();
  return "(" + fmt("%.3f", t.x()) + ", " + fmt("%.3f", t.y()) + ", " + fmt("%.3f", t.z()) + ") mm";
}

double rotation_angle_deg(const Eigen::Matrix3d& R) {
  return Eigen::AngleAxisd(R).angle() * kDeg;
}

const char* const kStyle = R"(body{font-family:Helvetica,Arial,sans-serif;max-width:1000px;margin:24px auto;color:#222;line-height:1.4}
h1{font-size:22px;margin-bottom:4px}h2{font-size:17px;border-bottom:1px solid #ccc;padding-bottom:3px;margin-top:28px}
table{border-collapse:collapse;margin:8px 0;font-size:13px}td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}
th{background:#f2f2f2}td.l,th.l{text-align:left}.warn{color:#a40}.bad{color:#b00;font-weight:bold}.ok{color:#070}
.note{font-size:12px;color:#555}svg.chart{display:block;margin:6px 0;max-width:100%;height:auto}
@media print{body{margin:0;max-width:none}h2{page-break-after:avoid}svg.chart{page-break-inside:avoid}})";

}  // namespace

namespace {

// Offsets: value, sigma, identifiability (and the truth in simulation), gauges, correlations, warnings.
void offsets_html(std::ostringstream& h, const ReportInputs& in) {
  [[maybe_unused]] const auto& d = *in.dataset;
  [[maybe_unused]] const auto& r = *in.result;
  const auto rows = offset_rows(in);
  const bool simulated = true_offsets(in).has_value();
  h << "<h2>Offsets</h2>\n<p>Add these to the controller's zero (true angle = reading + offset). "
       "&sigma; is 1-sigma from the covariance of the whitened problem.</p>\n<table><tr><th>joint</th>"
       "<th>offset [mrad]</th><th>&sigma; [mrad]</th><th>offset [deg]</th><th>&sigma; [deg]</th>"
       "<th class=\"l\">identifiable</th>";
  if (simulated) h << "<th>truth [mrad]</th><th>error [mrad]</th><th>error / &sigma;</th>";
  h << "</tr>\n";
  for (const auto& row : rows) {
    h << "<tr><td>" << row.joint << "</td>";
    if (row.identifiable) {
      h << "<td>" << fmt("%+.4f", row.offset_rad * kMrad) << "</td><td>"
        << (row.sigma_rad ? fmt("%.4f", *row.sigma_rad * kMrad) : "n/a") << "</td><td>"
        << fmt("%+.5f", row.offset_rad * kDeg) << "</td><td>" << (row.sigma_rad ? fmt("%.5f", *row.sigma_rad * kDeg) : "n/a")
        << "</td><td class=\"l ok\">yes</td>";
    } else {
      h << "<td>&mdash;</td><td>&mdash;</td><td>&mdash;</td><td>&mdash;</td><td class=\"l warn\">no: "
        << html_escape(row.why) << "</td>";
    }
    if (simulated) {
      h << "<td>" << fmt("%+.4f", *row.truth_rad * kMrad) << "</td><td>"
        << (row.identifiable ? fmt("%+.4f", (row.offset_rad - *row.truth_rad) * kMrad) : "&mdash;") << "</td><td>"
        << error_over_sigma(row) << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n";
  if (!r.gauges.empty()) {
    h << "<p>Held fixed because the data cannot determine them (found from the Jacobian's null space):</p><ul>";
    for (const auto& g : r.gauges) h << "<li>" << html_escape(g) << "</li>";
    h << "</ul>\n";
  }
  if (!r.strong_correlations.empty()) {
    h << "<p>Correlations above 0.9 (these parameters trade off against each other):</p><table><tr><th class=\"l\">"
         "parameter</th><th class=\"l\">parameter</th><th>&rho;</th></tr>\n";
    for (const auto& c : r.strong_correlations)
      h << "<tr><td class=\"l\">" << html_escape(c.first) << "</td><td class=\"l\">" << html_escape(c.second)
        << "</td><td>" << fmt("%+.3f", c.rho) << "</td></tr>\n";
    h << "</table>\n";
  } else {
    h << "<p>No pair of estimated parameters is correlated above 0.9.</p>\n";
  }
  if (!r.warnings.empty()) {
    h << "<p class=\"warn\">Warnings:</p><ul>";
    for (const auto& w : r.warnings) h << "<li class=\"warn\">" << html_escape(w) << "</li>";
    h << "</ul>\n";
  }
}

// Fit: records, residual, chi-square, condition, the fixture pose against vision and the truth.
void fit_html(std::ostringstream& h, const ReportInputs& in) {
  [[maybe_unused]] const auto& d = *in.dataset;
  [[maybe_unused]] const auto& r = *in.result;
  h << "<h2>Fit</h2>\n<table><tr><th class=\"l\">records used</th><td>" << r.records_used
    << "</td></tr><tr><th class=\"l\">residual RMS at the PSDs</th><td>" << fmt("%.3f", r.residual_rms_mm * kUm)
    << " &micro;m</td></tr><tr><th class=\"l\">&chi;&sup2; / dof</th><td>" << fmt("%.2f", r.chi2) << " / " << r.dof
    << " = " << fmt("%.3f", r.reduced_chi2) << "</td></tr><tr><th class=\"l\">condition number</th><td>"
    << fmt("%.3g", r.condition_number) << "</td></tr>";
  const Eigen::Isometry3d& F = r.T_base_fixture;
  h << "<tr><th class=\"l\">T_base_fixture</th><td>" << translation_text(F) << "</td></tr>";
  if (in.vision && in.vision->T_base_fixture) {
    const Eigen::Isometry3d D = in.vision->T_base_fixture->inverse() * F;
    h << "<tr><th class=\"l\">vision estimate vs solved</th><td>" << fmt("%.3f", D.translation().norm()) << " mm, "
      << fmt("%.3f", rotation_angle_deg(D.linear())) << "&deg;</td></tr>";
  }
  if (d.ground_truth) {
    const Eigen::Isometry3d D = d.ground_truth->T_base_fixture.inverse() * F;
    h << "<tr><th class=\"l\">solved vs true fixture pose</th><td>" << fmt("%.4f", D.translation().norm()) << " mm, "
      << fmt("%.4f", rotation_angle_deg(D.linear())) << "&deg;</td></tr>";
  }
  h << "</table>\n<p class=\"note\">&chi;&sup2;/dof near 1 means the noise model (PSD and joint-reading noise) "
       "explains the residuals; well above 1, the model or the data has an error the &sigma; do not cover.</p>\n";
}

// Residuals per record and PSD, and the alignment of each pose.
void records_html(std::ostringstream& h, const ReportInputs& in) {
  [[maybe_unused]] const auto& d = *in.dataset;
  [[maybe_unused]] const auto& r = *in.result;
  {
    std::vector<std::string> labels;
    std::vector<double> values;
    std::vector<double> whitened;
    for (const auto& rec : r.records) {
      for (const auto& p : rec.psds) {
        labels.push_back(std::to_string(rec.record_id) + ":" + p.psd);
        values.push_back(p.residual_mm.norm() * kUm);
      }
      whitened.push_back(rec.whitened_norm);
    }
    h << "<h2>Residuals per record and PSD</h2>\n"
      << svg_bar_chart(labels, values, {.title = "|predicted - read| per record and PSD", .x_label = "record:PSD",
                                        .y_label = "um"})
      << svg_histogram(whitened, 20, {.title = "Whitened residual norm per record", .x_label = "sigmas", .y_label = "records"});
    if (!r.downweighted_records.empty()) {
      h << "<p class=\"warn\">The robust loss down-weighted records:";
      for (int id : r.downweighted_records) h << ' ' << id;
      h << "</p>\n";
    } else {
      h << "<p>No record was down-weighted.</p>\n";
    }
    h << "<table><tr><th>record</th><th class=\"l\">target</th><th class=\"l\">PSD</th><th>x [&micro;m]</th>"
         "<th>y [&micro;m]</th><th>whitened norm</th><th>loss weight</th></tr>\n";
    for (const auto& rec : r.records) {
      for (std::size_t k = 0; k < rec.psds.size(); ++k) {
        const auto& p = rec.psds[k];
        h << "<tr><td>" << rec.record_id << "</td><td class=\"l\">" << html_escape(rec.target) << "</td><td class=\"l\">"
          << html_escape(p.psd) << "</td><td>" << fmt("%+.2f", p.residual_mm.x() * kUm) << "</td><td>"
          << fmt("%+.2f", p.residual_mm.y() * kUm) << "</td><td>" << (k == 0 ? fmt("%.2f", rec.whitened_norm) : "")
          << "</td><td>" << (k == 0 ? fmt("%.2f", rec.loss_weight) : "") << "</td></tr>\n";
      }
    }
    h << "</table>\n";
  }

  // --- Alignment
  {
    const SessionTotals totals = session_totals(d);
    h << "<h2>Alignment</h2>\n";
    if (totals.poses_with_log == 0) {
      h << "<p>The dataset records no alignment log.</p>\n";
    } else {
      std::vector<Series> series;
      for (const auto& rec : d.records) {
        if (!rec.alignment || rec.alignment->error_mm.empty()) continue;
        Series s{"record " + std::to_string(rec.id) + " (" + rec.target + ")", {}, {}};
        for (std::size_t i = 0; i < rec.alignment->error_mm.size(); ++i) {
          s.x.push_back(double(i + 1));
          s.y.push_back(rec.alignment->error_mm[i] * kUm);
        }
        series.push_back(std::move(s));
      }
      h << svg_line_chart(series, {.title = "Chain error after each fine step, every pose", .x_label = "fine step",
                                   .y_label = "um (log)", .log_y = true})
        << "<p>" << totals.poses_with_log << " poses, " << totals.moves << " robot moves (median "
        << fmt("%.1f", median(totals.moves_per_pose)) << ", max "
        << *std::max_element(totals.moves_per_pose.begin(), totals.moves_per_pose.end()) << " per pose), "
        << fmt("%.1f", totals.seconds) << " s of robot time.</p>\n<table><tr><th>record</th><th class=\"l\">target</th>"
           "<th>moves</th><th>seconds</th><th>fine steps</th><th>final error [&micro;m]</th></tr>\n";
      for (const auto& rec : d.records) {
        if (!rec.alignment) continue;
        const auto& a = *rec.alignment;
        h << "<tr><td>" << rec.id << "</td><td class=\"l\">" << html_escape(rec.target) << "</td><td>" << a.moves
          << "</td><td>" << fmt("%.2f", a.seconds) << "</td><td>" << a.error_mm.size() << "</td><td>"
          << (a.error_mm.empty() ? "n/a" : fmt("%.2f", a.error_mm.back() * kUm)) << "</td></tr>\n";
      }
      h << "</table>\n";
    }
  }
}

// Held-out validation and the predicted (and, in simulation, true) tool-point accuracy.
void validation_html(std::ostringstream& h, const ReportInputs& in) {
  [[maybe_unused]] const auto& d = *in.dataset;
  [[maybe_unused]] const auto& r = *in.result;
  h << "<h2>Validation on held-out records</h2>\n";
  if (in.validation) {
    const auto& v = *in.validation;
    std::vector<std::string> labels;
    std::vector<double> values;
    for (const auto& rec : v.records) {
      labels.push_back(std::to_string(rec.record_id));
      values.push_back(rec.rms_mm ? *rec.rms_mm * kUm : NAN);  // the chart leaves gaps for NaN
    }
    h << "<p>" << v.folds << "-fold cross-validation: each record predicted by a calibration that did not use it. "
      << "Held-out RMS " << (v.held_out_rms_mm ? fmt("%.3f", *v.held_out_rms_mm * kUm) : "n/a") << " &micro;m against "
      << fmt("%.3f", v.in_sample_rms_mm * kUm) << " &micro;m in-sample.</p>\n"
      << svg_bar_chart(labels, values, {.title = "Held-out residual RMS per record", .x_label = "record", .y_label = "um"});
    for (const auto& w : v.warnings) h << "<p class=\"warn\">" << html_escape(w) << "</p>\n";
  } else {
    h << "<p class=\"warn\">Not run: every residual above is in-sample (the records that were used to calibrate).</p>\n";
  }

  // --- Tool accuracy
  h << "<h2>Predicted tool-point accuracy</h2>\n";
  if (in.accuracy) {
    const auto& a = *in.accuracy;
    std::vector<double> sig;
    for (const auto& s : a.samples) sig.push_back(s.predicted_sigma_mm * kUm);
    h << "<p>Over " << a.samples.size() << " joint configurations drawn across the workspace, tool point 100 mm "
         "along the flange axis: the 1-sigma of its position from the offsets' covariance"
      << (a.unidentified_joints.empty() ? "" : " (joint " + a.unidentified_joints + " not identified: not included)")
      << ".</p>\n<table><tr><th class=\"l\"></th><th>mean [mm]</th><th>p95 [mm]</th><th>max [mm]</th></tr>\n"
      << "<tr><td class=\"l\">predicted &sigma;</td><td>" << fmt("%.4f", a.predicted_sigma.mean_mm) << "</td><td>"
      << fmt("%.4f", a.predicted_sigma.p95_mm) << "</td><td>" << fmt("%.4f", a.predicted_sigma.max_mm) << "</td></tr>\n";
    auto stats_row = [&](const char* name, const std::optional<solver::DistanceStats>& s) {
      if (!s) return;
      h << "<tr><td class=\"l\">" << name << "</td><td>" << fmt("%.4f", s->mean_mm) << "</td><td>"
        << fmt("%.4f", s->p95_mm) << "</td><td>" << fmt("%.4f", s->max_mm) << "</td></tr>\n";
    };
    stats_row("uncalibrated error vs true robot", a.uncalibrated);
    stats_row("calibrated error vs true robot", a.calibrated);
    if (!a.unidentified_joints.empty())
      stats_row(("calibrated, joint " + a.unidentified_joints + " from the truth").c_str(), a.identified);
    stats_row("calibrated, after re-teaching the work object (what the cell gets in its user frames)", a.registered);
    h << "</table>\n"
      << svg_histogram(sig, 20, {.title = "Predicted tool-point sigma over the workspace", .x_label = "um",
                                 .y_label = "configurations"});
    if (a.uncalibrated) {
      h << "<p class=\"note\">Errors as in ISO 9283 positioning accuracy: the distance between where each model puts "
           "the tool point and where the simulated true robot puts it, at the same readings.";
      if (!a.unidentified_joints.empty())
        h << " An offset the data cannot identify stays in the calibrated model's error; the last row shows what "
             "remains once it is known from elsewhere (for joint 1, re-teaching the base frame).";
      h << "</p>\n";
    }
  } else {
    h << "<p>Not computed.</p>\n";
  }
}
}  // namespace

std::string report_html(const ReportInputs& in) {
  require(in);
  const auto& d = *in.dataset;
  const auto& r = *in.result;
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>pointcal report: "
    << html_escape(d.robot.name) << "</title>\n<style>" << kStyle << "</style></head><body>\n";
  h << "<h1>Joint zero-offset calibration: " << html_escape(d.robot.name) << "</h1>\n<p class=\"note\">Dataset "
    << html_escape(in.dataset_dir.string()) << (in.generated_at.empty() ? "" : " &middot; " + html_escape(in.generated_at))
    << " &middot; method <b>" << html_escape(r.method) << "</b>, model <b>"
    << (r.link_parameters.empty() ? "offsets" : "full") << "</b> &middot; "
    << (r.converged ? "<span class=\"ok\">converged</span>" : "<span class=\"bad\">NOT converged</span>")
    << " after " << r.iterations << " iterations</p>\n";
  h << verdict_html(in.verdict);

  offsets_html(h, in);
  if (!r.link_parameters.empty()) h << section_html(origin_errors_section(r.link_parameters));
  fit_html(h, in);
  records_html(h, in);
  validation_html(h, in);

  // --- Images
  if (in.vision) {
    h << "<h2>Images</h2>\n<p>" << in.vision->used.size() << " used, " << in.vision->rejected.size()
      << " rejected.</p>\n";
    if (!in.vision->rejected.empty()) {
      h << "<ul>";
      for (const auto& s : in.vision->rejected) h << "<li>" << html_escape(s) << "</li>";
      h << "</ul>\n";
    }
  }

  // --- Dataset
  if (const auto lines = handover_lines(in); !lines.empty()) {
    h << "<h2>Hand it to the robot</h2>\n<ul>";
    for (const auto& line : lines) h << "<li>" << html_escape(line) << "</li>";
    h << "</ul>\n";
  }
  h << "<h2>Dataset</h2>\n<table><tr><th class=\"l\">robot</th><td class=\"l\">" << html_escape(d.robot.name) << ", "
    << d.robot.joint_count() << " joints, " << (d.robot.convention == kinematics::DhConvention::standard   ? "DH"
        : d.robot.convention == kinematics::DhConvention::modified ? "modified DH"
                                                                   : "URDF chain")
    << "</td></tr><tr><th class=\"l\">fixture</th><td class=\"l\">" << html_escape(d.fixture.name) << ": "
    << d.fixture.psds.size() << " PSDs, " << d.fixture.tags.size() << " tags, " << d.fixture.targets.size()
    << " targets</td></tr><tr><th class=\"l\">laser</th><td class=\"l\">origin (" << fmt("%.2f", d.laser.origin_flange_mm.x())
    << ", " << fmt("%.2f", d.laser.origin_flange_mm.y()) << ", " << fmt("%.2f", d.laser.origin_flange_mm.z())
    << ") mm, direction (" << fmt("%.4f", d.laser.direction_flange.x()) << ", " << fmt("%.4f", d.laser.direction_flange.y())
    << ", " << fmt("%.4f", d.laser.direction_flange.z()) << ")</td></tr>";
  if (d.camera)
    h << "<tr><th class=\"l\">camera</th><td class=\"l\">" << d.camera->width_px << " x " << d.camera->height_px
      << " px, f = " << fmt("%.1f", d.camera->fx_px) << " px</td></tr>";
  std::map<std::string, int> per_target;
  for (const auto& rec : d.records) ++per_target[rec.target];
  h << "<tr><th class=\"l\">records</th><td class=\"l\">" << d.records.size();
  for (const auto& [t, n] : per_target) h << " &middot; " << html_escape(t) << ": " << n;
  h << "</td></tr>";
  if (d.noise)
    h << "<tr><th class=\"l\">noise (1-sigma)</th><td class=\"l\">joints " << fmt("%.3g", d.noise->joint_rad)
      << " rad, PSD " << fmt("%.3g", d.noise->psd_mm * kUm) << " &micro;m</td></tr>";
  if (!d.records.empty() && d.records.front().time)
    h << "<tr><th class=\"l\">time</th><td class=\"l\">" << html_escape(*d.records.front().time) << " to "
      << html_escape(d.records.back().time.value_or("?")) << "</td></tr>";
  h << "<tr><th class=\"l\">frames</th><td class=\"l\">" << d.frames.size() << "</td></tr></table>\n";
  h << "<p class=\"note\">pointcal &middot; units mm and rad &middot; T_a_b maps frame b to frame a.</p>\n</body></html>\n";
  return h.str();
}

std::string terminal_summary(const ReportInputs& in) {
  require(in);
  const auto& r = *in.result;
  const auto rows = offset_rows(in);
  const bool simulated = true_offsets(in).has_value();
  std::ostringstream s;
  s << verdict_terminal(in.verdict);
  s << "method " << r.method << ", " << (r.converged ? "converged" : "NOT converged") << " after " << r.iterations
    << " iterations; " << r.records_used << " records; residual RMS " << fmt("%.3f", r.residual_rms_mm * kUm)
    << " um; chi2/dof " << fmt("%.3f", r.reduced_chi2) << "\n";
  if (!r.link_parameters.empty()) {
    int held = 0, identified = 0;
    for (const solver::LinkParameter& p : r.link_parameters) {
      held += p.held;
      identified += p.identifiable;
    }
    s << "model full: " << r.link_parameters.size() - static_cast<std::size_t>(held) << " of " << r.link_parameters.size()
      << " joint origin errors estimated (" << identified << " identified, the rest weak or mostly their priors), " << held
      << " held (the records cannot determine them); see the report\n";
  }
  s << "joint   offset [mrad]    sigma [mrad]   offset [deg]     sigma [deg]";
  if (simulated) s << "   truth [mrad]  err/sigma";
  s << "\n";
  for (const auto& row : rows) {
    char line[256];
    if (row.identifiable) {
      const std::string sigma_mrad = row.sigma_rad ? fmt("%.4f", *row.sigma_rad * kMrad) : "n/a";
      const std::string sigma_deg = row.sigma_rad ? fmt("%.5f", *row.sigma_rad * kDeg) : "n/a";
      std::snprintf(line, sizeof line, "%5d  %+14.4f  %14s  %+13.5f  %14s", row.joint, row.offset_rad * kMrad,
                    sigma_mrad.c_str(), row.offset_rad * kDeg, sigma_deg.c_str());
    } else {
      std::snprintf(line, sizeof line, "%5d  %14s  %14s  %13s  %14s", row.joint, "not identifiable", "", "", "");
    }
    s << line;
    if (simulated) {
      std::snprintf(line, sizeof line, "  %+13.4f  %9s", *row.truth_rad * kMrad, error_over_sigma(row).c_str());
      s << line;
    }
    if (!row.identifiable) s << "  (" << row.why << ")";
    s << "\n";
  }
  // Strong correlations are among the solver's warnings already.
  for (const auto& w : r.warnings) s << "warning: " << w << "\n";
  if (in.validation)
    s << in.validation->folds << "-fold held-out RMS " << (in.validation->held_out_rms_mm ? fmt("%.3f", *in.validation->held_out_rms_mm * kUm) : "n/a") << " um\n";
  if (in.accuracy && in.accuracy->uncalibrated && in.accuracy->calibrated) {
    s << "tool point error vs true robot, mean/p95/max mm: uncalibrated " << fmt("%.3f", in.accuracy->uncalibrated->mean_mm)
      << "/" << fmt("%.3f", in.accuracy->uncalibrated->p95_mm) << "/" << fmt("%.3f", in.accuracy->uncalibrated->max_mm)
      << ", calibrated " << fmt("%.3f", in.accuracy->calibrated->mean_mm) << "/" << fmt("%.3f", in.accuracy->calibrated->p95_mm)
      << "/" << fmt("%.3f", in.accuracy->calibrated->max_mm);
    if (in.accuracy->identified && !in.accuracy->unidentified_joints.empty())
      s << ", with joint " << in.accuracy->unidentified_joints << " known " << fmt("%.4f", in.accuracy->identified->mean_mm)
        << "/" << fmt("%.4f", in.accuracy->identified->p95_mm) << "/" << fmt("%.4f", in.accuracy->identified->max_mm);
    if (in.accuracy->registered)
      s << "; after re-teaching the work object (what the cell gets) " << fmt("%.4f", in.accuracy->registered->mean_mm)
        << "/" << fmt("%.4f", in.accuracy->registered->p95_mm) << "/" << fmt("%.4f", in.accuracy->registered->max_mm);
    s << "\n";
  }
  if (const auto handover = handover_lines(in); !handover.empty() && !r.link_parameters.empty()) {
    for (const auto& line : handover) s << "next: " << line << "\n";
  } else if (!handover.empty()) {  // the reports list each format; here one line
    if (in.dataset->robot.urdf) s << "next: " << (in.out_dir / "calibrated.urdf").string() << " replaces " << in.dataset->robot.urdf->file << "\n";
    s << "next: for the controller, pointcal export " << in.out_dir.string()
      << " --format urdf|ur|abb|csv|yaml --out FILE (docs/EXPORT.md)\n";
    s << "next: " << handover.back() << "\n";  // the frames to re-teach
  }
  return s.str();
}

std::vector<std::string> handover_lines(const ReportInputs& in) {
  std::vector<std::string> lines;
  if (in.out_dir.empty() || !in.verdict || !in.verdict->accepted || !in.dataset || !in.result) return lines;
  const kinematics::RobotModel& robot = in.dataset->robot;
  const std::string dir = in.out_dir.string();
  const std::string command = "pointcal export " + dir + " --format ";
  if (!in.result->link_parameters.empty()) {  // --model full: the formats of `export` carry offsets only
    lines.push_back((in.out_dir / "calibrated.urdf").string() + ": the calibrated model (offsets and joint origin errors)" +
                    (robot.urdf ? "; use it in place of " + robot.urdf->file : std::string(", a URDF of the calibrated chain")));
    lines.push_back("pointcal export refuses --model full results: a controller file of joint offsets alone would drop the "
                    "origin errors; load calibrated.urdf, or calibrate with --model offsets for a controller's offsets");
    lines.push_back("then re-teach the work object and the tool frame: the calibration leaves them as gauges");
    return lines;
  }
  if (robot.urdf)
    lines.push_back((in.out_dir / "calibrated.urdf").string() +
                    ": the robot's URDF with the offsets folded in; use it in place of " + robot.urdf->file);
  else
    lines.push_back(command + "urdf --out " + (in.out_dir / "calibrated.urdf").string() +
                    ": a URDF of the calibrated chain");
  if (robot.joint_count() == 6)
    lines.push_back(command + "ur --out " + (in.out_dir / "ur-kinematics.yaml").string() +
                    ": Universal Robots' kinematics file for ur_robot_driver");
  lines.push_back(command + "abb --out " + (in.out_dir / "offsets-abb.txt").string() +
                  ": offsets in degrees and the steps for an ABB controller");
  lines.push_back(command + "csv --out " + (in.out_dir / "offsets.csv").string() +
                  " (or yaml): the table for scripts (docs/EXPORT.md)");
  std::string undetermined;
  for (std::size_t i = 0; i < in.result->identifiable.size(); ++i)
    if (!in.result->identifiable[i]) undetermined += (undetermined.empty() ? "" : ", ") + std::to_string(i + 1);
  lines.push_back("then re-teach the work object and the tool frame" +
                  (undetermined.empty() ? std::string(": the measured accuracy assumes it")
                                        : (undetermined.find(',') == std::string::npos ? ": joint " + undetermined + " (not determined) is absorbed there"
                                                                                : ": joints " + undetermined + " (not determined) are absorbed there")));
  return lines;
}

std::string report_markdown(const ReportInputs& in) {
  require(in);
  const auto& d = *in.dataset;
  const auto& r = *in.result;
  const auto rows = offset_rows(in);
  const bool simulated = true_offsets(in).has_value();
  std::ostringstream m;
  m << "# Joint zero-offset calibration: " << d.robot.name << "\n\nDataset `" << in.dataset_dir.string() << "`, method **"
    << r.method << "**, " << (r.converged ? "converged" : "**not converged**") << " after " << r.iterations
    << " iterations.\n\n" << verdict_markdown(in.verdict) << "## Offsets\n\n| joint | offset [mrad] | σ [mrad] | offset [deg] | σ [deg] | identifiable |";
  if (simulated) m << " truth [mrad] | error/σ |";
  m << "\n|---|---|---|---|---|---|" << (simulated ? "---|---|" : "") << "\n";
  for (const auto& row : rows) {
    if (row.identifiable) {
      m << "| " << row.joint << " | " << fmt("%+.4f", row.offset_rad * kMrad) << " | "
        << (row.sigma_rad ? fmt("%.4f", *row.sigma_rad * kMrad) : "n/a") << " | " << fmt("%+.5f", row.offset_rad * kDeg)
        << " | " << (row.sigma_rad ? fmt("%.5f", *row.sigma_rad * kDeg) : "n/a") << " | yes |";
    } else {
      m << "| " << row.joint << " | — | — | — | — | no: " << row.why << " |";
    }
    if (simulated) m << " " << fmt("%+.4f", *row.truth_rad * kMrad) << " | " << error_over_sigma(row) << " |";
    m << "\n";
  }
  if (!r.strong_correlations.empty()) {
    m << "\nCorrelations above 0.9:\n\n";
    for (const auto& c : r.strong_correlations) m << "- " << c.first << " ~ " << c.second << ": ρ = " << fmt("%+.3f", c.rho) << "\n";
  }
  for (const auto& w : r.warnings) m << "\n> warning: " << w << "\n";
  if (!r.link_parameters.empty()) m << section_markdown(origin_errors_section(r.link_parameters));
  m << "\n## Fit\n\n- records used: " << r.records_used << "\n- residual RMS: " << fmt("%.3f", r.residual_rms_mm * kUm)
    << " µm\n- χ²/dof: " << fmt("%.2f", r.chi2) << " / " << r.dof << " = " << fmt("%.3f", r.reduced_chi2)
    << "\n- condition number: " << fmt("%.3g", r.condition_number) << "\n- T_base_fixture: " << translation_text(r.T_base_fixture)
    << "\n";
  if (!r.downweighted_records.empty()) {
    m << "- down-weighted records:";
    for (int id : r.downweighted_records) m << ' ' << id;
    m << "\n";
  }
  const SessionTotals totals = session_totals(d);
  if (totals.poses_with_log > 0) {
    m << "\n## Alignment\n\n" << totals.poses_with_log << " poses, " << totals.moves << " moves (median "
      << fmt("%.1f", median(totals.moves_per_pose)) << " per pose), " << fmt("%.1f", totals.seconds) << " s of robot time.\n";
  }
  m << "\n## Validation\n\n";
  if (in.validation) {
    m << in.validation->folds << "-fold held-out RMS " << (in.validation->held_out_rms_mm ? fmt("%.3f", *in.validation->held_out_rms_mm * kUm) : "n/a") << " µm (in-sample "
      << fmt("%.3f", in.validation->in_sample_rms_mm * kUm) << " µm).\n";
  } else {
    m << "Not run: the residuals above are in-sample.\n";
  }
  if (in.accuracy) {
    const auto& a = *in.accuracy;
    m << "\n## Tool-point accuracy (" << a.samples.size() << " configurations)\n\n| | mean [mm] | p95 [mm] | max [mm] |\n|---|---|---|---|\n"
      << "| predicted σ | " << fmt("%.4f", a.predicted_sigma.mean_mm) << " | " << fmt("%.4f", a.predicted_sigma.p95_mm) << " | "
      << fmt("%.4f", a.predicted_sigma.max_mm) << " |\n";
    auto row = [&](const std::string& name, const std::optional<solver::DistanceStats>& s) {
      if (s) m << "| " << name << " | " << fmt("%.4f", s->mean_mm) << " | " << fmt("%.4f", s->p95_mm) << " | " << fmt("%.4f", s->max_mm) << " |\n";
    };
    row("uncalibrated vs true", a.uncalibrated);
    row("calibrated vs true", a.calibrated);
    if (!a.unidentified_joints.empty()) row("calibrated, joint " + a.unidentified_joints + " from the truth", a.identified);
    row("calibrated, after re-teaching the work object (what the cell gets in its user frames)", a.registered);
  }
  if (const auto lines = handover_lines(in); !lines.empty()) {
    m << "\n## Hand it to the robot\n\n";
    for (const auto& line : lines) m << "- " << line << "\n";
  }
  m << "\n## Dataset\n\n- robot: " << d.robot.name << " (" << d.robot.joint_count() << " joints)\n- fixture: " << d.fixture.name
    << "\n- records: " << d.records.size() << "\n- frames: " << d.frames.size() << "\n";
  return m.str();
}

const char* report_style() { return kStyle; }

}  // namespace pointcal::app
