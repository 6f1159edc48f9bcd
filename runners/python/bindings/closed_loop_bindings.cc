// pneuma.closed_loop: the MPC controller against the simulated rig or the
// planning model in simulated time, as a sweep's closed_loop mode runs it,
// returning the trajectories as well as the metrics.
#include <fmt/format.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>

#include "bindings.h"
#include "convert.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/runners/control/closed_loop.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/rig_plant.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::py_bind {
namespace {

// A run's trace holds a few numbers per tick and actuator: beyond this many
// ticks (over an hour at 200 Hz) a duration is a typo.
constexpr double kMaxTicks = 1e6;

std::string LatencyText(py::handle v) {
  if (py::isinstance<py::str>(v)) return v.cast<std::string>();
  if (py::isinstance<py::bool_>(v) || !(py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v)))
    throw py::type_error("latency: expected \"measured\", 0 or a number of milliseconds");
  return py::str(v);
}

py::array_t<double> PerTick(const std::vector<std::vector<double>>& per_actuator, size_t ticks) {
  py::array_t<double> a({static_cast<py::ssize_t>(ticks), static_cast<py::ssize_t>(per_actuator.size())});
  auto v = a.mutable_unchecked<2>();
  for (size_t j = 0; j < per_actuator.size(); ++j)
    for (size_t k = 0; k < ticks; ++k) v(static_cast<py::ssize_t>(k), static_cast<py::ssize_t>(j)) = per_actuator[j][k];
  return a;
}

}  // namespace

void AddClosedLoop(py::module_& m) {
  m.def(
      "closed_loop",
      [](const PyProblem& prob, const std::string& solver_name, const std::string& plant_name, double duration_s,
         double settle_s, py::object latency, std::optional<int> iterations) {
        const ProblemConfig& config = prob.config;
        if (!(std::isfinite(duration_s) && duration_s > 0))
          throw py::value_error(fmt::format("duration_s: expected a finite time > 0 s, got {}", duration_s));
        if (duration_s / config.dt > kMaxTicks)
          throw py::value_error(fmt::format("duration_s: expected at most {:.0f} ticks of dt = {} s, got {} s",
                                            kMaxTicks, config.dt, duration_s));
        if (!(settle_s >= 0 && settle_s < duration_s))
          throw py::value_error(fmt::format("settle_s: expected 0 <= settle_s < duration_s ({} s), got {}", duration_s, settle_s));
        if (plant_name != "rig" && plant_name != "model")
          throw py::value_error(fmt::format("plant: expected \"rig\" or \"model\", got \"{}\"", plant_name));
        ClosedLoopOptions o;
        o.duration_s = duration_s;
        o.settle_s = settle_s;
        o.latency = LatencyModel::Parse(LatencyText(latency));
        MpcSettings ms;
        if (iterations) {
          ms.iterations = *iterations;
          if (ms.iterations < 1) throw py::value_error(fmt::format("iterations: expected >= 1, got {}", ms.iterations));
        }
        MpcController mpc(config, MakeSolver(solver_name), ms);
        std::unique_ptr<Plant> plant = MakeClosedLoopPlant(plant_name, config, mpc);  // as a sweep's
        ClosedLoopTrace trace;
        ClosedLoopMetrics mt;
        {
          py::gil_scoped_release release;
          mt = RunClosedLoop(mpc, *plant, o, &trace);
        }
        const size_t ticks = trace.t.size();
        py::dict metrics;
        metrics["plant"] = mt.plant;
        metrics["rmse_kPa"] = mt.rmse_kPa;
        metrics["max_error_kPa"] = mt.max_error_kPa;
        metrics["angle_rmse_rad"] = mt.angle_rmse_rad;
        metrics["angle_max_error_rad"] = mt.angle_max_error_rad;
        metrics["command_total_variation"] = mt.command_total_variation;
        metrics["valve_range_fraction"] = mt.valve_range_fraction;
        metrics["compute_ms_p50"] = mt.compute_ms_p50;
        metrics["compute_ms_p99"] = mt.compute_ms_p99;
        metrics["compute_ms_max"] = mt.compute_ms_max;
        metrics["deadline_misses"] = mt.deadline_misses;
        metrics["safe_replies"] = mt.safe_replies;
        metrics["ticks"] = ticks;
        metrics["loop_rate_hz"] = 1.0 / config.dt;
        py::dict out;
        out["t"] = py::array_t<double>(static_cast<py::ssize_t>(ticks), trace.t.data());
        out["p_kPa"] = PerTick(trace.p_kPa, ticks);
        out["pdes_kPa"] = PerTick(trace.pdes_kPa, ticks);
        out["u"] = PerTick(trace.u, ticks);
        out["metrics"] = metrics;
        out["controller"] = mpc.name();
        return out;
      },
      py::arg("problem"), py::arg("solver") = "boxddp", py::arg("plant") = "rig", py::arg("duration_s") = 2.0,
      py::arg("settle_s") = 0.25, py::arg("latency") = "measured", py::arg("iterations") = py::none(),
      R"doc(Runs the MPC controller (planning with `solver` on `problem`, receding
horizon) against a plant in simulated time, tick by tick at the problem's dt.

plant: "rig" (the simulated rig through the lockstep in-process driver) or
"model" (the planning model itself). latency: "measured" (the planner's real
compute time delays its policy), 0, or a fixed number of milliseconds.
iterations: solver iterations per plan (default: the MPC's 10). Metrics skip
the first settle_s seconds. Returns a dict: t (ticks,) [s]; p_kPa, pdes_kPa
and u, each (ticks, n_act) [kPa, kPa, V]; metrics (rmse_kPa, max_error_kPa,
angle_rmse_rad, command_total_variation, compute_ms_p50, deadline_misses,
...); controller. The GIL is released while it runs.)doc");
}

}  // namespace pneuma::py_bind
