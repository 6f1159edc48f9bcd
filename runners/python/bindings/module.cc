// pneuma._pneuma: the compiled half of the `pneuma` package (pneuma/__init__.py
// re-exports it and adds the pure-Python helpers).
#include "bindings.h"
#include "pneuma/problems/problem_file.h"

PYBIND11_MODULE(_pneuma, m) {
  namespace py = pybind11;
  m.doc() = "Pneuma's C++ libraries: problems, solvers, studies and closed loops (see the package pneuma).";
  // ProblemFileError names the file (or dict), the dotted key and what was expected.
  py::register_exception<pneuma::ProblemFileError>(m, "ProblemError", PyExc_ValueError);
  m.attr("ProblemError").attr("__doc__") =
      "A problem file or dict is invalid; the message names the dotted key, what was expected and what was found.";
  pneuma::py_bind::AddProblems(m);
  pneuma::py_bind::AddSolvers(m);
  pneuma::py_bind::AddStudies(m);
  pneuma::py_bind::AddClosedLoop(m);
}
