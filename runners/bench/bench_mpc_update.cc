// Figures 1 and 5: the hand-40 MPC update as the runner does it (x0 and inputs
// from the newest sample, reference window from now, warm start from the
// shifted previous solution, the runner's iteration cap), block path against
// the stacked dense path, and the block path on 1 vs 2 threads.
#include <fmt/format.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <ostream>

#include "pneuma/problems/registry.h"
#include "pneuma/runners/bench/bench_suite.h"
#include "pneuma/runners/bench/bench_timing.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/plant.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::bench {
namespace {

constexpr int kWarmupTicks = 5;  // the first plans start cold; the figure is the warm update

std::unique_ptr<MpcController> MakeController(const ProblemConfig& cfg, const std::string& separable, int threads,
                                              int iterations = MpcSettings{}.iterations) {
  auto solver = MakeSolver("boxddp");
  solver->Set("separable", separable);
  solver->Set("threads", std::to_string(threads));
  MpcSettings ms;
  ms.iterations = iterations;
  return std::make_unique<MpcController>(cfg, std::move(solver), ms);
}

// Drives the planning model in closed loop with the first controller; every
// controller answers and plans on the same samples, as the real-time runner
// does: reply from the current policy, then plan from the answered sample
// (for the next tick). times[c] gets one sample per tick after the warm-up.
// `every[c]` > 1 plans controller c only on every such tick (the slow dense path).
void RunTicks(Plant& plant, std::vector<MpcController*> ctrls, int ticks, std::vector<int> every,
              std::vector<std::vector<Sample>>& times, const std::function<void(int)>& after_plan = {}) {
  PlantSample s, answered;
  double u[kMaxActuators], scratch[kMaxActuators];
  times.assign(ctrls.size(), {});
  for (int t = 0; t < kWarmupTicks + ticks; ++t) {
    plant.Sample(s);
    for (size_t c = 0; c < ctrls.size(); ++c) {
      double* out = c == 0 ? u : scratch;  // each keeps its own w = last command
      ctrls[c]->Reply(s, 0, out);
      if (t >= kWarmupTicks && (t - kWarmupTicks) % every[c] != 0) continue;
      answered = s;
      answered.answered = true;
      std::copy(out, out + ctrls[c]->n_act(), answered.u_answered.begin());
      const double w0 = WallSeconds(), c0 = ThreadCpuSeconds();
      ctrls[c]->PlanNow(answered);
      const Sample took{WallSeconds() - w0, ThreadCpuSeconds() - c0};
      if (t >= kWarmupTicks) times[c].push_back(took);
    }
    if (after_plan && t >= kWarmupTicks) after_plan(t);
    plant.Apply(u);
  }
}

}  // namespace

nlohmann::json BenchHand40Update(const BenchOptions& o) {
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  auto blocks = MakeController(cfg, "blocks", 1);
  auto stacked = MakeController(cfg, "stacked", 1);
  // The real-time-iteration variant (pneuma mpc --iterations 1): one DDP
  // iteration per update, the rest carried by the warm start.
  auto rti = MakeController(cfg, "blocks", 1, 1);
  auto plant = MakeModelPlant(cfg);
  const int ticks = o.quick ? 40 : 400, dense_every = o.quick ? 20 : 25;
  std::vector<std::vector<Sample>> times;
  long iterations_blocks = 0;
  RunTicks(*plant, {blocks.get(), stacked.get(), rti.get()}, ticks, {1, dense_every, 1}, times,
           [&](int) { iterations_blocks += blocks->last_solve().iterations; });
  const Stats b = WallStats(times[0]), d = WallStats(times[1]);
  const Stats bc = CpuStats(times[0]), dc = CpuStats(times[1]);
  nlohmann::json j;
  j["problem"] = "hand-40 (40 actuators, N = 100, dt = 5 ms), boxddp, MpcSettings defaults (iterations cap 10)";
  j["blocks"] = TimingJson(times[0]);
  j["stacked"] = TimingJson(times[1]);
  j["blocks_mean_iterations"] = static_cast<double>(iterations_blocks) / ticks;
  j["blocks_one_iteration"] = TimingJson(times[2]);
  j["update_ms"] = 1e3 * b.median_s;
  j["update_one_iteration_ms"] = 1e3 * WallStats(times[2]).median_s;
  j["update_cpu_ms"] = 1e3 * bc.median_s;
  j["block_vs_dense_ratio"] = d.median_s / b.median_s;
  j["block_vs_dense_ratio_cpu"] = dc.median_s / bc.median_s;
  if (o.progress)
    *o.progress << fmt::format("  hand-40 update: blocks {:.3f} ms, stacked {:.1f} ms (x{:.1f})\n", 1e3 * b.median_s,
                               1e3 * d.median_s, d.median_s / b.median_s);
  return j;
}

nlohmann::json BenchThreads(const BenchOptions& o) {
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  auto one = MakeController(cfg, "blocks", 1);
  auto two = MakeController(cfg, "blocks", 2);
  auto plant = MakeModelPlant(cfg);
  const int ticks = o.quick ? 40 : 400;
  std::vector<std::vector<Sample>> times;
  long mismatches = 0;
  // Bit for bit: the same commands, states and gains from either thread count.
  RunTicks(*plant, {one.get(), two.get()}, ticks, {1, 1}, times, [&](int) {
    const SolveResult &a = one->last_solve(), &b = two->last_solve();
    bool same = a.status == b.status && a.iterations == b.iterations && a.cost == b.cost;
    const int N = a.traj.N();
    for (int k = 0; same && k < N; ++k) {
      same = a.traj.us[k] == b.traj.us[k] && a.traj.xs[k + 1] == b.traj.xs[k + 1];
      for (int i = 0; same && i < a.K.nu(); ++i) same = a.K.Row(k, i) == b.K.Row(k, i);
    }
    if (!same) ++mismatches;
  });
  const Stats t1 = WallStats(times[0]), t2 = WallStats(times[1]);
  nlohmann::json j;
  j["problem"] = "hand-40 block update, boxddp, threads = 1 vs 2 (wall clock)";
  j["threads1"] = TimingJson(times[0]);
  j["threads2"] = TimingJson(times[1]);
  j["speedup"] = t1.median_s / t2.median_s;
  j["updates_compared"] = ticks;
  j["bitwise_mismatches"] = mismatches;
  j["bit_identical"] = mismatches == 0;
  if (o.progress)
    *o.progress << fmt::format("  threads: 1 -> {:.3f} ms, 2 -> {:.3f} ms (x{:.2f}), {} mismatches\n",
                               1e3 * t1.median_s, 1e3 * t2.median_s, t1.median_s / t2.median_s, mismatches);
  return j;
}

nlohmann::json BenchHand40ThinPlate(const BenchOptions& o) {
  // The reference in the same run: the shipped parametric hand-40 on the same threads.
  const ProblemConfig parametric = ShippedProblemConfig("hand-40");
  ProblemConfig thin = parametric;
  thin.model = ModelKind::kThinPlate;
  thin.integrator.substeps = kSubstepsAuto;
  auto tp = MakeController(thin, "blocks", 2);
  auto par = MakeController(parametric, "blocks", 2);
  auto plant = MakeModelPlant(thin);
  const int ticks = o.quick ? 20 : 200;
  std::vector<std::vector<Sample>> times;
  long iterations = 0;
  RunTicks(*plant, {tp.get(), par.get()}, ticks, {1, 1}, times,
           [&](int) { iterations += tp->last_solve().iterations; });
  const Stats t = WallStats(times[0]), r = WallStats(times[1]);
  nlohmann::json j;
  j["problem"] = "hand-40 planned with the thin-plate chamber (RK4, substeps from each block's stiffness), boxddp, "
                 "2 threads, MpcSettings defaults; reference: the parametric hand-40, same threads, same samples";
  j["thinplate"] = TimingJson(times[0]);
  j["parametric"] = TimingJson(times[1]);
  j["update_ms"] = 1e3 * t.median_s;
  j["parametric_update_ms"] = 1e3 * r.median_s;
  j["thinplate_over_parametric"] = t.median_s / r.median_s;
  j["mean_iterations"] = static_cast<double>(iterations) / ticks;
  if (o.progress)
    *o.progress << fmt::format("  hand-40 thin-plate update: {:.3f} ms (parametric {:.3f} ms), {:.2f} iterations\n",
                               1e3 * t.median_s, 1e3 * r.median_s, j["mean_iterations"].get<double>());
  return j;
}

}  // namespace pneuma::bench
