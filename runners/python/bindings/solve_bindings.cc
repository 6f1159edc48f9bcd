// pneuma.solve, pneuma.solvers(), pneuma.Result: one solve as `pneuma solve`
// does it (same registry, settings, Setup/Solve and result line), with the
// GIL released while the backend runs.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include "bindings.h"
#include "convert.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/runners/studies/winner.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::py_bind {
namespace {

/// pneuma.Result: a copy of the solve's result and its result line.
struct PyResult {
  SolveResult r;
  nlohmann::json line;  ///< ResultToJson, the CLI's line
  int N = 0, nx = 0, nu = 0;
  std::vector<int> pressure_index, pressure_ref_index;
  std::vector<Eigen::VectorXd> pdes_kPa;  ///< per node, from the problem's references
  std::string solver, problem;
};

std::string SettingText(const std::string& key, py::handle v) {
  if (py::isinstance<py::bool_>(v)) return v.cast<bool>() ? "true" : "false";
  if (py::isinstance<py::int_>(v)) return py::str(v);
  if (py::isinstance<py::float_>(v)) return py::repr(v);
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::hasattr(v, "dtype") && py::hasattr(v, "item")) return SettingText(key, v.attr("item")());
  throw py::type_error(fmt::format("settings['{}']: expected a bool, int, float or str, got {}", key,
                                   std::string(py::str(py::type::handle_of(v).attr("__name__")))));
}

std::unique_ptr<Solver> MakeConfiguredSolver(const std::string& name, py::object settings) {
  auto solver = MakeSolver(name);  // std::invalid_argument listing the names -> ValueError
  if (settings.is_none()) return solver;
  if (!py::isinstance<py::dict>(settings))
    throw py::type_error("settings: expected a dict {key: value} (the CLI's --set key=value)");
  for (auto kv : settings.cast<py::dict>()) {
    if (!py::isinstance<py::str>(kv.first)) throw py::type_error("settings: expected string keys");
    const std::string key = kv.first.cast<std::string>();
    solver->Set(key, SettingText(key, kv.second));
  }
  return solver;
}

/// The warm start: a Result, {"u": us, "x": xs} (x optional) or us alone;
/// missing states are the rollout of us from x0.
Trajectory WarmStart(const Problem& p, py::handle w) {
  Trajectory t;
  if (py::isinstance<PyResult>(w)) {
    const PyResult& r = w.cast<const PyResult&>();
    if (r.N != p.N || r.nx != p.nx() || r.nu != p.nu())
      throw py::value_error(fmt::format("warm_start: a result of shape N={} nx={} nu={}, the problem has N={} nx={} nu={}",
                                        r.N, r.nx, r.nu, p.N, p.nx(), p.nu()));
    return r.r.traj;
  }
  py::object xs = py::none(), us;
  if (py::isinstance<py::dict>(w)) {
    py::dict d = w.cast<py::dict>();
    for (auto kv : d) {
      const std::string k = py::str(kv.first);
      if (k != "u" && k != "x") throw py::value_error(fmt::format("warm_start: unknown key '{}'; valid keys: u, x", k));
    }
    if (!d.contains("u")) throw py::value_error("warm_start: expected the key 'u' (commands, shape (N, nu))");
    us = d["u"];
    if (d.contains("x")) xs = d["x"];
  } else {
    us = py::reinterpret_borrow<py::object>(w);
  }
  t.us = ToRows(us, "warm_start u", p.N, p.nu());
  if (!xs.is_none()) {
    t.xs = ToRows(xs, "warm_start x", p.N + 1, p.nx());
  } else {
    t.xs.assign(p.N + 1, Eigen::VectorXd(p.nx()));
    auto data = p.dynamics->CreateData();
    p.Rollout(t, *data);
  }
  return t;
}

py::array_t<double> Gains3(const PyResult& r) {
  py::array_t<double> a({static_cast<py::ssize_t>(r.N), static_cast<py::ssize_t>(r.nu), static_cast<py::ssize_t>(r.nx)});
  auto v = a.mutable_unchecked<3>();
  for (int k = 0; k < r.N; ++k)
    for (int i = 0; i < r.nu; ++i)
      for (int j = 0; j < r.nx; ++j) v(k, i, j) = r.r.K.At(k, i, j);
  return a;
}

py::array_t<double> Pressures(const PyResult& r) {
  const int np = static_cast<int>(r.pressure_index.size());
  py::array_t<double> a({static_cast<py::ssize_t>(r.r.traj.xs.size()), static_cast<py::ssize_t>(np)});
  auto v = a.mutable_unchecked<2>();
  for (size_t k = 0; k < r.r.traj.xs.size(); ++k)
    for (int i = 0; i < np; ++i) v(static_cast<py::ssize_t>(k), i) = r.r.traj.xs[k][r.pressure_index[i]] * 1e3;
  return a;
}

py::list Trace(const PyResult& r) {
  py::list out;
  for (const auto& it : r.r.trace) {
    py::dict d;
    d["iteration"] = it.iteration;
    d["cost"] = it.cost;
    d["expected_reduction"] = it.expected_reduction;
    d["actual_reduction"] = it.actual_reduction;
    d["step"] = it.step;
    d["regularization"] = it.regularization;
    d["max_violation"] = it.max_violation;
    d["wall_time_s"] = it.wall_time_s;
    out.append(d);
  }
  return out;
}

}  // namespace

void AddSolvers(py::module_& m) {
  m.def(
      "solvers",
      [] {
        py::list out;
        for (const auto& e : SolverRegistry()) {
          py::dict d;
          d["name"] = e.name;
          d["method"] = e.description;
          d["supports"] = e.supports;
          d["available"] = e.available;
          out.append(d);
        }
        return out;
      },
      "Every solver backend as a dict {name, method, supports, available} (as `pneuma solvers`).");

  py::class_<PyResult>(m, "Result", R"doc(
What a solve returned. Arrays are numpy: x (N+1, nx), u (N, nu), p_kPa and
pdes_kPa (N+1, n_pressures), gains (N, nu, nx) or None. ``to_dict()`` is the
result line `pneuma solve` prints, as a dict.
)doc")
      .def_property_readonly("status", [](const PyResult& r) { return std::string(StatusCategory(r.r.status)); },
                             "converged | max_iterations | time_limit | infeasible | diverged | error.")
      .def_property_readonly("status_detail", [](const PyResult& r) { return std::string(StatusName(r.r.status)); },
                             "The fine-grained status, e.g. regularization_limit.")
      .def_property_readonly("success", [](const PyResult& r) { return IsSuccess(r.r.status); },
                             "True when the solve converged (or met the acceptable tolerances).")
      .def_property_readonly("message", [](const PyResult& r) { return std::string(r.r.message); }, "Why it stopped.")
      .def_property_readonly("cost", [](const PyResult& r) { return r.r.cost; },
                             "J of the returned trajectory, evaluated through F (Problem.cost(x, u)).")
      .def_property_readonly("objective", [](const PyResult& r) { return r.r.objective; },
                             "The backend's own objective (e.g. a transcription's).")
      .def_property_readonly("iterations", [](const PyResult& r) { return r.r.iterations; }, "Iterations taken.")
      .def_property_readonly("solve_time_s", [](const PyResult& r) { return r.r.timings.solve_s; },
                             "Wall time of the solve [s] (setup excluded).")
      .def_property_readonly("setup_time_s", [](const PyResult& r) { return r.r.timings.setup_s; },
                             "Wall time of the setup [s].")
      .def_property_readonly("max_constraint_violation", [](const PyResult& r) { return r.r.max_constraint_violation; },
                             "Largest bound or path-constraint violation.")
      .def_property_readonly("primal_infeasibility", [](const PyResult& r) { return r.r.primal_infeasibility; },
                             "The backend's final primal infeasibility (dynamics and constraint residual).")
      .def_property_readonly("dual_infeasibility", [](const PyResult& r) { return r.r.dual_infeasibility; },
                             "The backend's final dual infeasibility (stationarity residual).")
      .def_property_readonly("x", [](const PyResult& r) { return RowsToArray(r.r.traj.xs, r.nx); },
                             "States, shape (N+1, nx): the rollout of u through F.")
      .def_property_readonly("u", [](const PyResult& r) { return RowsToArray(r.r.traj.us, r.nu); },
                             "Commands, shape (N, nu) [V].")
      .def_property_readonly("p_kPa", [](const PyResult& r) { return Pressures(r); },
                             "Chamber pressures of x, shape (N+1, n_pressures) [kPa] (the result line's p).")
      .def_property_readonly("pdes_kPa", [](const PyResult& r) { return RowsToArray(r.pdes_kPa, static_cast<int>(r.pressure_index.size())); },
                             "Desired pressures, shape (N+1, n_pressures) [kPa] (NaN: none).")
      .def_property_readonly("gains", [](const PyResult& r) -> py::object {
        if (!r.r.has_gains) return py::none();
        return Gains3(r);
      }, "Feedback gains K_k, shape (N, nu, nx), or None when the backend has none.")
      .def_property_readonly("trace", &Trace,
                             "Per-iteration records: dicts {iteration, cost, expected_reduction, actual_reduction, "
                             "step, regularization, max_violation, wall_time_s}.")
      .def_property_readonly("solver", [](const PyResult& r) { return r.solver; }, "The backend's name.")
      .def_property_readonly("problem", [](const PyResult& r) { return r.problem; }, "The problem's name.")
      .def("to_dict", [](const PyResult& r) { return JsonToPython(r.line); },
           "The result line of `pneuma solve` (the same C++ function writes it), as a dict.")
      .def("__repr__", [](const PyResult& r) {
        return fmt::format("<pneuma.Result {} on '{}': {} ({}), J={:.10g}, {} iterations, {:.3g} s>", r.solver,
                           r.problem, StatusCategory(r.r.status), StatusName(r.r.status), r.r.cost, r.r.iterations,
                           r.r.timings.solve_s);
      });

  m.def(
      "solve",
      [](const PyProblem& prob, const std::string& solver_name, py::object settings, py::object warm_start) {
        const Problem& p = *prob.problem;
        auto solver = MakeConfiguredSolver(solver_name, settings);
        if (auto why = solver->ExplainUnsupported(p); !why.empty())
          throw py::value_error(fmt::format("{} cannot solve '{}': {}", solver->name(), p.name, why));
        Trajectory warm;
        const bool have_warm = !warm_start.is_none();
        if (have_warm) warm = WarmStart(p, warm_start);
        auto out = std::make_unique<PyResult>();
        {
          py::gil_scoped_release release;
          solver->Setup(p);
          out->r = solver->Solve(p, have_warm ? &warm : nullptr);
          out->line = ResultToJson(p, *solver, out->r);
          CompleteRecord(out->line, prob.config);  // as `pneuma solve` writes its line
        }
        out->N = p.N;
        out->nx = p.nx();
        out->nu = p.nu();
        out->pressure_index = p.pressure_index;
        out->pressure_ref_index = p.pressure_ref_index;
        const int np = static_cast<int>(p.pressure_index.size());
        out->pdes_kPa.assign(p.N + 1, Eigen::VectorXd(np));
        for (int k = 0; k <= p.N; ++k)
          for (int i = 0; i < np; ++i) {
            const int c = p.pressure_ref_index[i];
            out->pdes_kPa[k][i] = c < 0 ? std::nan("") : p.ref[static_cast<size_t>(k) * p.n_ref() + c] * 1e3;
          }
        out->solver = solver->name();
        out->problem = p.name;
        return out;
      },
      py::arg("problem"), py::arg("solver") = "boxddp", py::arg("settings") = py::none(),
      py::arg("warm_start") = py::none(),
      R"doc(Solves `problem` with the backend `solver` (see ``pneuma.solvers()``).

settings: {key: value} as the CLI's ``--set key=value`` (e.g.
``{"max_iterations": 50, "tolerance": 1e-8}``); ValueError naming the valid
keys on an unknown key or a bad value. warm_start: a Result, a dict
{"u": us, "x": xs} ("x" optional) or the commands us (N, nu) alone; states
not given are the rollout of us from x0. The GIL is released while the
backend runs, so threads solve in parallel. A solve that fails to converge is
a Result with its status, never an exception; ValueError when the backend
cannot solve this problem at all.)doc");
}

}  // namespace pneuma::py_bind
