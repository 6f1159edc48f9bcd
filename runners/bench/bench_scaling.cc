// Figure 4: time per iteration against the horizon N (chamber-sine, 25..400)
// and against the number of actuators (hand, 1..64), block path against the
// stacked dense path; the exponent is the least-squares slope in log-log.
#include <fmt/format.h>

#include <ostream>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/bench/bench_suite.h"
#include "pneuma/runners/bench/bench_timing.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::bench {
namespace {

// Median time per iteration of cold boxddp solves of p on the given path, by
// the thread's CPU clock: single-threaded work whose fit must not bend with
// the other load on a shared machine (wall time is in the other figures).
double PerIteration(const Problem& p, const std::string& separable, int reps, int& iterations) {
  auto solver = MakeSolver("boxddp");
  solver->Set("separable", separable);
  solver->Setup(p);
  std::vector<double> per;
  for (int r = 0; r < reps; ++r) {
    const double c0 = ThreadCpuSeconds();
    const SolveResult& res = solver->Solve(p);
    iterations = std::max(1, res.iterations);
    per.push_back((ThreadCpuSeconds() - c0) / iterations);
  }
  return Summarize(per).median_s;
}

}  // namespace

nlohmann::json BenchScaling(const BenchOptions& o) {
  nlohmann::json j;
  const int reps = o.quick ? 2 : 9;
  std::vector<double> ns, t_n;
  nlohmann::json rows_n = nlohmann::json::array();
  for (int N : {25, 50, 100, 200, 400}) {
    ProblemConfig c = ShippedProblemConfig("chamber-sine");
    c.N = N;
    const Problem p = BuildProblem(c);
    int it = 0;
    const double t = PerIteration(p, "blocks", reps, it);
    ns.push_back(N);
    t_n.push_back(t);
    rows_n.push_back({{"N", N}, {"ms_per_iteration", 1e3 * t}, {"iterations", it}});
  }
  j["clock"] = "thread CPU time";
  j["horizon"] = {{"problem", "chamber-sine, boxddp, cold"}, {"rows", rows_n}, {"exponent", LogLogSlope(ns, t_n)}};

  std::vector<double> na, t_block, na_dense, t_dense;
  nlohmann::json rows_a = nlohmann::json::array();
  for (int n : {1, 2, 4, 8, 16, 32, 64}) {
    ProblemConfig c = ShippedProblemConfig("hand-40");
    c.hand_config.n_act = n;
    const Problem p = BuildProblem(c);
    int it_b = 0, it_d = 0;
    const double tb = PerIteration(p, "blocks", reps, it_b);
    na.push_back(n);
    t_block.push_back(tb);
    nlohmann::json row = {{"actuators", n}, {"blocks_ms_per_iteration", 1e3 * tb}, {"blocks_iterations", it_b}};
    // The dense path grows as n^3 per stage: measured up to 32 actuators (64 takes minutes per figure).
    if (n <= (o.quick ? 8 : 32)) {
      const double td = PerIteration(p, "stacked", n >= 16 ? 1 : reps, it_d);
      na_dense.push_back(n);
      t_dense.push_back(td);
      row["stacked_ms_per_iteration"] = 1e3 * td;
      row["stacked_iterations"] = it_d;
    }
    rows_a.push_back(row);
  }
  j["actuators"] = {{"problem", "hand-n (hand-40 with n actuators), boxddp, cold"},
                    {"rows", rows_a},
                    {"exponent_blocks", LogLogSlope(na, t_block)},
                    {"exponent_stacked", LogLogSlope(na_dense, t_dense)}};
  j["exponent_N"] = LogLogSlope(ns, t_n);
  j["exponent_nact"] = LogLogSlope(na, t_block);
  if (o.progress)
    *o.progress << fmt::format("  scaling: exponent in N {:.3f}, in actuators {:.3f} (blocks), {:.3f} (stacked)\n",
                               j["exponent_N"].get<double>(), j["exponent_nact"].get<double>(),
                               LogLogSlope(na_dense, t_dense));
  return j;
}

}  // namespace pneuma::bench
