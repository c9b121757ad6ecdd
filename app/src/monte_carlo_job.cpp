#include "pointcal/app/monte_carlo_job.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>

#include <yaml-cpp/yaml.h>

#include "pointcal/app/calibration_job.hpp"
#include "pointcal/app/report_section.hpp"
#include "pointcal/app/simulation_job.hpp"
#include "pointcal/app/svg_chart.hpp"
#include "pointcal/datasets/contract_sections.hpp"

namespace pointcal::app {
namespace {

using validation::JointStatistics;
using validation::MonteCarloSummary;
using validation::TrialResult;

std::string number(double v) { return report_number("%.4g", v); }

}  // namespace

validation::TrialSetup monte_carlo_setup(const sim::Scenario& scenario, const CalibrationJobOptions& job) {
  validation::TrialSetup setup;
  setup.session = session_options_from_scenario(scenario);
  setup.solver = job.solver;
  setup.link_tolerance_mm = job.link_tolerance_mm;
  setup.link_tolerance_rad = job.link_tolerance_rad;
  return setup;
}

std::string monte_carlo_yaml(const MonteCarloSummary& summary) {
  YAML::Emitter out;
  out.SetNullFormat(YAML::LowerNull);
  auto key_double = [&out](const char* key, double value) {
    out << YAML::Key << key << YAML::Value;
    datasets::emit_double(out, value);
  };
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << "pointcal-montecarlo";
  out << YAML::Key << "version" << YAML::Value << 1;
  out << YAML::Key << "scenario" << YAML::Value;
  datasets::emit_string(out, summary.scenario);
  out << YAML::Key << "seed" << YAML::Value << summary.options.seed;
  out << YAML::Key << "records_from" << YAML::Value << (summary.options.session ? "session" : "truth");
  out << YAML::Key << "trials" << YAML::Value << static_cast<int>(summary.trials.size());
  out << YAML::Key << "solved" << YAML::Value << summary.solved;
  out << YAML::Key << "accepted" << YAML::Value << summary.accepted;
  out << YAML::Key << "joints" << YAML::Value << YAML::BeginSeq;
  for (const JointStatistics& j : summary.joints) {
    out << YAML::BeginMap;
    out << YAML::Key << "joint" << YAML::Value << j.joint;
    out << YAML::Key << "identifiable" << YAML::Value << j.identifiable;
    out << YAML::Key << "trials_identified" << YAML::Value << j.trials_identified;
    if (j.trials_identified > 0) {
      key_double("error_over_sigma_mean", j.error_over_sigma_mean);
      key_double("error_over_sigma_std", j.error_over_sigma_std);
      key_double("coverage_95", j.coverage_95);
      key_double("rms_error_rad", j.rms_error_rad);
      key_double("rms_sigma_rad", j.rms_sigma_rad);
    } else {
      for (const char* key :
           {"error_over_sigma_mean", "error_over_sigma_std", "coverage_95", "rms_error_rad", "rms_sigma_rad"})
        out << YAML::Key << key << YAML::Value << YAML::Null;
    }
    out << YAML::EndMap;
  }
  out << YAML::EndSeq;
  out << YAML::Key << "failures" << YAML::Value;
  if (summary.solved == static_cast<int>(summary.trials.size())) out << YAML::Flow;  // "failures: []"
  out << YAML::BeginSeq;
  for (const TrialResult& r : summary.trials)
    if (!r.solved) {
      out << YAML::BeginMap << YAML::Key << "trial" << YAML::Value << r.trial + 1 << YAML::Key << "seed" << YAML::Value
          << r.seed << YAML::Key << "why" << YAML::Value;
      datasets::emit_string(out, r.failure);
      out << YAML::EndMap;
    }
  out << YAML::EndSeq;
  out << YAML::Key << "rejected" << YAML::Value << YAML::BeginSeq;
  for (const TrialResult& r : summary.trials)
    if (r.solved && !r.accepted) {
      out << YAML::BeginMap << YAML::Key << "trial" << YAML::Value << r.trial + 1 << YAML::Key << "seed" << YAML::Value
          << r.seed << YAML::Key << "why" << YAML::Value;
      datasets::emit_string(out, r.rejection);
      out << YAML::EndMap;
    }
  out << YAML::EndSeq;
  out << YAML::EndMap;
  if (!out.good()) throw std::logic_error("montecarlo emitter: " + out.GetLastError());
  return std::string(out.c_str()) + "\n";
}

std::string monte_carlo_html(const MonteCarloSummary& summary) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>pointcal Monte Carlo</title>\n"
       "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto;color:#222}"
       "table{border-collapse:collapse}td,th{padding:.2em .6em;border-bottom:1px solid #ddd;text-align:right}"
       ".note{color:#666}</style></head><body>\n";
  h << "<h1>Monte Carlo check of the reported uncertainty</h1>\n<p class=\"note\">Scenario "
    << html_escape(summary.scenario) << " &middot; " << summary.trials.size() << " trials, " << summary.solved
    << " solved, " << summary.accepted << " accepted &middot; seed " << summary.options.seed << " &middot; records "
    << (summary.options.session ? "from the closed-loop session" : "aligned on the simulator's truth") << "</p>\n";
  h << "<p>Per joint, over the trials in which it was identified: error / reported &sigma; should have mean 0 and "
       "standard deviation 1, and the truth should lie in the reported 95&nbsp;% interval in 95&nbsp;% of the "
       "trials.</p>\n";
  h << "<table><tr><th>joint</th><th>identified</th><th>mean e/&sigma;</th><th>std e/&sigma;</th>"
       "<th>coverage 95&nbsp;%</th><th>RMS error (rad)</th><th>RMS &sigma; (rad)</th></tr>\n";
  for (const JointStatistics& j : summary.joints) {
    h << "<tr><td>" << j.joint << "</td><td>" << j.trials_identified << " of " << summary.solved << "</td>";
    if (j.trials_identified > 0) {
      h << "<td>" << number(j.error_over_sigma_mean) << "</td><td>" << number(j.error_over_sigma_std) << "</td><td>"
        << number(100 * j.coverage_95) << "&nbsp;%</td><td>" << number(j.rms_error_rad) << "</td><td>"
        << number(j.rms_sigma_rad) << "</td>";
    } else {
      h << "<td colspan=\"5\">not identifiable</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n";
  for (const JointStatistics& j : summary.joints) {
    if (j.trials_identified < 2) continue;
    ChartOptions chart;
    chart.title = "joint " + std::to_string(j.joint) + ": error / reported sigma";
    chart.x_label = "error / sigma";
    chart.y_label = "trials";
    h << "<h2>Joint " << j.joint << "</h2>\n"
      << svg_histogram(j.error_over_sigma, std::clamp(j.trials_identified / 10, 5, 40), chart) << "\n";
  }
  int failures = 0;
  for (const TrialResult& r : summary.trials) failures += r.solved ? 0 : 1;
  if (failures) {
    h << "<h2>Trials not solved</h2>\n<ul>";
    for (const TrialResult& r : summary.trials)
      if (!r.solved) h << "<li>trial " << r.trial + 1 << ": " << html_escape(r.failure) << "</li>";
    h << "</ul>\n";
  }
  h << "</body></html>\n";
  return h.str();
}

}  // namespace pointcal::app
