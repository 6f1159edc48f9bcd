#pragma once
// Runs the Python report (reports/make_report.py) with Debian's /usr/bin/python3.
#include <string>
#include <vector>

namespace pneuma {

/// Writes DIR/index.html, DIR/report.md and figures; returns the index.html
/// path. The script writes into a temporary folder that is moved into place
/// only when it succeeded (force: replace a report already there). Throws
/// when it fails, in one line naming DIR, the exit status and the script's
/// last stderr line; nothing is left in DIR. The script runs as a child that
/// dies with pneuma (common/child_process.h).
/// `pareto`: the Pareto plot's axes "X,Y" (metric names; "" = the report's default).
std::string MakeReport(const std::vector<std::string>& results, const std::string& out_dir,
                       const std::string& pareto = "", bool force = false);

}  // namespace pneuma
