// `pneuma solve PROBLEM_OR_FILE --solver NAME [--set k=v ...] [--out F.jsonl] [--trace]`
#include <fmt/core.h>

#include <iostream>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/common/output_file.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::cli {
namespace {

struct SolveOptions {
  std::string problem;
  std::string solver = "boxddp";
  std::vector<std::string> sets;
  std::string out;
  bool trace = false;
};

void RunSolve(const SolveOptions& o) {
  CheckOutputPath(o.out, true);  // before the solve: its folder exists; appended, so a regular file or nothing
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
  std::cout << line.dump() << std::endl;
  if (!o.out.empty()) {  // appends (documented): never overwrites, and never fuses with a torn last line
    if (auto note = RepairTornTail(o.out); !note.empty()) fmt::print(stderr, "solve: warning: {}\n", note);
    AppendJsonLine(o.out, line);
  }
}

}  // namespace

void AddSolveCommand(CLI::App& app) {
  auto opts = std::make_shared<SolveOptions>();
  auto* cmd = app.add_subcommand("solve", "Solve one problem with one solver and print its JSON result line");
  cmd->add_option("problem", opts->problem, "A shipped problem name (see `pneuma problems`) or a YAML problem file")
      ->required();
  cmd->add_option("--solver", opts->solver, "Solver backend (see `pneuma solvers`)");
  cmd->add_option("--set", opts->sets, "Solver setting key=value (repeatable)");
  cmd->add_option("--out", opts->out, "Append the result line to this .jsonl file");
  cmd->add_flag("--trace", opts->trace, "Print the per-iteration trace to stderr");
  cmd->callback([opts] { RunSolve(*opts); });
}

}  // namespace pneuma::cli
