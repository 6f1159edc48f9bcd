#include "pneuma/runners/loops/experiments.h"

#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <numeric>
#include <thread>

#include "pneuma/common/child_process.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/studies/machine_info.h"
#include "pneuma/runners/control/closed_loop.h"
#include "pneuma/runners/loops/adapt_experiment.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/pidf_controller.h"
#include "pneuma/runners/control/rig_plant.h"
#include "pneuma/runners/loops/udp_loop.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

RigConfig ChamberRig(int n_act, uint64_t seed) {
  RigConfig rc;
  rc.n_act = n_act;
  rc.mode = RigMode::kChamber;
  rc.seed = seed;
  return rc;
}

nlohmann::json Line(const std::string& experiment, const std::string& problem, const std::string& controller,
                    const ClosedLoopMetrics& m, const ClosedLoopTrace& tr, double lead_ms) {
  nlohmann::json j = ClosedLoopToJson(m, tr, /*joint=*/false, ClosedLoopOptions{}.settle_s);
  j["experiment"] = experiment;
  j["problem"] = problem;
  j["solver"] = controller;
  j["mode"] = "closed_loop";
  j["status"] = "converged";
  j["metrics"]["anticipation_ms"] = lead_ms;
  j["dt"] = tr.t.size() > 1 ? tr.t[1] - tr.t[0] : 0.0;
  j["N"] = static_cast<int>(tr.t.size());
  j["git_revision"] = GitRevision();
  j["machine"] = MachineInfo();
  j["date"] = UtcNow();
  return j;
}

std::string MpcVsPidf(const ExperimentOptions& o, const std::string& out) {
  const double duration = o.duration_s > 0 ? o.duration_s : 6.0;
  std::vector<std::pair<std::string, ProblemConfig>> cases;
  cases.emplace_back("sine", ShippedProblemConfig("chamber-sine"));
  cases.emplace_back("random", ShippedProblemConfig("chamber-random"));
  ProblemConfig jump = ShippedProblemConfig("chamber-sine");
  jump.reference.kind = ReferenceKind::kJump;
  jump.reference.low = 150;
  jump.reference.high = 550;
  jump.reference.amplitude = 50;
  jump.reference.freq_hz = 1.0;
  jump.reference.mean_interval_s = 1.0;
  jump.reference.seed = 3;
  jump.name = "chamber-jump";
  cases.emplace_back("jump", jump);
  fmt::print("{:<8} {:<12} {:>10} {:>10} {:>12}\n", "ref", "controller", "rmse kPa", "max kPa", "lead ms");
  for (const auto& [label, cfg] : cases) {
    MpcController mpc(cfg, MakeSolver(o.solver), MpcSettings{});
    PidfController pidf(cfg, PidfGains{});
    double rmse[2];
    int i = 0;
    for (Controller* c : {static_cast<Controller*>(&mpc), static_cast<Controller*>(&pidf)}) {
      auto plant = MakeRigPlant(ChamberRig(1, 11));
      ClosedLoopOptions co;
      co.duration_s = duration;
      co.latency = LatencyModel::Parse(c == &mpc ? "measured" : "0");
      ClosedLoopTrace tr;
      const ClosedLoopMetrics m = RunClosedLoop(*c, *plant, co, &tr);
      const double lead = label == "sine" ? 0.0 : MeanAnticipationMs(tr, 0);
      rmse[i++] = m.rmse_kPa;
      fmt::print("{:<8} {:<12} {:>10.2f} {:>10.1f} {:>12.1f}\n", label, c->name(), m.rmse_kPa, m.max_error_kPa, lead);
      AppendJsonLine(out, Line("mpc-vs-pidf", cfg.name, c->name(), m, tr, lead));
    }
    fmt::print("{:<8} PIDF/MPC RMSE ratio {:.2f}\n", label, rmse[1] / rmse[0]);
  }
  return out;
}

std::string Robustness(const ExperimentOptions& o, const std::string& out) {
  const double duration = o.duration_s > 0 ? o.duration_s : 6.0;
  // Two actuators planned with the volume-locked, leak-free parametric model.
  ProblemConfig cfg = ShippedProblemConfig("hand-40");
  cfg.hand_config.n_act = 2;
  cfg.name = "hand-2";
  double rmse[2];
  int i = 0;
  for (RigMode mode : {RigMode::kChamber, RigMode::kHand}) {
    RigConfig rc = ChamberRig(2, 5);
    rc.mode = mode;  // hand: both muscles on one joint, moving and leaking
    MpcController mpc(cfg, MakeSolver(o.solver), MpcSettings{});
    auto plant = MakeRigPlant(rc);
    ClosedLoopOptions co;
    co.duration_s = duration;
    ClosedLoopTrace tr;
    ClosedLoopMetrics m = RunClosedLoop(mpc, *plant, co, &tr);
    m.plant = mode == RigMode::kChamber ? "simulated_rig/locked_chambers" : "simulated_rig/moving_leaking_muscles";
    rmse[i++] = m.rmse_kPa;
    fmt::print("{:<40} rmse {:.2f} kPa, max {:.1f} kPa\n", m.plant, m.rmse_kPa, m.max_error_kPa);
    AppendJsonLine(out, Line("robustness", cfg.name, mpc.name(), m, tr, 0.0));
  }
  fmt::print("RMSE growth from locked chambers to moving, leaking muscles: x{:.2f}\n", rmse[1] / rmse[0]);
  return out;
}

// The result line of an experiment run over UDP: the loop's summary and
// what ran, where and when.
nlohmann::json UdpExperimentLine(const std::string& experiment, const std::string& problem, const std::string& solver,
                                 double duration_s, const UdpLoopSummary& s) {
  nlohmann::json j = s.ToJson();
  j["experiment"] = experiment;
  j["problem"] = problem;
  j["solver"] = solver;
  j["mode"] = "closed_loop_udp";
  j["duration_s"] = duration_s;
  j["git_revision"] = GitRevision();
  j["machine"] = MachineInfo();
  j["date"] = UtcNow();
  return j;
}

std::string Hand(const ExperimentOptions& o, const std::string& out) {
  const double duration = o.duration_s > 0 ? o.duration_s : 60.0;
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  auto solver = MakeSolver(o.solver);
  solver->Set("threads", "2");
  MpcController mpc(cfg, std::move(solver), MpcSettings{});
  // The rig, a separate process, is started once the controller is bound,
  // from this (the main) thread: it dies with pneuma, even on SIGKILL
  // (common/child_process.h), and ends with the loop.
  struct Ctx {
    const ExperimentOptions* o;
    double duration;
    std::unique_ptr<ChildProcess> rig;
  } ctx{&o, duration, nullptr};
  UdpLoopOptions lo;
  lo.listen = "udp://127.0.0.1:0";
  lo.duration_s = duration;
  lo.rate_hz = 200;
  lo.rt_priority = 20;  // as `pneuma mpc` (a warning without the privilege)
  lo.on_bound = [](int port, void* c) {
    auto& x = *static_cast<Ctx*>(c);
    const std::string bin = x.o->pneuma_binary;
    x.rig = std::make_unique<ChildProcess>(std::vector<std::string>{
        bin, "rig", "--controller", fmt::format("udp://127.0.0.1:{}", port), "--n-act", "40", "--mode", "hand",
        "--rate", "200", "--duration", fmt::format("{}", x.duration), "--quiet"});
  };
  lo.on_bound_ctx = &ctx;
  const UdpLoopSummary s = RunUdpController(mpc, lo);
  if (ctx.rig) ctx.rig->Terminate();  // the loop ended (its duration, or a signal): the rig ends with it
  nlohmann::json j = UdpExperimentLine("hand", cfg.name, mpc.name(), duration, s);
  const double mean_rmse = s.rmse_kPa.empty() ? 0 : std::accumulate(s.rmse_kPa.begin(), s.rmse_kPa.end(), 0.0) / s.rmse_kPa.size();
  fmt::print("hand-40 over UDP, {:.0f} s at 200 Hz: {} STATEs answered, {} late, reply latency p50/p99/max "
             "{:.0f}/{:.0f}/{:.0f} us, policy lag (state to policy ready) p50/p99 {:.1f}/{:.1f} ms, planner overruns {}/{}, mean RMSE {:.2f} kPa\n",
             duration, s.states_answered, s.late_replies, s.reply_us_p50, s.reply_us_p99, s.reply_us_max, s.lag_ms_p50,
             s.lag_ms_p99, s.planner_overruns, s.plans, mean_rmse);
  AppendJsonLine(out, j);
  return out;
}

// The reference channel end to end (docs/reference-channel.md): the MPC on
// chamber-sine over UDP with --reference, the simulated rig and `pneuma
// command --generator jump` as separate processes. The tracking metric is
// against the streamed target (DesiredPressure follows the stream), so the
// problem's sine plays no part once the first REFERENCE is in.
std::string Commanded(const ExperimentOptions& o, const std::string& out) {
  const double duration = o.duration_s > 0 ? o.duration_s : 10.0;
  const ProblemConfig cfg = ShippedProblemConfig("chamber-sine");
  MpcController mpc(cfg, MakeSolver(o.solver), MpcSettings{});
  const std::string commander_summary = (std::filesystem::path(out).parent_path() / "commanded-commander.json").string();
  struct Ctx {
    const ExperimentOptions* o;
    double duration;
    int listen_port = 0;
    std::string commander_summary;
    std::unique_ptr<ChildProcess> rig, commander;
  } ctx{&o, duration, 0, commander_summary, nullptr, nullptr};
  UdpLoopOptions lo;
  lo.listen = "udp://127.0.0.1:0";
  lo.reference = "udp://127.0.0.1:0";
  lo.duration_s = duration;
  lo.rate_hz = 1.0 / cfg.dt;
  lo.tick_s = cfg.dt;
  lo.rt_priority = 20;
  lo.settle_s = 1.0;  // the first REFERENCE arrives within the first 0.1 s; then the step response settles
  lo.on_bound = [](int port, void* c) { static_cast<Ctx*>(c)->listen_port = port; };
  lo.on_reference_bound = [](int port, void* c) {
    auto& x = *static_cast<Ctx*>(c);
    const std::string bin = x.o->pneuma_binary;
    x.rig = std::make_unique<ChildProcess>(std::vector<std::string>{
        bin, "rig", "--controller", fmt::format("udp://127.0.0.1:{}", x.listen_port), "--n-act", "1", "--mode",
        "chamber", "--rate", fmt::format("{}", 1.0 / ShippedProblemConfig("chamber-sine").dt), "--duration",
        fmt::format("{}", x.duration), "--quiet"});
    x.commander = std::make_unique<ChildProcess>(std::vector<std::string>{
        bin, "command", "--to", fmt::format("udp://127.0.0.1:{}", port), "--generator", "jump", "--low", "1.5e5",
        "--high", "5.5e5", "--period", "1", "--rate", "20", "--duration", fmt::format("{}", x.duration),
        "--summary", x.commander_summary, "--force"});
  };
  lo.on_bound_ctx = &ctx;
  const UdpLoopSummary s = RunUdpController(mpc, lo);
  if (ctx.rig) ctx.rig->Terminate();
  if (ctx.commander) ctx.commander->Terminate();
  nlohmann::json j = UdpExperimentLine("commanded", cfg.name, mpc.name(), duration, s);
  fmt::print("commanded (jump targets at 20 Hz over the reference channel), {:.0f} s: {} STATEs answered, {} late; "
             "REFERENCEs accepted {}, refused {}; RMSE to the streamed target {:.2f} kPa, max {:.1f} kPa\n",
             duration, s.states_answered, s.late_replies, s.references_accepted, s.references_refused,
             s.rmse_kPa.empty() ? 0.0 : s.rmse_kPa[0], s.max_error_kPa.empty() ? 0.0 : s.max_error_kPa[0]);
  AppendJsonLine(out, j);
  return out;
}

}  // namespace

std::string RunExperiment(const ExperimentOptions& o) {
  std::filesystem::create_directories(o.out_dir);
  const std::string out = (std::filesystem::path(o.out_dir) / (o.name + ".jsonl")).string();
  if (o.name != "mpc-vs-pidf" && o.name != "robustness" && o.name != "hand" && o.name != "commanded" &&
      o.name != "adapt")
    throw std::invalid_argument(
        fmt::format("unknown experiment '{}'; valid: mpc-vs-pidf, robustness, hand, commanded, adapt", o.name));
  if (std::filesystem::exists(out)) std::filesystem::remove(out);  // an experiment's file is its own last run
  if (o.name == "mpc-vs-pidf") return MpcVsPidf(o, out);
  if (o.name == "robustness") return Robustness(o, out);
  if (o.name == "commanded") return Commanded(o, out);
  if (o.name == "adapt") return RunAdaptExperiment(o, out);  // runners/loops/adapt_experiment.h
  return Hand(o, out);
}

}  // namespace pneuma
