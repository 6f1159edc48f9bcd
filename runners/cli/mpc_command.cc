// `pneuma mpc --solver NAME|winner:PATH --listen udp://127.0.0.1:PORT --problem FILE
//   [--feedback 0.2] [--duration S] [--log FILE] [--controller mpc|pidf] [--bind HOST] ...`
// Bind rule: --listen must be a loopback address unless --bind names the
// address explicitly (hardware/udp.h ResolveBindAddress).
#include <fmt/core.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_file.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/pidf_controller.h"
#include "pneuma/runners/control/planner_faults.h"
#include "pneuma/runners/loops/udp_loop.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::cli {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

struct MpcOptions {
  std::string solver = "boxddp";
  std::string listen;
  std::string bind;  // empty: loopback only
  std::string inject_planner_faults;  // test-only: KIND@START+LENGTH,...
  std::string problem;
  std::string controller = "mpc";
  double feedback = 0.2;
  int iterations = 10;
  double tolerance = MpcSettings{}.tolerance;
  double disturbance_gain = 0.0;
  double duration = 0;
  double rate = 200;
  int rt_priority = 20;  // SCHED_FIFO of the reply thread; 0: none
  std::string log, summary;
  std::vector<std::string> sets;
  bool sync = false;
  bool plan_ahead = true;
  bool force = false;
  PidfGains pidf;
};

// "winner:PATH" takes the problem's winner (and its settings) from a compare run.
std::unique_ptr<Solver> ResolveSolver(const std::string& spec, const std::string& problem_name) {
  const std::string prefix = "winner:";
  if (spec.rfind(prefix, 0) != 0) return MakeSolver(spec);
  const std::string path = spec.substr(prefix.size());
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(fmt::format("{}: cannot read the winner file", path));
  nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object() || !j.contains("winners") || !j["winners"].is_object())
    throw std::invalid_argument(fmt::format("{}: expected {{rule, winners: {{problem: {{solver, settings}}}}}}", path));
  if (!j["winners"].contains(problem_name)) {
    std::string have;
    for (const auto& [k, v] : j["winners"].items()) have += (have.empty() ? "" : ", ") + k;
    throw std::invalid_argument(fmt::format("{}: no winner for problem '{}' (winners for: {})", path, problem_name, have));
  }
  const auto& w = j["winners"][problem_name];
  auto solver = MakeSolver(w.value("solver", ""));
  if (w.contains("settings") && w["settings"].is_object())
    for (const auto& [k, v] : w["settings"].items())
      if (k != "max_iterations") solver->Set(k, v.is_string() ? v.get<std::string>() : v.dump());
  return solver;
}

void RunMpc(const MpcOptions& o) {
  GuardOutputFiles({o.log, o.summary}, o.force);
  const PeerAddress listen = ResolveBindAddress(o.listen, o.bind);
  std::vector<PlannerFaultWindow> planner_faults = ParsePlannerFaults(o.inject_planner_faults);
  if (!planner_faults.empty() && o.controller != "mpc")
    throw std::invalid_argument("--inject-planner-faults needs --controller mpc (the PIDF has no planner)");
  const ProblemConfig config = ResolveProblem(o.problem);
  std::unique_ptr<Controller> controller;
  if (o.controller == "pidf") {
    controller = std::make_unique<PidfController>(config, o.pidf);
  } else if (o.controller == "mpc") {
    auto solver = ResolveSolver(o.solver, config.name);
    for (const auto& kv : o.sets) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos) throw std::invalid_argument(fmt::format("--set expects key=value, got '{}'", kv));
      const std::string key = kv.substr(0, eq);
      // The controller sets these per update; a --set would be overridden.
      if (key == "max_iterations" || key == "tolerance")
        throw std::invalid_argument(fmt::format("--set {}: the planner's {} is --{}", key, key,
                                                key == "tolerance" ? "tolerance" : "iterations"));
      solver->Set(key, kv.substr(eq + 1));
    }
    MpcSettings ms;
    ms.feedback = o.feedback;
    ms.iterations = o.iterations;
    ms.tolerance = o.tolerance;
    ms.disturbance_gain = o.disturbance_gain;
    ms.plan_ahead = o.plan_ahead;
    controller = std::make_unique<MpcController>(config, std::move(solver), ms);
  } else {
    throw std::invalid_argument(fmt::format("--controller: expected mpc or pidf, got '{}'", o.controller));
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  UdpLoopOptions lo;
  lo.listen = FormatUdpUrl(listen);
  lo.duration_s = o.duration;
  lo.rate_hz = o.rate;
  lo.log_path = o.log;
  lo.force = o.force;
  lo.synchronous_planning = o.sync;
  lo.stop = &g_stop;
  lo.rt_priority = o.rt_priority;
  std::string host = FormatUdpUrl(PeerAddress{listen.ip, 0});
  host = host.substr(0, host.rfind(':'));
  lo.on_bound = [](int port, void* h) {
    fmt::print(stderr, "mpc: listening on {}:{}\n", *static_cast<const std::string*>(h), port);
  };
  lo.on_bound_ctx = &host;
  // Test-only planner faults, played beside the loop from its start.
  std::atomic<bool> loop_done{false};
  std::thread injector;
  const auto started = std::chrono::steady_clock::now().time_since_epoch();
  if (!planner_faults.empty())
    injector = std::thread([&] {
      PlayPlannerFaults(static_cast<MpcController&>(*controller), planner_faults, loop_done);
    });
  UdpLoopSummary s;
  try {
    s = RunUdpController(*controller, lo);
  } catch (...) {
    loop_done = true;
    if (injector.joinable()) injector.join();
    throw;
  }
  loop_done = true;
  if (injector.joinable()) injector.join();
  nlohmann::json j = s.ToJson();
  j["started_mono_ns"] = std::chrono::duration_cast<std::chrono::nanoseconds>(started).count();
  if (!planner_faults.empty()) j["planner_faults_injected"] = PlannerFaultsJson(planner_faults);
  fmt::print(stderr, "mpc: {} states answered, {} late, {} safe replies, reply latency p50/p99/max {:.0f}/{:.0f}/{:.0f} us, "
             "policy lag (state to policy ready) p50/p99 {:.2f}/{:.2f} ms, planner failures {}, reply thread {}\n"
             "mpc: {} hellos, {} dropped {}, FAULTs sent {} (suppressed {}), received {}\n",
             s.states_answered, s.late_replies, s.safe_replies, s.reply_us_p50, s.reply_us_p99, s.reply_us_max,
             s.lag_ms_p50, s.lag_ms_p99, s.planner_failures, s.reply_scheduling, s.hellos, s.dropped, s.drops.dump(), s.faults_sent,
             s.faults_suppressed, s.faults_received);
  std::cout << j.dump() << std::endl;
  if (!o.summary.empty()) WriteFileAtomic(o.summary, j.dump(2) + "\n", o.force);
}

}  // namespace

void AddMpcCommand(CLI::App& app) {
  auto o = std::make_shared<MpcOptions>();
  auto* cmd = app.add_subcommand("mpc", "Run a controller (MPC or the PIDF baseline) for a driver over UDP");
  cmd->add_option("--solver", o->solver, "Solver backend, or winner:PATH (a compare run's winner.json)");
  cmd->add_option("--listen", o->listen,
                  "Address to bind, udp://127.0.0.1:PORT (loopback unless --bind names another address)")
      ->required();
  cmd->add_option("--bind", o->bind,
                  "Bind this IPv4 address instead of loopback (e.g. 0.0.0.0); then --listen may be udp://:PORT");
  cmd->add_option("--inject-planner-faults", o->inject_planner_faults,
                  "TEST ONLY: make the planner throw or return NaN in windows KIND@START+LENGTH[,...] "
                  "(KIND throw|nan, seconds after start), e.g. throw@10+0.3,nan@20+1");
  cmd->add_option("--problem", o->problem, "Shipped problem or YAML problem file")->required();
  cmd->add_option("--controller", o->controller, "mpc (default) or pidf");
  cmd->add_option("--feedback", o->feedback, "Scale of the feedback gains, 0..1 (default 0.2)");
  cmd->add_option("--iterations", o->iterations, "Solver iterations per planner update (default 10)");
  cmd->add_option("--tolerance", o->tolerance, "Relative cost tolerance of a planner update (default 1e-6)");
  cmd->add_option("--disturbance-gain", o->disturbance_gain,
                  "Offset-free tracking: gain of the output-disturbance estimate, 0..1 (default 0: off)");
  cmd->add_option("--duration", o->duration, "Seconds from the first HELLO (default: until SIGINT/SIGTERM)");
  cmd->add_option("--rate", o->rate, "Loop rate announced in HELLO replies [Hz]");
  cmd->add_option("--rt-priority", o->rt_priority,
                  "SCHED_FIFO priority of the reply thread, 1..99 (default 20; 0: normal scheduling). "
                  "Without CAP_SYS_NICE a warning, and the normal policy")
      ->check(CLI::Range(0, 99));
  cmd->add_option("--log", o->log, "Per-tick JSONL log");
  cmd->add_option("--summary", o->summary, "Write the end-of-run summary JSON here");
  cmd->add_option("--set", o->sets, "Solver setting key=value (repeatable)");
  cmd->add_flag("--sync", o->sync, "Plan inline before each reply (for a lockstep driver)");
  cmd->add_flag("--plan-ahead,!--no-plan-ahead", o->plan_ahead,
                "Delay compensation (default on): the asynchronous planner plans for the next STATE, from the state "
                "the command just sent leads to; --no-plan-ahead plans from the sample itself");
  cmd->add_flag("--force", o->force, "Replace existing --log and --summary files");
  cmd->add_option("--kp", o->pidf.kp, "PIDF proportional gain [V/MPa]");
  cmd->add_option("--ki", o->pidf.ki, "PIDF integral gain [V/(MPa s)]");
  cmd->add_option("--kd", o->pidf.kd, "PIDF derivative gain [V s/MPa]");
  cmd->callback([o] { RunMpc(*o); });
}

}  // namespace pneuma::cli
