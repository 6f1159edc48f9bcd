// pneuma.Problem, pneuma.problems(): the problem files and shipped problems
// through the same loader as the CLI, and the model functions for prototyping.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <filesystem>

#include "bindings.h"
#include "convert.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/problems/registry.h"

namespace pneuma::py_bind {
namespace {

std::string PathText(py::handle path) { return py::str(py::module_::import("os").attr("fspath")(path)); }

const Problem& Get(const PyProblem& p) { return *p.problem; }

void CheckStage(const Problem& p, int k) {
  if (k < 0 || k >= p.N) throw py::index_error(fmt::format("k: expected a stage index in [0, {}), got {}", p.N, k));
}

Trajectory TrajectoryFrom(const Problem& p, py::handle xs, py::handle us) {
  Trajectory t;
  t.xs = ToRows(xs, "xs", p.N + 1, p.nx());
  t.us = ToRows(us, "us", p.N, p.nu());
  return t;
}

py::array_t<double> References(const Problem& p) {
  const int n = p.n_ref();
  py::array_t<double> a({static_cast<py::ssize_t>(p.N + 1), static_cast<py::ssize_t>(n)});
  auto r = a.mutable_unchecked<2>();
  for (int k = 0; k <= p.N; ++k)
    for (int j = 0; j < n; ++j) r(k, j) = p.ref[static_cast<size_t>(k) * n + j];
  return a;
}

// As the result line's pdes: the desired pressure of each pressure state [kPa] (NaN: none).
py::array_t<double> DesiredPressures(const Problem& p) {
  const int np = static_cast<int>(p.pressure_index.size());
  py::array_t<double> a({static_cast<py::ssize_t>(p.N + 1), static_cast<py::ssize_t>(np)});
  auto r = a.mutable_unchecked<2>();
  for (int k = 0; k <= p.N; ++k)
    for (int i = 0; i < np; ++i) {
      const int c = p.pressure_ref_index[i];
      r(k, i) = c < 0 ? std::nan("") : p.ref[static_cast<size_t>(k) * p.n_ref() + c] * 1e3;
    }
  return a;
}

py::array_t<double> Times(const Problem& p) {
  py::array_t<double> a(p.N + 1);
  for (int k = 0; k <= p.N; ++k) a.mutable_data()[k] = p.t0 + k * p.dt;
  return a;
}

}  // namespace

PyProblem::PyProblem(ProblemConfig c) : config(std::move(c)), problem(std::make_shared<Problem>(BuildProblem(config))) {}

void AddProblems(py::module_& m) {
  m.def(
      "problems", [] {
        std::vector<std::string> names;
        for (const auto& p : ShippedProblems()) names.push_back(p.name);
        return names;
      },
      "The names of the shipped problems, in the spec's order (as `pneuma problems`).\n\n"
      "Load one with ``Problem.shipped(name)``.");

  py::class_<PyProblem, std::shared_ptr<PyProblem>> cls(m, "Problem", R"doc(
An optimal-control problem: min sum_k l(x_k, u_k, k) + l_f(x_N) subject to
x_{k+1} = F(x_k, u_k, k), u_min <= u_k <= u_max and the path constraints.

Make one with ``Problem.shipped(name)``, ``Problem.from_file(path)``,
``Problem.from_dict(d)`` or ``Problem.from_yaml(text)``; all four go through
the problem-file loader of the CLI, so they accept exactly the keys of a
problem file and raise ``ProblemError`` (naming the dotted key) on anything
else. A Problem is immutable: every array it returns is a copy, and several
threads may solve it at once.
)doc");
  cls.def_static(
         "shipped", [](const std::string& name) { return std::make_shared<PyProblem>(ShippedProblemConfig(name)); },
         py::arg("name"), "The shipped problem `name` (see ``pneuma.problems()``); ValueError listing the names otherwise.")
      .def_static(
          "from_file", [](py::object path) { return std::make_shared<PyProblem>(LoadProblemFile(PathText(path))); },
          py::arg("path"),
          "Reads a YAML problem file (the CLI's loader: `problem:` names the shipped base, every other key overrides "
          "it; a relative model.params_file resolves against the file's directory). ProblemError on a bad file.")
      .def_static(
          "from_yaml",
          [](const std::string& text, py::object base_dir) {
            const std::string dir = base_dir.is_none() ? std::filesystem::current_path().string() : PathText(base_dir);
            return std::make_shared<PyProblem>(ParseProblemYaml(text, "Problem.from_yaml", dir));
          },
          py::arg("text"), py::arg("base_dir") = py::none(),
          "The same from the text of a problem file; a relative model.params_file resolves against `base_dir` "
          "(default: the current directory).")
      .def_static(
          "from_dict",
          [](py::dict d, py::object base_dir) {
            // The dict becomes problem-file text, read by the one problem-file loader.
            const std::string text = ToYaml(d, "Problem.from_dict");
            const std::string dir = base_dir.is_none() ? std::filesystem::current_path().string() : PathText(base_dir);
            return std::make_shared<PyProblem>(ParseProblemYaml(text, "Problem.from_dict", dir));
          },
          py::arg("d"), py::arg("base_dir") = py::none(),
          R"doc(A problem from a dict with exactly the keys of a problem file, e.g.
``{"problem": "chamber-sine", "horizon": {"N": 80}, "cost": {"alpha_u": 1e-3}}``.

Strings are strings (``{"horizon": {"N": "80"}}`` is an error, as a quoted
"80" is in a file), floats are never integers (N=80.0 is an error), NaN and
infinity are errors; numpy scalars and arrays are accepted as their values.
Raises ProblemError whose message names the dotted key (``horizon.N``), and
TypeError for values no problem file can hold. A relative
model.params_file resolves against `base_dir` (default: the current directory).)doc")
      .def_property_readonly("name", [](const PyProblem& p) { return Get(p).name; }, "Label in results.")
      .def_property_readonly("description", [](const PyProblem& p) { return Get(p).description; }, "One line.")
      .def_property_readonly("N", [](const PyProblem& p) { return Get(p).N; }, "Number of stages.")
      .def_property_readonly("dt", [](const PyProblem& p) { return Get(p).dt; }, "Step [s].")
      .def_property_readonly("t0", [](const PyProblem& p) { return Get(p).t0; }, "Time of node 0 [s].")
      .def_property_readonly("nx", [](const PyProblem& p) { return Get(p).nx(); }, "State dimension.")
      .def_property_readonly("nu", [](const PyProblem& p) { return Get(p).nu(); }, "Control dimension.")
      .def_property_readonly("n_ref", [](const PyProblem& p) { return Get(p).n_ref(); },
                             "Reference channels per node.")
      .def_property_readonly("x0", [](const PyProblem& p) { return VectorToArray(Get(p).x0); },
                             "Initial state, shape (nx,) (pressures in MPa, valve memory in V).")
      .def_property_readonly("u_min", [](const PyProblem& p) { return VectorToArray(Get(p).u_min); },
                             "Lower command bounds, shape (nu,) [V].")
      .def_property_readonly("u_max", [](const PyProblem& p) { return VectorToArray(Get(p).u_max); },
                             "Upper command bounds, shape (nu,) [V].")
      .def_property_readonly(
          "bounds",
          [](const PyProblem& p) { return py::make_tuple(VectorToArray(Get(p).u_min), VectorToArray(Get(p).u_max)); },
          "(u_min, u_max), each shape (nu,) [V].")
      .def_property_readonly("times", [](const PyProblem& p) { return Times(Get(p)); },
                             "Node times t0 + k dt, shape (N+1,) [s].")
      .def_property_readonly("references", [](const PyProblem& p) { return References(Get(p)); },
                             "The sampled references the cost reads, shape (N+1, n_ref) (pressures in MPa, angles in rad).")
      .def_property_readonly("pdes_kPa", [](const PyProblem& p) { return DesiredPressures(Get(p)); },
                             "Desired pressure of each pressure state, shape (N+1, n_pressures) [kPa] "
                             "(as the result line's pdes; NaN where a pressure has no reference).")
      .def_property_readonly("pressure_index", [](const PyProblem& p) { return Get(p).pressure_index; },
                             "State indices that are chamber pressures [MPa].")
      .def_property_readonly("n_blocks", [](const PyProblem& p) { return static_cast<int>(Get(p).blocks.size()); },
                             "Independent blocks (hand problems: one per actuator; 0: not separable).")
      .def("to_yaml", [](const PyProblem& p) { return ProblemConfigToYaml(p.config); },
           "The complete problem file (every key spelled out) that reads back to this problem.")
      .def(
          "step",
          [](const PyProblem& self, py::handle x, py::handle u, int k) {
            const Problem& p = Get(self);
            CheckStage(p, k);
            const Eigen::VectorXd xv = ToVector(x, "x", p.nx()), uv = ToVector(u, "u", p.nu());
            Eigen::VectorXd xn(p.nx());
            auto data = p.dynamics->CreateData();
            p.dynamics->Step(p.View(k), xv, uv, xn, *data);
            return VectorToArray(xn);
          },
          py::arg("x"), py::arg("u"), py::arg("k"),
          "x_{k+1} = F(x, u, k): one step of the discrete dynamics at stage k (0 <= k < N), shape (nx,).")
      .def(
          "step_jacobian",
          [](const PyProblem& self, py::handle x, py::handle u, int k) {
            const Problem& p = Get(self);
            CheckStage(p, k);
            const Eigen::VectorXd xv = ToVector(x, "x", p.nx()), uv = ToVector(u, "u", p.nu());
            Eigen::VectorXd xn(p.nx());
            Eigen::MatrixXd fx(p.nx(), p.nx()), fu(p.nx(), p.nu());
            auto data = p.dynamics->CreateData();
            p.dynamics->StepDiff(p.View(k), xv, uv, xn, fx, fu, *data);
            return py::make_tuple(VectorToArray(xn), MatrixToArray(fx), MatrixToArray(fu));
          },
          py::arg("x"), py::arg("u"), py::arg("k"),
          "(x_next, fx, fu): F(x, u, k) and its Jacobians dF/dx (nx, nx) and dF/du (nx, nu).")
      .def(
          "cost",
          [](const PyProblem& self, py::handle xs, py::handle us) {
            const Problem& p = Get(self);
            return p.Evaluate(TrajectoryFrom(p, xs, us));
          },
          py::arg("xs"), py::arg("us"),
          "Total cost J = sum_k l(x_k, u_k, k) + l_f(x_N) of states xs (N+1, nx) and commands us (N, nu); "
          "the J a solve reports for its x, u.")
      .def(
          "max_violation",
          [](const PyProblem& self, py::handle xs, py::handle us) {
            const Problem& p = Get(self);
            return p.MaxViolation(TrajectoryFrom(p, xs, us));
          },
          py::arg("xs"), py::arg("us"), "Largest violation of the bounds and path constraints (0 when feasible).")
      .def(
          "rollout",
          [](const PyProblem& self, py::object x0, py::handle us) {
            const Problem& p = Get(self);
            Trajectory t;
            t.us = ToRows(us, "us", p.N, p.nu());
            t.xs.assign(p.N + 1, Eigen::VectorXd(p.nx()));
            t.xs[0] = x0.is_none() ? p.x0 : ToVector(x0, "x0", p.nx());
            auto data = p.dynamics->CreateData();
            for (int k = 0; k < p.N; ++k) p.dynamics->Step(p.View(k), t.xs[k], t.us[k], t.xs[k + 1], *data);
            return RowsToArray(t.xs, p.nx());
          },
          py::arg("x0"), py::arg("us"),
          "States xs (N+1, nx) of commands us (N, nu) through F from x0 (None: the problem's x0).")
      .def("__repr__", [](const PyProblem& self) {
        const Problem& p = Get(self);
        return fmt::format("<pneuma.Problem '{}' N={} dt={} nx={} nu={}>", p.name, p.N, p.dt, p.nx(), p.nu());
      });
}

}  // namespace pneuma::py_bind
