// Google Benchmark view of the stiff-model figure: one thin-plate chamber step
// (dt = 5 ms, with Jacobians) by CVODES and by RK4 with 4..64 substeps.
//   build/tests/bench/bench_models
#include <benchmark/benchmark.h>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"

namespace pneuma {
namespace {

void ThinPlateStep(benchmark::State& state, Integrator kind, int substeps) {
  ProblemConfig c = ShippedProblemConfig("chamber-thinplate");
  c.integrator.kind = kind;
  c.integrator.substeps = substeps;
  const Problem p = BuildProblem(c);
  auto data = p.dynamics->CreateData();
  Eigen::VectorXd x(2), u(1), xn(2);
  Eigen::MatrixXd fx(2, 2), fu(2, 1);
  x << 0.35, 0.3;
  u << 0.3;
  for (auto _ : state) {
    p.dynamics->StepDiff(p.View(0), x, u, xn, fx, fu, *data);
    benchmark::DoNotOptimize(xn.data());
  }
}
void BM_ThinPlateCvodes(benchmark::State& s) { ThinPlateStep(s, Integrator::kCvodes, 1); }
void BM_ThinPlateRk4(benchmark::State& s) { ThinPlateStep(s, Integrator::kRk4, static_cast<int>(s.range(0))); }
BENCHMARK(BM_ThinPlateCvodes)->Unit(benchmark::kMicrosecond);
// From 4: fewer substeps of 5 ms exceed RK4's stability limit, which the problem check refuses.
BENCHMARK(BM_ThinPlateRk4)->RangeMultiplier(2)->Range(4, 64)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace pneuma

BENCHMARK_MAIN();
