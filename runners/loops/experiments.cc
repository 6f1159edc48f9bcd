#include "pneuma/runners/loops/experiments.h"

#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <thread>

#include "pneuma/common/child_process.h"
#include "pneuma/common/tracking_error.h"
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
  cases.emplace_back("jump", ChamberJumpConfig());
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

// The hand's MPC as the experiments run it: the 40 blocks on 2 planner threads.
std::unique_ptr<MpcController> HandMpc(const ExperimentOptions& o, const ProblemConfig& cfg) {
  auto solver = MakeSolver(o.solver);
  solver->Set("threads", "2");
  return std::make_unique<MpcController>(cfg, std::move(solver), MpcSettings{});
}

std::string Hand(const ExperimentOptions& o, const std::string& out) {
  const double duration = o.duration_s > 0 ? o.duration_s : 60.0;
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  const auto hand_mpc = HandMpc(o, cfg);
  MpcController& mpc = *hand_mpc;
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
  const double mean_rmse = OverChannels(s.rmse_kPa).mean;
  fmt::print("hand-40 over UDP, {:.0f} s at 200 Hz: {} STATEs answered, {} late, reply latency p50/p99/max "
             "{:.0f}/{:.0f}/{:.0f} us, policy lag (state to policy ready) p50/p99 {:.1f}/{:.1f} ms, planner overruns {}/{}, mean RMSE {:.2f} kPa\n",
             duration, s.states_answered, s.late_replies, s.reply_us_p50, s.reply_us_p99, s.reply_us_max, s.lag_ms_p50,
             s.lag_ms_p99, s.planner_overruns, s.plans, mean_rmse);
  AppendJsonLine(out, j);
  return out;
}

// The deployable controller end to end (docs/reference-channel.md,
// "The commanded experiment"): the 40-muscle rig as its own process, a
// controller on hand-40 with its reference endpoint, and `pneuma command`
// streaming joint torques and co-contraction for the 20 joints (a hand
// gesture: smooth moves plus instantaneous changes of the whole future).
// The tracking metrics are against the streamed target.
constexpr char kGestureSeed[] = "7";

struct CommandedCtx {
  const ExperimentOptions* o;
  double duration;
  std::string commander_summary;
  int listen_port = 0;
  std::unique_ptr<ChildProcess> rig, commander;
};

void StartRigAndCommander(int reference_port, void* c) {
  auto& x = *static_cast<CommandedCtx*>(c);
  const std::string bin = x.o->pneuma_binary;
  x.rig = std::make_unique<ChildProcess>(std::vector<std::string>{
      bin, "rig", "--controller", fmt::format("udp://127.0.0.1:{}", x.listen_port), "--n-act", "40", "--mode", "hand",
      "--rate", "200", "--duration", fmt::format("{}", x.duration), "--quiet"});
  // Torques within +-0.12 N m (+-88 kPa between a joint's muscles) around
  // 300 kPa of co-contraction; a new posture every 2 s on average.
  x.commander = std::make_unique<ChildProcess>(std::vector<std::string>{
      bin, "command", "--to", fmt::format("udp://127.0.0.1:{}", reference_port), "--mode", "torque", "--n-act", "40",
      "--generator", "gesture", "--low", "-0.12", "--high", "0.12", "--p-cc", "3e5", "--period", "2", "--seed",
      kGestureSeed, "--rate", "20", "--duration", fmt::format("{}", x.duration + 2), "--summary", x.commander_summary,
      "--force"}, ChildOptions{/*stdout_to_null=*/true, x.commander_summary + ".log"});
}

UdpLoopSummary RunCommanded(Controller& c, const ProblemConfig& cfg, CommandedCtx& ctx) {
  UdpLoopOptions lo;
  lo.listen = "udp://127.0.0.1:0";
  lo.reference = "udp://127.0.0.1:0";
  lo.joint = TorqueMapping{cfg.joint.area, cfg.joint.r_p};
  lo.duration_s = ctx.duration;
  lo.rate_hz = 1.0 / cfg.dt;
  lo.tick_s = cfg.dt;
  lo.rt_priority = 20;
  lo.settle_s = 1.0;  // the first REFERENCE arrives within the first 0.1 s; then the hand settles on it
  lo.on_bound = [](int port, void* x) { static_cast<CommandedCtx*>(x)->listen_port = port; };
  lo.on_reference_bound = StartRigAndCommander;
  lo.on_bound_ctx = &ctx;
  UdpLoopSummary s = RunUdpController(c, lo);
  if (ctx.rig) ctx.rig->Terminate();
  if (ctx.commander) ctx.commander->Terminate();
  return s;
}

std::string Commanded(const ExperimentOptions& o, const std::string& out) {
  const double duration = o.duration_s > 0 ? o.duration_s : 60.0;
  const ProblemConfig cfg = ShippedProblemConfig("hand-40");
  const auto hand_mpc = HandMpc(o, cfg);
  MpcController& mpc = *hand_mpc;
  PidfController pidf(cfg, PidfGains{});
  fmt::print("commanded: hand-40 over UDP at 200 Hz, {:.0f} s per controller; `pneuma command --mode torque "
             "--generator gesture` streams 20 joint torques and co-contractions\n",
             duration);
  fmt::print("{:<12} {:>14} {:>14} {:>16} {:>16} {:>12} {:>10} {:>6}\n", "controller", "p RMSE kPa", "p worst kPa",
             "tau RMSE mNm", "tau worst mNm", "react p50/99", "lag p99", "late");
  double rmse[2] = {0, 0};
  int i = 0;
  for (Controller* c : {static_cast<Controller*>(&mpc), static_cast<Controller*>(&pidf)}) {
    const std::string label = c == &mpc ? "mpc" : "pidf";
    const std::string commander_summary =
        (std::filesystem::path(out).parent_path() / ("commanded-commander-" + label + ".json")).string();
    CommandedCtx ctx{&o, duration, commander_summary, 0, nullptr, nullptr};
    const UdpLoopSummary s = RunCommanded(*c, cfg, ctx);
    const StreamTrackingSummary& st = s.stream;
    const MeanAndWorst p = OverChannels(s.rmse_kPa), tau = OverChannels(st.torque_rmse_Nm);
    rmse[i++] = p.mean;
    fmt::print("{:<12} {:>14.2f} {:>14.2f} {:>16.2f} {:>16.2f} {:>6.1f}/{:<5.1f} {:>10.2f} {:>6}\n", c->name(), p.mean,
               p.worst, 1e3 * tau.mean, 1e3 * tau.worst, st.reaction_ms_p50, st.reaction_ms_p99, s.lag_ms_p99, s.late_replies);
    fmt::print("{:<12} {} STATEs answered; REFERENCEs accepted {}, refused {}; {} target changes, {} reacted to\n", "",
               s.states_answered, s.references_accepted, s.references_refused, st.target_changes, st.changes_reacted);
    nlohmann::json j = UdpExperimentLine("commanded", cfg.name, c->name(), duration, s);
    j["commander_summary"] = ctx.commander_summary;
    AppendJsonLine(out, j);
  }
  fmt::print("PIDF/MPC mean pressure RMSE ratio {:.2f}\n", rmse[0] > 0 ? rmse[1] / rmse[0] : 0.0);
  return out;
}

}  // namespace

ProblemConfig ChamberJumpConfig() {
  ProblemConfig jump = ShippedProblemConfig("chamber-sine");
  jump.reference.kind = ReferenceKind::kJump;
  jump.reference.low = 150;
  jump.reference.high = 550;
  jump.reference.amplitude = 50;
  jump.reference.freq_hz = 1.0;
  jump.reference.mean_interval_s = 1.0;
  jump.reference.seed = 3;
  jump.name = "chamber-jump";
  return jump;
}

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
