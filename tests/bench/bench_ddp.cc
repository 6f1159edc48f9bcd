// Google Benchmark view of the DDP figures of `pneuma bench` (runners/bench/):
// the per-call kernels, for profiling and for comparing builds.
//   build/tests/bench/bench_ddp [--benchmark_filter=RE]
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <functional>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/solvers/block_pool.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

// One warm-started hand-40 MPC update, as the runner does it, on the given path.
void Hand40Update(benchmark::State& state, const char* separable, int threads) {
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  auto solver = MakeSolver("boxddp");
  solver->Set("separable", separable);
  solver->Set("threads", std::to_string(threads));
  MpcController c(cfg, std::move(solver), MpcSettings{});
  auto plant = MakeModelPlant(cfg);
  PlantSample s;
  double u[kMaxActuators];
  // As the real-time runner: answer the sample, then plan from it for the next tick.
  auto answer = [&] {
    plant->Sample(s);
    c.Reply(s, 0, u);
    s.answered = true;
    std::copy(u, u + c.n_act(), s.u_answered.begin());
  };
  for (int t = 0; t < 5; ++t) {  // past the cold start
    answer();
    c.PlanNow(s);
    plant->Apply(u);
  }
  double solve_s = 0;
  for (auto _ : state) {
    state.PauseTiming();
    answer();
    state.ResumeTiming();
    c.PlanNow(s);
    state.PauseTiming();
    solve_s += c.last_solve().timings.solve_s;
    plant->Apply(u);
    state.ResumeTiming();
  }
  state.counters["iterations"] = c.last_solve().iterations;
  // The solver's share of the update (the rest: state, inputs and reference window, warm shift, policy copy).
  state.counters["solve_ms"] = benchmark::Counter(solve_s * 1e3, benchmark::Counter::kAvgIterations);
}
void BM_Hand40UpdateBlocks(benchmark::State& s) { Hand40Update(s, "blocks", 1); }
void BM_Hand40UpdateBlocks2Threads(benchmark::State& s) { Hand40Update(s, "blocks", 2); }
void BM_Hand40UpdateStacked(benchmark::State& s) { Hand40Update(s, "stacked", 1); }
BENCHMARK(BM_Hand40UpdateBlocks)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Hand40UpdateBlocks2Threads)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Hand40UpdateStacked)->Unit(benchmark::kMillisecond)->Iterations(3);

// A cold hand-40 block solve repeated on unchanged problem data: the block
// path's parallel efficiency without the MPC update's serial share.
void BM_Hand40ColdSolveBlocks(benchmark::State& state) {
  const Problem p = BuildProblem(ShippedProblemConfig("hand-40"));
  auto solver = MakeSolver("boxddp");
  solver->Set("threads", std::to_string(state.range(0)));
  solver->Setup(p);
  for (auto _ : state) benchmark::DoNotOptimize(solver->Solve(p).cost);
  state.counters["iterations"] = solver->last_result().iterations;
}
BENCHMARK(BM_Hand40ColdSolveBlocks)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// The block pool's own cost per Run: 40 tasks of ~1 us (the hand's blocks take ~20 us each).
void BM_BlockPoolRun(benchmark::State& state) {
  BlockPool pool(static_cast<int>(state.range(0)));
  std::array<double, 40> out{};
  const std::function<void(int)> task = [&](int i) {
    double x = i;
    for (int k = 0; k < 300; ++k) x = x * 0.999 + 1e-3;
    out[i] = x;
  };
  for (auto _ : state) {
    pool.Run(40, task);
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_BlockPoolRun)->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond)->UseRealTime();

// A cold solve of a shipped problem; the counter gives the time per iteration.
void ColdSolve(benchmark::State& state, const char* problem, const char* solver_name) {
  const Problem p = BuildProblem(ShippedProblemConfig(problem));
  auto solver = MakeSolver(solver_name);
  solver->Setup(p);
  int iterations = 0;
  for (auto _ : state) iterations = solver->Solve(p).iterations;
  state.counters["iterations"] = iterations;
}
void BM_ChamberSineBoxDdp(benchmark::State& s) { ColdSolve(s, "chamber-sine", "boxddp"); }
void BM_ChamberSineIpoptMs(benchmark::State& s) { ColdSolve(s, "chamber-sine", "ipopt-ms"); }
void BM_Joint1DofBoxDdp(benchmark::State& s) { ColdSolve(s, "joint-1dof", "boxddp"); }
BENCHMARK(BM_ChamberSineBoxDdp)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ChamberSineIpoptMs)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Joint1DofBoxDdp)->Unit(benchmark::kMicrosecond);

// The work no method can skip: F with Jacobians and the cost derivatives along a trajectory.
void BM_ChamberSineRolloutWithDerivatives(benchmark::State& state) {
  const Problem p = BuildProblem(ShippedProblemConfig("chamber-sine"));
  auto solver = MakeSolver("boxddp");
  solver->Setup(p);
  const Trajectory t = solver->Solve(p).traj;
  auto data = p.dynamics->CreateData();
  Eigen::VectorXd xn(p.nx()), lx(p.nx()), lu(p.nu());
  Eigen::MatrixXd fx(p.nx(), p.nx()), fu(p.nx(), p.nu()), lxx(p.nx(), p.nx()), lux(p.nu(), p.nx()), luu(p.nu(), p.nu());
  for (auto _ : state) {
    for (int k = 0; k < p.N; ++k) {
      const StageView s = p.View(k);
      p.dynamics->StepDiff(s, t.xs[k], t.us[k], xn, fx, fu, *data);
      p.cost->StageDiff(s, t.xs[k], t.us[k], lx, lu, lxx, lux, luu);
    }
    benchmark::DoNotOptimize(lxx.data());
  }
}
BENCHMARK(BM_ChamberSineRolloutWithDerivatives)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace pneuma

BENCHMARK_MAIN();
