// `pneuma solve PROBLEM_OR_FILE --solver NAME [--set k=v ...] [--out F.jsonl] [--trace]`
#include <fmt/core.h>

#include <cmath>
#include <iostream>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/common/output_file.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/runners/studies/winner.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::cli {
namespace {

constexpr const char* kDefaultSolver = "boxddp";

struct SolveOptions {
  std::string problem;
  std::string solver = kDefaultSolver;
  std::vector<std::string> sets;
  std::string out;
  bool trace = false;
};

// Statuses after which `solve` exits 1: the solve produced no usable answer.
bool Failed(const std::string& status) { return status == "error" || status == "infeasible" || status == "diverged"; }

// One line for a person, beside the JSON line for programs.
void PrintSummary(const nlohmann::json& line) {
  auto num = [&](const char* k) { return line.contains(k) && line[k].is_number() ? line[k].get<double>() : std::nan(""); };
  fmt::print(stderr, "solve: {} {} on {}: J {:.10g}, {} iterations, {:.3f} ms, violation {:.2g}{}\n",
             line.value("status_detail", "?"), line.value("solver", "?"), line.value("problem", "?"), num("cost"),
             line.value("iterations", 0), 1e3 * num("solve_time_s"), num("max_constraint_violation"),
             line.value("message", "").empty() ? "" : " (" + line.value("message", "") + ")");
}

void RunSolve(const SolveOptions& o) {
  if (!o.out.empty()) CheckWritable(o.out, "--out");  // its folder is created; a directory is refused
  CheckOutputPath(o.out, true);  // appended, so a regular file or nothing
  const ProblemConfig config = ResolveProblem(o.problem);
  const Problem problem = BuildProblem(config);
  auto solver = MakeSolver(o.solver);
  for (const auto& kv : o.sets) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw std::invalid_argument(fmt::format("--set expects key=value, got '{}'", kv));
    solver->Set(kv.substr(0, eq), kv.substr(eq + 1));
  }
  nlohmann::json line;
  if (auto why = solver->ExplainUnsupported(problem); !why.empty()) {
    line = FailedResultJson(problem.name, solver->name(), why);
  } else {
    solver->Setup(problem);
    const SolveResult& r = solver->Solve(problem);
    line = ResultToJson(problem, *solver, r);
    if (o.trace) {
      fmt::print(stderr, "{:>5} {:>16} {:>12} {:>12} {:>8} {:>10} {:>10}\n", "iter", "cost", "expected", "actual",
                 "step", "reg", "time_ms");
      for (const auto& it : r.trace)
        fmt::print(stderr, "{:>5} {:>16.10g} {:>12.4e} {:>12.4e} {:>8.4f} {:>10.3e} {:>10.3f}\n", it.iteration,
                   it.cost, it.expected_reduction, it.actual_reduction, it.step, it.regularization,
                   it.wall_time_s * 1e3);
    }
  }
  CompleteRecord(line, config);
  std::cout << line.dump() << std::endl;
  PrintSummary(line);
  if (!o.out.empty()) {  // appends (documented): never overwrites, and never fuses with a torn last line
    if (auto note = RepairTornTail(o.out); !note.empty()) fmt::print(stderr, "solve: warning: {}\n", note);
    AppendJsonLine(o.out, line);
  }
  if (Failed(line.value("status", "error"))) throw ExitWith{1};
}

}  // namespace

void AddSolveCommand(CLI::App& app) {
  auto opts = std::make_shared<SolveOptions>();
  auto* cmd = app.add_subcommand("solve",
                                 "Solve one problem with one solver: the JSON result line on stdout, a summary on "
                                 "stderr; exit 1 when the solve ends in error, infeasible or diverged");
  cmd->add_option("problem", opts->problem, "A shipped problem name (see `pneuma problems`) or a YAML problem file")
      ->required();
  cmd->add_option("--solver", opts->solver, fmt::format("Solver backend (default {}; see `pneuma solvers`)", kDefaultSolver));
  cmd->add_option("--set", opts->sets, "Solver setting key=value (repeatable)");
  cmd->add_option("--out", opts->out,
                  "Append the result line to this .jsonl file (its folder is created; refused before solving when "
                  "it cannot be written)");
  cmd->add_flag("--trace", opts->trace, "Print the per-iteration trace to stderr");
  cmd->callback([opts] { RunSolve(*opts); });
}

}  // namespace pneuma::cli
