#include "report_verdict.hpp"

#include <cstdio>
#include <sstream>

#include "pointcal/app/svg_chart.hpp"

namespace pointcal::app {

std::string verdict_html(const solver::Verdict* v) {
  if (!v) return "";
  std::ostringstream h;
  h << "<h2>Verdict</h2>\n";
  if (v->accepted) {
    h << "<p class=\"ok\"><b>ACCEPTED</b>: the fit agrees with the noise model.</p>\n";
  } else {
    h << "<p class=\"bad\">REJECTED: do not apply these offsets. " << html_escape(v->rejection) << ".</p>\n";
    if (!v->diagnosis.empty()) {
      h << "<p>What is most likely wrong:</p>\n<ul>\n";
      for (const std::string& line : v->diagnosis) h << "<li>" << html_escape(line) << "</li>\n";
      h << "</ul>\n";
    }
  }
  if (!v->outliers.empty()) {
    h << "<p>Records set aside (not used in the offsets below):</p>\n<ul>\n";
    for (const solver::SetAside& o : v->outliers)
      h << "<li>record " << o.record_id << ": " << html_escape(o.reason) << "</li>\n";
    h << "</ul>\n";
  }
  if (!v->hypotheses.empty()) {
    h << "<table><tr><th class=\"l\">alternative model tried</th><th>&chi;&sup2;/dof</th><th class=\"l\">explains the data</th></tr>\n";
    for (const solver::Hypothesis& x : v->hypotheses) {
      char chi[32];
      std::snprintf(chi, sizeof chi, "%.3g", x.reduced_chi2);
      h << "<tr><td class=\"l\">" << html_escape(x.cause) << "</td><td>" << chi << "</td><td class=\"l\">"
        << (x.explains ? "yes" : "no") << "</td></tr>\n";
    }
    h << "</table>\n";
  }
  h << "<p class=\"note\">";
  for (const std::string& n : v->notes) h << html_escape(n) << ". ";
  h << "</p>\n";
  return h.str();
}

std::string verdict_markdown(const solver::Verdict* v) {
  if (!v) return "";
  std::ostringstream m;
  m << "## Verdict\n\n";
  if (v->accepted) {
    m << "**ACCEPTED**: the fit agrees with the noise model.\n\n";
  } else {
    m << "**REJECTED**: do not apply these offsets. " << v->rejection << ".\n\n";
    if (!v->diagnosis.empty()) {
      m << "What is most likely wrong:\n\n";
      for (const std::string& line : v->diagnosis) m << "- " << line << "\n";
      m << "\n";
    }
  }
  if (!v->outliers.empty()) {
    m << "Records set aside:\n\n";
    for (const solver::SetAside& o : v->outliers) m << "- record " << o.record_id << ": " << o.reason << "\n";
    m << "\n";
  }
  for (const std::string& n : v->notes) m << "- " << n << "\n";
  m << "\n";
  return m.str();
}

std::string verdict_terminal(const solver::Verdict* v) {
  if (!v) return "";
  std::ostringstream s;
  if (v->accepted) {
    s << "ACCEPTED: the fit agrees with the noise model";
  } else {
    s << "REJECTED: do not apply these offsets. " << v->rejection << "\n";
    for (const std::string& line : v->diagnosis) s << "  diagnosis: " << line << "\n";
  }
  if (v->accepted) s << (v->outliers.empty() ? "\n" : "; " + std::to_string(v->outliers.size()) + " record(s) set aside\n");
  for (const solver::SetAside& o : v->outliers) s << "  set aside: record " << o.record_id << ": " << o.reason << "\n";
  return s.str();
}

}  // namespace pointcal::app
