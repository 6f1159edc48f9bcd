// Figure 3: time to converge of box-DDP against Ipopt (multiple shooting and
// direct collocation), cold from u = 0, each at its default tolerances; the
// figure states the final-J gap so "same optimum" is checked, not assumed.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <ostream>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/bench/bench_suite.h"
#include "pneuma/runners/bench/bench_timing.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::bench {
namespace {

nlohmann::json Race(const std::string& name, const BenchOptions& o) {
  const Problem p = BuildProblem(ShippedProblemConfig(name));
  const std::vector<std::string> names = {"boxddp", "ipopt-ms", "ipopt-dircol"};
  std::vector<std::unique_ptr<Solver>> solvers;
  for (const auto& n : names) {
    solvers.push_back(MakeSolver(n));
    solvers.back()->Setup(p);
  }
  const int reps = o.quick ? 2 : 7;
  std::vector<std::vector<Sample>> t(names.size());
  std::vector<double> cost(names.size()), iters(names.size());
  std::vector<std::string> status(names.size());
  for (int r = 0; r < reps; ++r)
    for (size_t i = 0; i < names.size(); ++i) {
      const double w0 = WallSeconds(), c0 = ThreadCpuSeconds();
      const SolveResult& res = solvers[i]->Solve(p);
      t[i].push_back({WallSeconds() - w0, ThreadCpuSeconds() - c0});
      cost[i] = res.cost;
      iters[i] = res.iterations;
      status[i] = StatusName(res.status);
    }
  const double best = *std::min_element(cost.begin(), cost.end());
  nlohmann::json j;
  j["problem"] = name;
  for (size_t i = 0; i < names.size(); ++i) {
    j[names[i]] = TimingJson(t[i]);
    j[names[i]]["cost"] = cost[i];
    j[names[i]]["gap_to_best_rel"] = (cost[i] - best) / std::max(1e-300, std::abs(best));
    j[names[i]]["iterations"] = iters[i];
    j[names[i]]["status"] = status[i];
  }
  // Warm re-solve from the optimum's controls (what a receding-horizon loop
  // pays when nothing moved): box-DDP only.
  const Trajectory warm = solvers[0]->Solve(p).traj;
  std::vector<Sample> tw;
  int warm_iterations = 0;
  for (int r = 0; r < (o.quick ? 20 : 200); ++r) {
    const double w0 = WallSeconds(), c0 = ThreadCpuSeconds();
    warm_iterations = solvers[0]->Solve(p, &warm).iterations;
    tw.push_back({WallSeconds() - w0, ThreadCpuSeconds() - c0});
  }
  j["boxddp_warm"] = TimingJson(tw);
  j["boxddp_warm"]["iterations"] = warm_iterations;
  const double ddp = WallStats(t[0]).median_s;
  j["ipopt_ms_over_boxddp"] = WallStats(t[1]).median_s / ddp;
  j["ipopt_dircol_over_boxddp"] = WallStats(t[2]).median_s / ddp;
  j["boxddp_ms_gap_rel"] = std::abs(cost[0] - cost[1]) / std::max(1e-300, std::abs(cost[1]));
  if (o.progress)
    *o.progress << fmt::format("  {}: boxddp {:.3f} ms (warm {:.3f} ms), ipopt-ms {:.1f} ms (x{:.0f}), ipopt-dircol {:.1f} ms (x{:.0f}); J gap {:.1e}\n",
                               name, 1e3 * ddp, 1e3 * WallStats(tw).median_s, 1e3 * WallStats(t[1]).median_s, j["ipopt_ms_over_boxddp"].get<double>(),
                               1e3 * WallStats(t[2]).median_s, j["ipopt_dircol_over_boxddp"].get<double>(),
                               j["boxddp_ms_gap_rel"].get<double>());
  return j;
}

}  // namespace

nlohmann::json BenchVsIpopt(const BenchOptions& o) {
  nlohmann::json j;
  j["chamber-sine"] = Race("chamber-sine", o);
  j["joint-1dof"] = Race("joint-1dof", o);
  return j;
}

}  // namespace pneuma::bench
