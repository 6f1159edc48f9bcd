// The study runners behind pneuma.compare / pneuma.sweep / pneuma.read_results
// (the Python functions of the same names in __init__.py call these): the
// CLI's study loaders, RunStudy / RunSweep and the result-file reader.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "convert.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/studies/compare.h"
#include "pneuma/runners/studies/result_reader.h"
#include "pneuma/runners/studies/sweep.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::py_bind {
namespace {

RunOptions Options(const std::string& out, int jobs, bool progress) {
  if (jobs < 1) throw py::value_error(fmt::format("jobs: expected >= 1, got {}", jobs));
  RunOptions o;
  o.out = out;
  o.jobs = jobs;
  o.progress = progress;
  return o;
}

py::dict Summary(const RunSummary& s, const std::string& hash, const std::vector<std::string>& skipped) {
  py::dict d;
  d["study_hash"] = hash;
  d["total"] = s.total;
  d["already"] = s.already;
  d["ran"] = s.ran;
  d["failed"] = s.failed;
  d["warnings"] = s.warnings;
  d["skipped"] = skipped;
  return d;
}

py::dict RunCompare(StudySpec spec, const std::string& out, int jobs, bool progress) {
  // As `pneuma compare`: no problems means every shipped one, no solvers every solver.
  if (spec.problems.empty())
    for (const auto& p : ShippedProblems()) AddStudyProblem(spec, p.name);
  if (spec.solvers.empty()) spec.solvers = SolverNames();
  RankRule::Parse(spec.rule);
  const RunOptions o = Options(out, jobs, progress);
  std::vector<SkippedPair> pairs;
  const auto entries = EnumerateEntries(spec, &pairs);
  std::vector<std::string> skipped;  // "problem/solver: reason", as the CLI prints them
  for (const SkippedPair& s : pairs)
    skipped.push_back(spec.problems[s.problem].config.name + "/" + s.solver + ": " + s.reason);
  if (entries.empty()) throw py::value_error("the study has no entries (no solver supports any of its problems)");
  RunSummary s;
  {
    py::gil_scoped_release release;
    s = RunStudy(spec, entries, o);
  }
  return Summary(s, StudyHash(spec), skipped);
}

}  // namespace

void AddStudies(py::module_& m) {
  m.def(
      "_compare_file",
      [](const std::string& path, const std::string& out, int jobs, bool progress) {
        return RunCompare(LoadStudyFile(path), out, jobs, progress);
      },
      py::arg("path"), py::arg("out"), py::arg("jobs"), py::arg("progress"),
      "Runs the study file `path` as `pneuma compare` does, appending to `out`; returns a summary dict.");
  m.def(
      "_compare_dict",
      [](py::dict study, const std::string& base_dir, const std::string& out, int jobs, bool progress) {
        return RunCompare(ParseStudyYaml(ToYaml(study, "study"), "study dict", base_dir), out, jobs, progress);
      },
      py::arg("study"), py::arg("base_dir"), py::arg("out"), py::arg("jobs"), py::arg("progress"),
      "The same for a dict with the keys of a study file.");
  m.def(
      "_sweep_file",
      [](const std::string& path, const std::string& out, int jobs, bool progress) {
        const SweepSpec spec = LoadSweepFile(path);
        const RunOptions o = Options(out, jobs, progress);
        const auto entries = EnumerateSweep(spec);
        RunSummary s;
        {
          py::gil_scoped_release release;
          s = RunSweep(spec, entries, o);
        }
        return Summary(s, SweepHash(spec), {});
      },
      py::arg("path"), py::arg("out"), py::arg("jobs"), py::arg("progress"),
      "Runs the sweep file `path` as `pneuma sweep` does, appending to `out`; returns a summary dict.");
  m.def("_to_yaml", [](py::handle obj, const std::string& root) { return ToYaml(obj, root); }, py::arg("obj"),
        py::arg("root") = "value",
        "Python data as YAML text in the problem-file conventions (strings quoted, floats never integers).");
  m.def(
      "_read_results",
      [](const std::string& path) {
        const ResultFile f = ReadResultFile(path);
        py::list lines;
        for (const auto& j : f.lines) lines.append(JsonToPython(j));
        return py::make_tuple(lines, f.warnings);
      },
      py::arg("path"), "(records, warnings) of a .jsonl result file (the reader of `pneuma report` and merge).");
}

}  // namespace pneuma::py_bind
