#include "pneuma/runners/loops/adapt_experiment.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>

#include "pneuma/common/child_process.h"
#include "pneuma/common/output_file.h"
#include "pneuma/runners/loops/experiments.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/adapt/adapt_session.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/loops/udp_loop.h"
#include "pneuma/runners/studies/machine_info.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

constexpr double kWindowS = 5.0;
constexpr double kLastS = 30.0;  // the issue's "RMSE over the last 30 s"
constexpr uint64_t kRigSeed = 17;

// The rig unlike the planning model (hardware/sim/rig_config.cc keys): the
// valve's open area -25 %, its opening offset +0.05 V, a seal leak, and a
// small reservoir with a weak pump, so the supply sags while the chamber
// draws air and recovers when the pump switches on.
constexpr const char* kRigYaml = R"(# pneuma experiment adapt: a rig unlike the planning model
mode: chamber
n_act: 1
rate_hz: 200
valve:
  a_max: 6.0e-7      # default 8.0e-7: -25 %
  u0: 0.45           # default 0.4: +0.05 V
chamber:
  a_seal: 1.0e-8     # default 0: sealed
compressor:
  model: reservoir
  reservoir_volume: 2.0e-4  # default 5.0e-3: a small tank that sags
  p_on: 520000              # default 600000: the supply swings 520..630 kPa
  p_off: 630000
  pump_mass_flow: 1.0e-4    # default 6.0e-3: a weak pump (about 2.5x a 2 Hz chamber's use)
)";

struct Target {
  std::string label;
  ProblemConfig cfg;
};

// The jump target planned with the thin-plate chamber carrying the rig's own
// valve and seal, read from the rig's configuration: what a perfect valve
// model reaches on this rig, the bound of the jump goal (no adaptation).
Target RigValveJump() {
  const RigConfig rig = ParseRigConfig(kRigYaml, "adapt-rig.yaml");
  Target t{"jump-rig-valve", ChamberJumpConfig()};
  t.cfg.name = "chamber-jump-rig-valve";
  t.cfg.model = ModelKind::kThinPlate;
  t.cfg.thinplate.valve = rig.valve;
  t.cfg.thinplate.a_seal = rig.chamber_a_seal;
  return t;
}

std::vector<Target> Targets() {
  std::vector<Target> t;
  t.push_back({"sine", ShippedProblemConfig("chamber-sine")});
  t.push_back({"random", ShippedProblemConfig("chamber-random")});
  t.push_back({"jump", ChamberJumpConfig()});
  return t;
}

// RMSE [kPa] per 5 s window of plant time, from the tick log (p_kPa, pdes_kPa).
std::vector<double> WindowRmse(const std::string& ticks, double duration, double settle_s) {
  const int n = static_cast<int>(std::ceil(duration / kWindowS - 1e-9));
  std::vector<double> sse(static_cast<size_t>(n), 0.0), cnt(static_cast<size_t>(n), 0.0);
  std::ifstream in(ticks);
  if (!in) throw std::runtime_error(fmt::format("experiment adapt: cannot read the tick log {}", ticks));
  std::string line;
  while (std::getline(in, line)) {
    const nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_discarded() || !j.contains("t") || !j.contains("p_kPa") || !j.contains("pdes_kPa")) continue;
    const double t = j["t"].get<double>();
    if (t < settle_s || !j["pdes_kPa"][0].is_number()) continue;
    const int w = std::min(n - 1, static_cast<int>(t / kWindowS));
    const double e = j["pdes_kPa"][0].get<double>() - j["p_kPa"][0].get<double>();
    sse[static_cast<size_t>(w)] += e * e;
    cnt[static_cast<size_t>(w)] += 1;
  }
  std::vector<double> out;
  for (int w = 0; w < n; ++w)
    out.push_back(cnt[static_cast<size_t>(w)] > 0 ? std::sqrt(sse[static_cast<size_t>(w)] / cnt[static_cast<size_t>(w)])
                                                  : std::nan(""));
  return out;
}

// RMS over the windows that start in the last kLastS seconds (equal-length windows).
double LastRmse(const std::vector<double>& w) {
  const size_t k = static_cast<size_t>(std::lround(kLastS / kWindowS));
  double s = 0;
  size_t n = 0;
  for (size_t i = w.size() > k ? w.size() - k : 0; i < w.size(); ++i)
    if (std::isfinite(w[i])) {
      s += w[i] * w[i];
      ++n;
    }
  return n ? std::sqrt(s / static_cast<double>(n)) : std::nan("");
}

nlohmann::json OrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

struct RunResult {
  UdpLoopSummary s;
  std::vector<double> windows;
  nlohmann::json adaptation;  // null without --adapt
  nlohmann::json decisions = nlohmann::json::array();
};

RunResult RunOnce(const ExperimentOptions& o, const Target& target, bool adapt, double duration,
                  const std::filesystem::path& dir, const std::string& rig_yaml) {
  MpcController mpc(target.cfg, MakeSolver(o.solver), MpcSettings{});
  std::unique_ptr<AdaptSession> session;
  AdaptOptions ao;
  ao.log = (dir / fmt::format("adapt-{}.csv", target.label)).string();
  ao.force = true;  // the experiment's own files of its last run
  if (adapt) session = std::make_unique<AdaptSession>(mpc, target.cfg, ao);
  struct Ctx {
    const ExperimentOptions* o;
    double duration;
    std::string rig_yaml;
    std::unique_ptr<ChildProcess> rig;
  } ctx{&o, duration, rig_yaml, nullptr};
  UdpLoopOptions lo;
  lo.listen = "udp://127.0.0.1:0";
  lo.duration_s = duration;
  lo.rate_hz = 1.0 / target.cfg.dt;
  lo.tick_s = target.cfg.dt;
  lo.rt_priority = 20;
  lo.log_path = (dir / fmt::format("adapt-{}-{}.ticks.jsonl", target.label, adapt ? "on" : "off")).string();
  lo.force = true;  // the experiment's own files of its last run
  lo.on_bound = [](int port, void* c) {
    auto& x = *static_cast<Ctx*>(c);
    x.rig = std::make_unique<ChildProcess>(std::vector<std::string>{
        x.o->pneuma_binary, "rig", "--controller", fmt::format("udp://127.0.0.1:{}", port), "--config", x.rig_yaml,
        "--n-act", "1", "--mode", "chamber", "--rate", "200", "--seed", fmt::format("{}", kRigSeed), "--duration",
        fmt::format("{}", x.duration + 1.0), "--quiet"});
  };
  lo.on_bound_ctx = &ctx;
  if (session) session->Start();
  RunResult r;
  r.s = RunUdpController(mpc, lo);
  if (session) session->Stop();
  if (ctx.rig) ctx.rig->Terminate();
  r.windows = WindowRmse(lo.log_path, duration, lo.settle_s);
  if (session) {
    r.adaptation = session->SummaryJson();
    session->CommitLog();
    for (const AdaptCandidate& c : session->adapter().history())
      r.decisions.push_back({{"t", c.t},
                             {"outcome", AdaptOutcomeName(c.outcome)},
                             {"c2", c.params.c2}, {"c3", c.params.c3}, {"c4", c.params.c4}, {"c7", c.params.c7},
                             {"c8", c.params.c8}, {"c9", c.params.c9}, {"cg", c.params.cg},
                             {"heldout_before_kpa", OrNull(c.heldout_before_kpa)},
                             {"heldout_after_kpa", OrNull(c.heldout_after_kpa)},
                             {"condition", OrNull(c.condition)},
                             {"refit_ms", OrNull(c.refit_ms)},
                             {"reason", c.reason}});
  }
  return r;
}

nlohmann::json RunLine(const Target& target, bool adapt, double duration, const std::string& solver,
                       const RunResult& r) {
  nlohmann::json j = r.s.ToJson();
  j["experiment"] = "adapt";
  j["target"] = target.label;
  j["problem"] = target.cfg.name;
  j["solver"] = solver;
  j["adapt"] = adapt;
  j["mode"] = "closed_loop_udp";
  j["duration_s"] = duration;
  j["rig_seed"] = kRigSeed;
  nlohmann::json w = nlohmann::json::array();
  for (double v : r.windows) w.push_back(OrNull(v));
  j["window_s"] = kWindowS;
  j["window_rmse_kPa"] = w;
  j["last30_rmse_kPa"] = LastRmse(r.windows);
  if (adapt) {
    j["adaptation"] = r.adaptation;
    j["decisions"] = r.decisions;
  }
  j["git_revision"] = GitRevision();
  j["machine"] = MachineInfo();
  j["date"] = UtcNow();
  return j;
}

}  // namespace

std::string RunAdaptExperiment(const ExperimentOptions& o, const std::string& out) {
  const double duration = o.duration_s > 0 ? o.duration_s : 120.0;
  const std::filesystem::path dir = std::filesystem::path(out).parent_path();
  const std::string rig_yaml = (dir / "adapt-rig.yaml").string();
  WriteFileAtomic(rig_yaml, kRigYaml, true);
  std::string windows_csv = "target,window_start_s,rmse_off_kPa,rmse_on_kPa\n";
  fmt::print("{:<7} {:>14} {:>14} {:>7} {:>16} {:>12} {:>12} {:>10} {:>22}\n", "target", "last30 off kPa",
             "last30 on kPa", "ratio", "worst window on/off", "lag p99 off", "lag p99 on", "late on",
             "swaps/rej/reverts");
  bool all_met = true;
  double jump_off = std::nan("");
  for (const Target& t : Targets()) {
    const RunResult off = RunOnce(o, t, false, duration, dir, rig_yaml);
    if (t.label == "jump") jump_off = LastRmse(off.windows);
    AppendJsonLine(out, RunLine(t, false, duration, o.solver, off));
    const RunResult on = RunOnce(o, t, true, duration, dir, rig_yaml);
    AppendJsonLine(out, RunLine(t, true, duration, o.solver, on));
    double worst = 0;
    for (size_t w = 0; w < off.windows.size() && w < on.windows.size(); ++w) {
      windows_csv += fmt::format("{},{},{},{}\n", t.label, w * kWindowS, off.windows[w], on.windows[w]);
      if (std::isfinite(off.windows[w]) && std::isfinite(on.windows[w]) && off.windows[w] > 0)
        worst = std::max(worst, on.windows[w] / off.windows[w]);
    }
    const double ratio = LastRmse(on.windows) / LastRmse(off.windows);
    const double lag = on.s.lag_ms_p99 / off.s.lag_ms_p99;
    const auto& a = on.adaptation;
    fmt::print("{:<7} {:>14.3f} {:>14.3f} {:>7.2f} {:>16.2f} {:>9.2f} ms {:>9.2f} ms {:>10} {:>10}/{}/{}\n", t.label,
               LastRmse(off.windows), LastRmse(on.windows), ratio, worst, off.s.lag_ms_p99, on.s.lag_ms_p99,
               on.s.late_replies, a.value("swaps", 0), a.value("rejections", 0), a.value("reverts", 0));
    const bool met = ratio <= 0.7 && worst <= 1.05 && lag <= 1.10 && on.s.late_replies <= off.s.late_replies &&
                     on.s.planner_overruns <= off.s.planner_overruns;
    all_met = all_met && met;
    fmt::print("{:<7} goals: last-30 s ratio <= 0.7: {}; no window > 1.05x: {}; lag p99 within 10 %: {} ({:.2f}x); "
               "late replies {} vs {}, planner overruns {} vs {} (on vs off)\n",
               t.label, ratio <= 0.7 ? "met" : "NOT met", worst <= 1.05 ? "met" : "NOT met",
               lag <= 1.10 ? "met" : "NOT met", lag, on.s.late_replies, off.s.late_replies, on.s.planner_overruns,
               off.s.planner_overruns);
  }
  const Target bound = RigValveJump();
  const RunResult best = RunOnce(o, bound, false, duration, dir, rig_yaml);
  nlohmann::json line = RunLine(bound, false, duration, o.solver, best);
  line["reference_model"] = "thin-plate with the rig's own valve and seal (no adaptation)";
  AppendJsonLine(out, line);
  fmt::print("jump with the rig's own valve and seal in the planner (thin-plate, no adaptation): last-30 s {:.3f} kPa, "
             "{:.2f}x the unadapted run: the best any valve model reaches here\n",
             LastRmse(best.windows), LastRmse(best.windows) / jump_off);
  WriteFileAtomic((dir / "adapt-windows.csv").string(), windows_csv, true);
  fmt::print("adapt: every goal {}; figures: /usr/bin/python3 reports/adapt_figures.py {}\n",
             all_met ? "met" : "NOT met for at least one target (see above)", dir.string());
  return out;
}

}  // namespace pneuma
