#pragma once
// The verdict section that opens the report, the Markdown twin and the
// terminal summary: accepted or REJECTED, why, the diagnosis, and the
// records set aside. Empty text without a verdict.
#include <string>

#include "pointcal/solver/verdict.hpp"

namespace pointcal::app {

std::string verdict_html(const solver::Verdict* verdict);
std::string verdict_markdown(const solver::Verdict* verdict);
std::string verdict_terminal(const solver::Verdict* verdict);

}  // namespace pointcal::app
