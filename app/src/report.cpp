#include "pointcal/app/report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <stdexcept>

#include "pointcal/app/report_section.hpp"
#include "pointcal/app/svg_chart.hpp"

namespace pointcal::app {
namespace {

constexpr double kMrad = 1e3;
constexpr double kDeg = 180.0 / M_PI;
constexpr double kUm = 1e3;

using Rows = std::vector<std::vector<std::string>>;

std::string fmt(const char* format, double v) { return report_number(format, v); }

// A 1-sigma (0: none) in units of `scale`.
std::string sigma_text(double sigma, const char* format, double scale) {
  return sigma > 0 ? fmt(format, sigma * scale) : "n/a";
}

void require(const ReportInputs& in) {
  if (!in.dataset || !in.result) throw std::invalid_argument("report: a dataset and a result are required");
}

std::optional<Eigen::VectorXd> true_offsets(const ReportInputs& in) {
  if (in.dataset->ground_truth && in.dataset->ground_truth->joint_offsets_rad.size() == in.result->offsets_rad.size())
    return in.dataset->ground_truth->joint_offsets_rad;
  return std::nullopt;
}

std::string model_name(const solver::CalibrationResult& r) { return r.link_parameters.empty() ? "offsets" : "full"; }

std::string translation_text(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d t = T.translation();
  return "(" + fmt("%.3f", t.x()) + ", " + fmt("%.3f", t.y()) + ", " + fmt("%.3f", t.z()) + ") mm";
}

double rotation_angle_deg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * kDeg; }

std::string pose_gap_text(const Eigen::Isometry3d& A, const Eigen::Isometry3d& B, const char* format) {
  const Eigen::Isometry3d D = A.inverse() * B;
  return fmt(format, D.translation().norm()) + " mm, " + fmt(format, rotation_angle_deg(D.linear())) + "°";
}

double median(std::vector<int> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// The page's opening line: which dataset, how it was solved.
ReportSection opening_section(const ReportInputs& in) {
  const auto& r = *in.result;
  return ReportSection{}.note("Dataset " + in.dataset_dir.string() +
                              (in.generated_at.empty() ? "" : " · " + in.generated_at) + " · method " + r.method +
                              ", model " + model_name(r) + " · " + (r.converged ? "converged" : "NOT converged") +
                              " after " + std::to_string(r.iterations) + " iterations");
}

// Accepted or REJECTED, why, the diagnosis, the records set aside, the alternatives tried.
ReportSection verdict_section(const solver::Verdict& v) {
  ReportSection s{"Verdict", {}};
  if (v.accepted) {
    s.paragraph("ACCEPTED: the fit agrees with the noise model" +
                    (v.outliers.empty() ? std::string() : "; " + std::to_string(v.outliers.size()) + " record(s) set aside"),
                true);
  } else {
    s.warning("REJECTED: do not apply these offsets. " + v.rejection + ".");
    s.terminal_line("REJECTED: do not apply these offsets. " + v.rejection);
    if (!v.diagnosis.empty()) s.paragraph("What is most likely wrong:").list(v.diagnosis, true, "  diagnosis: ");
  }
  if (!v.outliers.empty()) {
    std::vector<std::string> items;
    for (const solver::SetAside& o : v.outliers) items.push_back("record " + std::to_string(o.record_id) + ": " + o.reason);
    s.paragraph("Records set aside (not used in the offsets below):").list(items, true, "  set aside: ");
  }
  if (!v.hypotheses.empty()) {
    Rows rows{{"alternative model tried", "χ²/dof", "explains the data"}};
    for (const solver::Hypothesis& x : v.hypotheses) rows.push_back({x.cause, fmt("%.3g", x.reduced_chi2), x.explains ? "yes" : "no"});
    s.table(std::move(rows));
  }
  for (const std::string& n : v.notes) s.note(n + ".");
  return s;
}

// The offsets table: value, sigma, in simulation the truth and error / sigma,
// and identifiability last (its reason is the widest cell).
Rows offset_rows(const ReportInputs& in) {
  const auto& r = *in.result;
  const auto truth = true_offsets(in);
  Rows rows{{"joint", "offset [mrad]", "σ [mrad]", "offset [deg]", "σ [deg]"}};
  if (truth) rows.front().insert(rows.front().end(), {"truth [mrad]", "error [mrad]", "error / σ"});
  rows.front().push_back("identifiable");
  for (Eigen::Index i = 0; i < r.offsets_rad.size(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double sigma = k < r.offsets_sigma_rad.size() ? r.offsets_sigma_rad[k].value_or(0.0) : 0.0;
    const bool identified = k < r.identifiable.size() && r.identifiable[k];
    std::vector<std::string> row{std::to_string(i + 1)};
    if (identified)
      row.insert(row.end(), {fmt("%+.4f", r.offsets_rad[i] * kMrad), sigma_text(sigma, "%.4f", kMrad),
                             fmt("%+.5f", r.offsets_rad[i] * kDeg), sigma_text(sigma, "%.5f", kDeg)});
    else
      row.insert(row.end(), {"—", "—", "—", "—"});
    if (truth) {
      const double error = r.offsets_rad[i] - (*truth)[i];
      row.push_back(fmt("%+.4f", (*truth)[i] * kMrad));
      row.push_back(identified ? fmt("%+.4f", error * kMrad) : "—");
      row.push_back(identified && sigma > 0 ? fmt("%+.2f", error / sigma) : "—");
    }
    row.push_back(identified ? "yes" : "not identifiable: " + (k < r.identifiability.size() ? r.identifiability[k] : ""));
    rows.push_back(std::move(row));
  }
  return rows;
}

// Offsets: the table, gauges, correlations, warnings.
ReportSection offsets_section(const ReportInputs& in) {
  const auto& r = *in.result;
  ReportSection s{"Offsets", {}};
  s.terminal_line("method " + r.method + ", " + (r.converged ? "converged" : "NOT converged") + " after " +
                  std::to_string(r.iterations) + " iterations; " + std::to_string(r.records_used) +
                  " records; residual RMS " + fmt("%.3f", r.residual_rms_mm * kUm) + " um; chi2/dof " +
                  fmt("%.3f", r.reduced_chi2));
  s.paragraph("Add these to the controller's zero (true angle = reading + offset). σ is 1-sigma from the covariance "
              "of the whitened problem.");
  s.table(offset_rows(in), true);
  if (!r.gauges.empty())
    s.paragraph("Held fixed because the data cannot determine them (found from the Jacobian's null space):").list(r.gauges);
  if (!r.strong_correlations.empty()) {
    Rows rows{{"parameter", "parameter", "ρ"}};
    for (const auto& c : r.strong_correlations) rows.push_back({c.first, c.second, fmt("%+.3f", c.rho)});
    s.paragraph("Correlations above 0.9 (these parameters trade off against each other):").table(std::move(rows));
  } else {
    s.paragraph("No pair of estimated parameters is correlated above 0.9.");
  }
  for (const auto& w : r.warnings) s.warning(w, true);  // the strong correlations are among them
  return s;
}

// Fit: records, residual, chi-square, condition, the fixture pose against vision and the truth.
ReportSection fit_section(const ReportInputs& in) {
  const auto& r = *in.result;
  const auto& d = *in.dataset;
  Rows rows{{"", ""},
            {"records used", std::to_string(r.records_used)},
            {"residual RMS at the PSDs", fmt("%.3f", r.residual_rms_mm * kUm) + " µm"},
            {"χ² / dof", fmt("%.2f", r.chi2) + " / " + std::to_string(r.dof) + " = " + fmt("%.3f", r.reduced_chi2)},
            {"condition number", fmt("%.3g", r.condition_number)},
            {"T_base_fixture", translation_text(r.T_base_fixture)}};
  if (in.vision && in.vision->T_base_fixture)
    rows.push_back({"vision estimate vs solved", pose_gap_text(*in.vision->T_base_fixture, r.T_base_fixture, "%.3f")});
  if (d.ground_truth)
    rows.push_back({"solved vs true fixture pose", pose_gap_text(d.ground_truth->T_base_fixture, r.T_base_fixture, "%.4f")});
  if (!r.downweighted_records.empty()) {
    std::string ids;
    for (int id : r.downweighted_records) ids += (ids.empty() ? "" : " ") + std::to_string(id);
    rows.push_back({"down-weighted by the robust loss", ids});
  }
  return ReportSection{"Fit", {}}
      .table(std::move(rows))
      .note("χ²/dof near 1 means the noise model (PSD and joint-reading noise) explains the residuals; well above 1, "
            "the model or the data has an error the σ do not cover.");
}

// Residuals per record and PSD: two charts and the table.
ReportSection residuals_section(const ReportInputs& in) {
  const auto& r = *in.result;
  std::vector<std::string> labels;
  std::vector<double> values, whitened;
  Rows rows{{"record", "target", "PSD", "x [µm]", "y [µm]", "whitened norm", "loss weight"}};
  for (const auto& rec : r.records) {
    for (std::size_t k = 0; k < rec.psds.size(); ++k) {
      const auto& p = rec.psds[k];
      labels.push_back(std::to_string(rec.record_id) + ":" + p.psd);
      values.push_back(p.residual_mm.norm() * kUm);
      rows.push_back({std::to_string(rec.record_id), rec.target, p.psd, fmt("%+.2f", p.residual_mm.x() * kUm),
                      fmt("%+.2f", p.residual_mm.y() * kUm), k == 0 ? fmt("%.2f", rec.whitened_norm) : "",
                      k == 0 ? fmt("%.2f", rec.loss_weight) : ""});
    }
    whitened.push_back(rec.whitened_norm);
  }
  ReportSection s{"Residuals per record and PSD", {}};
  s.figure(svg_bar_chart(labels, values, {.title = "|predicted - read| per record and PSD", .x_label = "record:PSD",
                                          .y_label = "um"}));
  s.figure(svg_histogram(whitened, 20, {.title = "Whitened residual norm per record", .x_label = "sigmas", .y_label = "records"}));
  if (r.downweighted_records.empty()) s.paragraph("No record was down-weighted.");
  return s.table(std::move(rows));
}

// The alignment of each pose: the fine steps' error curves, moves and robot time.
ReportSection alignment_section(const ReportInputs& in) {
  const auto& d = *in.dataset;
  ReportSection s{"Alignment", {}};
  std::vector<Series> series;
  std::vector<int> moves_per_pose;
  int moves = 0;
  double seconds = 0.0;
  Rows rows{{"record", "target", "moves", "seconds", "fine steps", "final error [µm]"}};
  for (const auto& rec : d.records) {
    if (!rec.alignment) continue;
    const auto& a = *rec.alignment;
    moves += a.moves;
    seconds += a.seconds;
    moves_per_pose.push_back(a.moves);
    rows.push_back({std::to_string(rec.id), rec.target, std::to_string(a.moves), fmt("%.2f", a.seconds),
                    std::to_string(a.error_mm.size()), a.error_mm.empty() ? "n/a" : fmt("%.2f", a.error_mm.back() * kUm)});
    if (a.error_mm.empty()) continue;
    Series line{"record " + std::to_string(rec.id) + " (" + rec.target + ")", {}, {}};
    for (std::size_t i = 0; i < a.error_mm.size(); ++i) {
      line.x.push_back(double(i + 1));
      line.y.push_back(a.error_mm[i] * kUm);
    }
    series.push_back(std::move(line));
  }
  if (moves_per_pose.empty()) return s.paragraph("The dataset records no alignment log.");
  s.figure(svg_line_chart(series, {.title = "Chain error after each fine step, every pose", .x_label = "fine step",
                                   .y_label = "um (log)", .log_y = true}));
  s.paragraph(std::to_string(moves_per_pose.size()) + " poses, " + std::to_string(moves) + " robot moves (median " +
              fmt("%.1f", median(moves_per_pose)) + ", max " +
              std::to_string(*std::max_element(moves_per_pose.begin(), moves_per_pose.end())) + " per pose), " +
              fmt("%.1f", seconds) + " s of robot time.");
  return s.table(std::move(rows));
}

// Held-out validation: each record predicted by a calibration that did not use it.
ReportSection validation_section(const ReportInputs& in) {
  ReportSection s{"Validation on held-out records", {}};
  if (!in.validation)
    return s.warning("Not run: every residual above is in-sample (the records that were used to calibrate).");
  const auto& v = *in.validation;
  std::vector<std::string> labels;
  std::vector<double> values;
  for (const auto& rec : v.records) {
    labels.push_back(std::to_string(rec.record_id));
    values.push_back(rec.rms_mm ? *rec.rms_mm * kUm : NAN);  // the chart leaves gaps for NaN
  }
  const std::string held_out = v.held_out_rms_mm ? fmt("%.3f", *v.held_out_rms_mm * kUm) : "n/a";
  s.paragraph(std::to_string(v.folds) + "-fold cross-validation: each record predicted by a calibration that did not "
              "use it. Held-out RMS " + held_out + " µm against " + fmt("%.3f", v.in_sample_rms_mm * kUm) +
              " µm in-sample.");
  s.terminal_line(std::to_string(v.folds) + "-fold held-out RMS " + held_out + " um");
  s.figure(svg_bar_chart(labels, values, {.title = "Held-out residual RMS per record", .x_label = "record", .y_label = "um"}));
  for (const auto& w : v.warnings) s.warning(w);
  return s;
}

std::string stats_text(const solver::DistanceStats& s, const char* format) {
  return fmt(format, s.mean_mm) + "/" + fmt(format, s.p95_mm) + "/" + fmt(format, s.max_mm);
}

// The terminal's one line of the tool accuracy (simulation: against the true robot).
std::string accuracy_line(const solver::ToolAccuracy& a) {
  std::string line = "tool point error vs true robot, mean/p95/max mm: uncalibrated " + stats_text(*a.uncalibrated, "%.3f") +
                     ", calibrated " + stats_text(*a.calibrated, "%.3f");
  if (a.identified && !a.unidentified_joints.empty())
    line += ", with joint " + a.unidentified_joints + " known " + stats_text(*a.identified, "%.4f");
  if (a.registered) line += "; after re-teaching the work object (what the cell gets) " + stats_text(*a.registered, "%.4f");
  return line;
}

// The predicted (and, in simulation, true) tool-point accuracy over the workspace.
ReportSection accuracy_section(const ReportInputs& in) {
  ReportSection s{"Predicted tool-point accuracy", {}};
  if (!in.accuracy) return s.paragraph("Not computed.");
  const auto& a = *in.accuracy;
  std::vector<double> sigma;
  for (const auto& sample : a.samples) sigma.push_back(sample.predicted_sigma_mm * kUm);
  s.paragraph("Over " + std::to_string(a.samples.size()) + " joint configurations drawn across the workspace, tool "
              "point 100 mm along the flange axis: the 1-sigma of its position from the offsets' covariance" +
              (a.unidentified_joints.empty() ? "" : " (joint " + a.unidentified_joints + " not identified: not included)") +
              ".");
  Rows rows{{"", "mean [mm]", "p95 [mm]", "max [mm]"}};
  auto add = [&rows](const std::string& name, const std::optional<solver::DistanceStats>& d) {
    if (d) rows.push_back({name, fmt("%.4f", d->mean_mm), fmt("%.4f", d->p95_mm), fmt("%.4f", d->max_mm)});
  };
  add("predicted σ", a.predicted_sigma);
  add("uncalibrated vs true robot", a.uncalibrated);
  add("calibrated vs true robot", a.calibrated);
  if (!a.unidentified_joints.empty()) add("calibrated, joint " + a.unidentified_joints + " from the truth", a.identified);
  add("calibrated, after re-teaching the work object (what the cell gets in its user frames)", a.registered);
  s.table(std::move(rows));
  s.figure(svg_histogram(sigma, 20, {.title = "Predicted tool-point sigma over the workspace", .x_label = "um",
                                     .y_label = "configurations"}));
  if (a.uncalibrated) {
    s.note(std::string("Errors as in ISO 9283 positioning accuracy: the distance between where each model puts the "
                       "tool point and where the simulated true robot puts it, at the same readings.") +
           (a.unidentified_joints.empty() ? ""
                                          : " An offset the data cannot identify stays in the calibrated model's error; "
                                            "the last row shows what remains once it is known from elsewhere (for "
                                            "joint 1, re-teaching the base frame)."));
    if (a.calibrated) s.terminal_line(accuracy_line(a));
  }
  return s;
}

// The dataset's frames that vision used and set aside.
ReportSection images_section(const VisionSummary& vision) {
  ReportSection s{"Images", {}};
  s.paragraph(std::to_string(vision.used.size()) + " used, " + std::to_string(vision.rejected.size()) + " rejected.");
  if (!vision.rejected.empty()) s.list(vision.rejected);
  return s;
}

// What to do with an accepted result (handover_lines); the terminal names the export command once.
ReportSection handover_section(const ReportInputs& in, const std::vector<std::string>& lines) {
  ReportSection s{"Hand it to the robot", {}};
  if (!in.result->link_parameters.empty()) return s.list(lines, true, "next: ");
  s.list(lines);
  if (in.dataset->robot.urdf)
    s.terminal_line("next: " + (in.out_dir / "calibrated.urdf").string() + " replaces " + in.dataset->robot.urdf->file);
  s.terminal_line("next: for the controller, pointcal export " + in.out_dir.string() +
                  " --format urdf|ur|abb|csv|yaml --out FILE (docs/EXPORT.md)");
  return s.terminal_line("next: " + lines.back());  // the frames to re-teach
}

// The cell the dataset describes: robot, fixture, laser, camera, records, noise, times.
ReportSection dataset_section(const datasets::Dataset& d) {
  const char* convention = d.robot.convention == kinematics::DhConvention::standard   ? "DH"
                           : d.robot.convention == kinematics::DhConvention::modified ? "modified DH"
                                                                                      : "URDF chain";
  const auto vector_text = [](const Eigen::Vector3d& v, const char* format) {
    return "(" + fmt(format, v.x()) + ", " + fmt(format, v.y()) + ", " + fmt(format, v.z()) + ")";
  };
  Rows rows{{"", ""},
            {"robot", d.robot.name + ", " + std::to_string(d.robot.joint_count()) + " joints, " + convention},
            {"fixture", d.fixture.name + ": " + std::to_string(d.fixture.psds.size()) + " PSDs, " +
                            std::to_string(d.fixture.tags.size()) + " tags, " + std::to_string(d.fixture.targets.size()) +
                            " targets"},
            {"laser", "origin " + vector_text(d.laser.origin_flange_mm, "%.2f") + " mm, direction " +
                          vector_text(d.laser.direction_flange, "%.4f")}};
  if (d.camera)
    rows.push_back({"camera", std::to_string(d.camera->width_px) + " x " + std::to_string(d.camera->height_px) +
                                  " px, f = " + fmt("%.1f", d.camera->fx_px) + " px"});
  std::map<std::string, int> per_target;
  for (const auto& rec : d.records) ++per_target[rec.target];
  std::string records = std::to_string(d.records.size());
  for (const auto& [target, n] : per_target) records += " · " + target + ": " + std::to_string(n);
  rows.push_back({"records", records});
  if (d.noise)
    rows.push_back({"noise (1-sigma)", "joints " + fmt("%.3g", d.noise->joint_rad) + " rad, PSD " +
                                           fmt("%.3g", d.noise->psd_mm * kUm) + " µm"});
  if (!d.records.empty() && d.records.front().time)
    rows.push_back({"time", *d.records.front().time + " to " + d.records.back().time.value_or("?")});
  rows.push_back({"frames", std::to_string(d.frames.size())});
  return ReportSection{"Dataset", {}}.table(std::move(rows));
}

std::string report_title(const ReportInputs& in) { return "Joint zero-offset calibration: " + in.dataset->robot.name; }

// Every section, in the order the reports show them; the terminal shows the blocks marked for it in this order.
std::vector<ReportSection> report_sections(const ReportInputs& in) {
  require(in);
  const auto& r = *in.result;
  std::vector<ReportSection> sections{opening_section(in)};
  if (in.verdict) sections.push_back(verdict_section(*in.verdict));
  sections.push_back(offsets_section(in));
  if (!r.link_parameters.empty()) sections.push_back(origin_errors_section(r.link_parameters));
  sections.push_back(fit_section(in));
  sections.push_back(residuals_section(in));
  sections.push_back(alignment_section(in));
  sections.push_back(validation_section(in));
  sections.push_back(accuracy_section(in));
  if (in.vision) sections.push_back(images_section(*in.vision));
  if (const auto lines = handover_lines(in); !lines.empty()) sections.push_back(handover_section(in, lines));
  sections.push_back(dataset_section(*in.dataset));
  return sections;
}

}  // namespace

RenderedReport render_report(const ReportInputs& in) {
  const std::vector<ReportSection> sections = report_sections(in);  // checks the inputs first
  const std::string title = report_title(in);
  return {sections_html(title, sections), sections_markdown(title, sections), sections_terminal(sections)};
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

}  // namespace pointcal::app
