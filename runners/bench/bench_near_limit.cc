// Figure 2: one DDP iteration against the work no method can skip, a rollout
// with derivative evaluation (F, its Jacobians, the cost gradient and Hessian
// at every stage), per stage and actuator. The iteration is measured as a
// whole cold box-DDP solve divided by its iterations: it includes the initial
// rollout, every line-search trial and the result copy, so it is an upper bound.
#include <fmt/format.h>

#include <algorithm>
#include <ostream>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/bench/bench_suite.h"
#include "pneuma/runners/bench/bench_timing.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::bench {
namespace {

// The blocks a block-path solve runs (the problem itself when not separable).
std::vector<const Problem*> Blocks(const Problem& p) {
  std::vector<const Problem*> out;
  if (p.separable())
    for (const Problem& b : p.blocks) out.push_back(&b);
  else
    out.push_back(&p);
  return out;
}

struct Workspace {
  Eigen::VectorXd xn, lx, lu;
  Eigen::MatrixXd fx, fu, lxx, lux, luu;
  std::unique_ptr<DynamicsData> data;
  explicit Workspace(const Problem& b)
      : xn(b.nx()), lx(b.nx()), lu(b.nu()), fx(b.nx(), b.nx()), fu(b.nx(), b.nu()), lxx(b.nx(), b.nx()),
        lux(b.nu(), b.nx()), luu(b.nu(), b.nu()), data(b.dynamics->CreateData()) {}
};

nlohmann::json Measure(const std::string& name, const BenchOptions& o) {
  const Problem p = BuildProblem(ShippedProblemConfig(name));
  const auto blocks = Blocks(p);
  std::vector<std::unique_ptr<Solver>> solvers;
  std::vector<Workspace> ws;
  std::vector<Trajectory> trajs;
  for (const Problem* b : blocks) {
    solvers.push_back(MakeSolver("boxddp"));
    solvers.back()->Setup(*b);
    ws.emplace_back(*b);
  }
  // The rollout is taken along each block's optimum (where DDP spends its iterations).
  for (size_t i = 0; i < blocks.size(); ++i) trajs.push_back(solvers[i]->Solve(*blocks[i]).traj);
  long iterations = 0;
  auto solve_all = [&] {
    iterations = 0;
    for (size_t i = 0; i < blocks.size(); ++i) iterations += solvers[i]->Solve(*blocks[i]).iterations;
  };
  auto rollout_all = [&] {
    for (size_t i = 0; i < blocks.size(); ++i) {
      const Problem& b = *blocks[i];
      Workspace& w = ws[i];
      const Trajectory& t = trajs[i];
      for (int k = 0; k < b.N; ++k) {
        const StageView s = b.View(k);
        b.dynamics->StepDiff(s, t.xs[k], t.us[k], w.xn, w.fx, w.fu, *w.data);
        b.cost->StageDiff(s, t.xs[k], t.us[k], w.lx, w.lu, w.lxx, w.lux, w.luu);
      }
      b.cost->TerminalDiff(b.View(b.N), t.xs[b.N], w.lx, w.lxx);
    }
  };
  const int reps = o.quick ? 5 : 40;
  std::vector<Sample> solve_t, rollout_t;
  for (int r = 0; r < reps; ++r) {  // interleaved: both see the same machine state
    auto a = Repeat(solve_all, 1, 0);
    auto b = Repeat(rollout_all, 1, 0);
    solve_t.push_back(a[0]);
    rollout_t.push_back(b[0]);
  }
  const double stages = static_cast<double>(p.N) * static_cast<double>(blocks.size());
  const double solve_ms = 1e3 * WallStats(solve_t).median_s;
  const double rollout_ms = 1e3 * WallStats(rollout_t).median_s;
  const double iteration_ms = solve_ms * static_cast<double>(blocks.size()) / static_cast<double>(iterations);
  nlohmann::json j;
  j["problem"] = name;
  j["actuators"] = blocks.size();
  j["N"] = p.N;
  j["cold_solve"] = TimingJson(solve_t);
  j["rollout_with_derivatives"] = TimingJson(rollout_t);
  j["iterations_per_block_mean"] = static_cast<double>(iterations) / static_cast<double>(blocks.size());
  j["iteration_ns_per_stage_actuator"] = 1e6 * iteration_ms / stages;
  j["rollout_ns_per_stage_actuator"] = 1e6 * rollout_ms / stages;
  j["iteration_over_rollout"] = iteration_ms / rollout_ms;
  if (o.progress)
    *o.progress << fmt::format("  {}: iteration {:.0f} ns, rollout+derivatives {:.0f} ns per stage and actuator (x{:.2f})\n",
                               name, 1e6 * iteration_ms / stages, 1e6 * rollout_ms / stages, iteration_ms / rollout_ms);
  return j;
}

}  // namespace

nlohmann::json BenchNearLimit(const BenchOptions& o) {
  nlohmann::json j;
  j["chamber-sine"] = Measure("chamber-sine", o);
  j["hand-40"] = Measure("hand-40", o);
  j["worst_iteration_over_rollout"] =
      std::max(j["chamber-sine"]["iteration_over_rollout"].get<double>(), j["hand-40"]["iteration_over_rollout"].get<double>());
  return j;
}

}  // namespace pneuma::bench
