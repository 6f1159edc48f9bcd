#pragma once
// What the binding files share: the Python-side Problem and the functions
// each file uses to add its part of the module.
#include <pybind11/pybind11.h>

#include <memory>

#include "pneuma/problems/ocp.h"
#include "pneuma/problems/problem_config.h"

namespace pneuma::py_bind {

namespace py = pybind11;

/// pneuma.Problem: the configuration it was built from (closed loops and
/// studies rebuild from it) and the built problem, immutable once made, so
/// several threads may solve it at once.
struct PyProblem {
  ProblemConfig config;
  std::shared_ptr<const Problem> problem;
  explicit PyProblem(ProblemConfig c);
};

void AddProblems(py::module_& m);
void AddSolvers(py::module_& m);
void AddStudies(py::module_& m);
void AddClosedLoop(py::module_& m);

}  // namespace pneuma::py_bind
