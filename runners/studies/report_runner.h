#pragma once
// Runs the Python report (reports/make_report.py) with Debian's /usr/bin/python3.
#include <string>
#include <vector>

namespace pneuma {

/// Writes DIR/index.html, DIR/report.md and figures; returns the index.html
/// path. Throws when the script fails (its stderr was passed through).
/// `pareto`: the Pareto plot's axes "X,Y" (metric names; "" = the report's default).
std::string MakeReport(const std::vector<std::string>& results, const std::string& out_dir,
                       const std::string& pareto = "");

}  // namespace pneuma
