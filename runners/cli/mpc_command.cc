// `pneuma mpc --solver NAME|winner:PATH --listen udp://127.0.0.1:PORT --problem FILE
//   [--feedback 0.2] [--duration S] [--log FILE] [--controller mpc|pidf] [--bind HOST]
//   [--reference udp://127.0.0.1:PORT] ...`
// Bind rule: --listen must be a loopback address unless --bind names the
// address explicitly (hardware/udp.h ResolveBindAddress); --reference, the
// commander's endpoint (docs/reference-channel.md), follows the same rule.
#include <fmt/core.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include "pneuma/common/cli_numbers.h"
#include "pneuma/common/signals.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/common/tracking_error.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_file.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/adapt/adapt_session.h"
#include "pneuma/runners/control/deploy_config.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/pidf_controller.h"
#include "pneuma/runners/control/planner_faults.h"
#include "pneuma/runners/loops/udp_loop.h"
#include "pneuma/solvers/registry.h"

namespace pneuma::cli {
namespace {

struct MpcOptions {
  std::string solver = "boxddp";
  std::string listen;
  std::string reference;  // empty: the problem file's references only
  std::string bind;  // empty: loopback only
  std::string key_file;  // empty: no authentication
  std::string inject_planner_faults;  // test-only: KIND@START+LENGTH,...
  std::string problem;
  std::string controller = "mpc";
  double feedback = 0.2;
  int iterations = 10;
  double tolerance = MpcSettings{}.tolerance;
  double disturbance_gain = 0.0;
  double duration = 0;
  double rate = 0;  // 0: the problem's 1 / dt (mpc) or 200 Hz (pidf)
  int rt_priority = 20;  // SCHED_FIFO of the reply thread; 0: none
  std::string log, summary;
  std::vector<std::string> sets;
  bool sync = false;
  bool plan_ahead = true;
  bool force = false;
  bool print_config = false;
  bool iterations_given = false, tolerance_given = false;
  PidfGains pidf;
  bool adapt = false;  // docs/adaptation.md
  AdaptOptions adapt_options;
};

// What the controller runs: --problem and --solver, or a study's winner file
// (runners/control/deploy_config.h) with --problem optional.
struct Plan {
  ProblemConfig problem;
  std::unique_ptr<Solver> solver;
  MpcSettings ms;
  nlohmann::json source = {{"from", "flags"}};
};

Plan ResolvePlan(const MpcOptions& o) {
  const std::string prefix = "winner:";
  Plan p;
  if (o.solver.rfind(prefix, 0) == 0 && o.controller == "mpc") {
    std::optional<ProblemConfig> given;
    if (!o.problem.empty()) given = ResolveProblem(o.problem);
    const DeployConfig d = ResolveWinnerFile(o.solver.substr(prefix.size()), given, 1.0 / o.rate);
    p.problem = d.problem;
    p.solver = MakeSolver(d.solver);
    for (const auto& [k, v] : d.settings) p.solver->Set(k, v);
    p.ms.iterations = d.iterations;
    p.ms.tolerance = d.tolerance;
    p.source = d.source;
  } else {
    if (o.problem.empty()) throw std::invalid_argument("--problem is required (unless --solver winner:FILE)");
    p.problem = ResolveProblem(o.problem);
    if (o.controller == "mpc") p.solver = MakeSolver(o.solver);
  }
  if (o.iterations_given || !p.source.contains("winner_file")) p.ms.iterations = o.iterations;
  if (o.tolerance_given || !p.source.contains("winner_file")) p.ms.tolerance = o.tolerance;
  p.ms.feedback = o.feedback;
  p.ms.disturbance_gain = o.disturbance_gain;
  p.ms.plan_ahead = o.plan_ahead;
  return p;
}

// One tick (docs/link-security.md): the MPC plans at the problem's dt, so
// it runs only at the rate 1 / dt; a rig at another rate is refused at its
// HELLO. The PIDF has no planning step and takes any rate.
void SetTick(const MpcOptions& o, const ProblemConfig& config, UdpLoopOptions& lo) {
  if (o.controller != "mpc") {
    lo.rate_hz = o.rate > 0 ? o.rate : 200.0;
    return;
  }
  const double rate = 1.0 / config.dt;
  if (o.rate > 0 && std::abs(o.rate * config.dt - 1.0) > 1e-9)
    throw std::invalid_argument(fmt::format(
        "--rate {} Hz but problem '{}' has horizon.dt {} s ({} Hz): the MPC ticks at its dt; set horizon.dt: {} "
        "in the problem file or drop --rate",
        o.rate, o.problem, config.dt, rate, 1.0 / o.rate));
  lo.rate_hz = rate;
  lo.tick_s = config.dt;
}


// The tracking error in one line: the mean and worst RMSE over actuators
// (kPa) or joints (rad), after the settle time.
void PrintTracking(const UdpLoopSummary& s) {
  const bool joint = !s.angle_rmse_rad.empty();
  const std::vector<double>& rmse = joint ? s.angle_rmse_rad : s.rmse_kPa;
  if (rmse.empty()) return;
  const MeanAndWorst m = OverChannels(rmse);
  fmt::print(stderr, "mpc: tracking RMSE {:.4g} {} (mean over {} {}; worst {:.4g})\n", m.mean,
             joint ? "rad" : "kPa", rmse.size(), joint ? "joints" : "actuators", m.worst);
}

void RunMpc(const MpcOptions& o) {
  Plan plan = ResolvePlan(o);
  const ProblemConfig& config = plan.problem;
  nlohmann::json what = {{"controller", o.controller}, {"problem", config.name}};
  if (plan.solver) {
    for (const auto& kv : o.sets) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos) throw std::invalid_argument(fmt::format("--set expects key=value, got '{}'", kv));
      const std::string key = kv.substr(0, eq);
      // The controller sets these per update; a --set would be overridden.
      if (key == "max_iterations" || key == "tolerance")
        throw std::invalid_argument(fmt::format("--set {}: the planner's {} is --{}", key, key,
                                                key == "tolerance" ? "tolerance" : "iterations"));
      plan.solver->Set(key, kv.substr(eq + 1));
    }
    what = DeployConfigJson(config, plan.solver->name(), TypedSettings(plan.solver->DescribeSettings()), plan.ms,
                            plan.source);
    what["controller"] = o.controller;
  }
  if (o.print_config) {
    std::cout << what.dump(2) << std::endl;
    return;
  }
  if (o.listen.empty()) throw std::invalid_argument("--listen is required");
  if (!o.adapt && !o.adapt_options.log.empty()) throw std::invalid_argument("--adapt-log needs --adapt");
  if (o.adapt && o.controller != "mpc")
    throw std::invalid_argument("--adapt needs --controller mpc (it refits the planning model)");
  // A refit holds the process-wide Ipopt lock for up to ~0.1 s: an Ipopt
  // planner would wait behind it and miss its ticks.
  if (o.adapt && plan.solver && plan.solver->name().rfind("ipopt", 0) == 0)
    throw std::invalid_argument(fmt::format(
        "--adapt with solver '{}': a refit holds the Ipopt lock the planner needs; plan with boxddp, ilqg or alddp",
        plan.solver->name()));
  GuardOutputFiles({o.log, o.summary, o.adapt_options.log}, o.force);
  const PeerAddress listen = ResolveBindAddress(o.listen, o.bind);
  PeerAddress reference{};
  if (!o.reference.empty()) reference = ResolveBindAddress(o.reference, o.bind, "--reference", "--bind");
  std::vector<PlannerFaultWindow> planner_faults = ParsePlannerFaults(o.inject_planner_faults);
  if (!planner_faults.empty() && o.controller != "mpc")
    throw std::invalid_argument("--inject-planner-faults needs --controller mpc (the PIDF has no planner)");
  std::unique_ptr<Controller> controller;
  if (o.controller == "pidf") {
    controller = std::make_unique<PidfController>(config, o.pidf);
  } else if (o.controller == "mpc") {
    controller = std::make_unique<MpcController>(config, std::move(plan.solver), plan.ms);
  } else {
    throw std::invalid_argument(fmt::format("--controller: expected mpc or pidf, got '{}'", o.controller));
  }
  std::unique_ptr<AdaptSession> adapt;
  if (o.adapt) {
    AdaptOptions ao = o.adapt_options;
    ao.force = o.force;
    adapt = std::make_unique<AdaptSession>(static_cast<MpcController&>(*controller), config, ao);
  }
  if (!o.reference.empty()) {
    if (const std::string why = controller->StreamRefusal(); !why.empty())
      throw std::invalid_argument("--reference: " + why);
  }
  const StopSignals signals;
  UdpLoopOptions lo;
  lo.listen = FormatUdpUrl(listen);
  lo.duration_s = o.duration;
  lo.key_file = o.key_file;
  SetTick(o, config, lo);
  if (const std::string w = UnauthenticatedBindWarning("mpc", listen, !o.key_file.empty()); !w.empty())
    fmt::print(stderr, "{}\n", w);
  if (!o.reference.empty()) {
    lo.reference = FormatUdpUrl(reference);
    lo.joint = TorqueMapping{config.joint.area, config.joint.r_p};
    if (const std::string w = UnauthenticatedBindWarning("mpc --reference", reference, !o.key_file.empty());
        !w.empty())
      fmt::print(stderr, "{}\n", w);
  }
  lo.log_path = o.log;
  lo.force = o.force;
  lo.synchronous_planning = o.sync;
  lo.stop = StopSignals::flag();
  lo.rt_priority = o.rt_priority;
  std::string host = FormatUdpUrl(PeerAddress{listen.ip, 0});
  host = host.substr(0, host.rfind(':'));
  lo.on_bound = [](int port, void* h) {
    fmt::print(stderr, "mpc: listening on {}:{}\n", *static_cast<const std::string*>(h), port);
  };
  lo.on_bound_ctx = &host;
  lo.on_reference_bound = [](int port, void* h) {
    fmt::print(stderr, "mpc: reference channel on {}:{}\n", *static_cast<const std::string*>(h), port);
  };
  // Test-only planner faults, played beside the loop from its start.
  std::atomic<bool> loop_done{false};
  std::thread injector;
  const auto started = std::chrono::steady_clock::now().time_since_epoch();
  if (!planner_faults.empty())
    injector = std::thread([&] {
      PlayPlannerFaults(static_cast<MpcController&>(*controller), planner_faults, loop_done);
    });
  UdpLoopSummary s;
  if (adapt) adapt->Start();
  try {
    s = RunUdpController(*controller, lo);
  } catch (...) {
    loop_done = true;
    if (injector.joinable()) injector.join();
    throw;
  }
  loop_done = true;
  if (injector.joinable()) injector.join();
  if (adapt) adapt->Stop();
  nlohmann::json j = s.ToJson();
  if (adapt) j["adaptation"] = adapt->SummaryJson();
  j["config"] = what;
  j["started_mono_ns"] = std::chrono::duration_cast<std::chrono::nanoseconds>(started).count();
  if (!planner_faults.empty()) j["planner_faults_injected"] = PlannerFaultsJson(planner_faults);
  fmt::print(stderr, "mpc: {} states answered, {} late, {} safe replies, reply latency p50/p99/max {:.0f}/{:.0f}/{:.0f} us, "
             "policy lag (state to policy ready) p50/p99 {:.2f}/{:.2f} ms, planner failures {}, reply thread {}\n"
             "mpc: {} hellos, {} dropped {}, FAULTs sent {} (suppressed {}), received {}\n",
             s.states_answered, s.late_replies, s.safe_replies, s.reply_us_p50, s.reply_us_p99, s.reply_us_max,
             s.lag_ms_p50, s.lag_ms_p99, s.planner_failures, s.reply_scheduling, s.hellos, s.dropped, s.drops.dump(), s.faults_sent,
             s.faults_suppressed, s.faults_received);
  PrintTracking(s);
  if (adapt) {
    fmt::print(stderr, "mpc: {}\n", adapt->SummaryLine());
    adapt->CommitLog();
  }
  if (!o.log.empty())
    fmt::print(stderr, "mpc: log {}: {} rows{}\n", o.log, s.log_rows,
               s.log_rows_dropped ? fmt::format(", {} LOST (the writer fell 10 s behind)", s.log_rows_dropped) : "");
  if (s.reference_enabled)
    fmt::print(stderr, "mpc: references accepted {}, refused {} (busy {}), repeated {}, dropped {}, commanders {}\n",
               s.references_accepted, s.references_refused, s.references_busy, s.references_repeated,
               s.references_dropped, s.commanders);
  std::cout << j.dump() << std::endl;
  if (!o.summary.empty()) WriteFileAtomic(o.summary, j.dump(2) + "\n", o.force);
}

}  // namespace

void AddMpcCommand(CLI::App& app) {
  auto o = std::make_shared<MpcOptions>();
  auto* cmd = app.add_subcommand("mpc", "Run a controller (MPC or the PIDF baseline) for a driver over UDP");
  cmd->add_option("--solver", o->solver,
                  "Solver backend (default boxddp), or winner:FILE (a compare/sweep winner file: its solver, "
                  "settings and problem overrides)");
  cmd->add_option("--listen", o->listen,
                  "Address to bind, udp://127.0.0.1:PORT (loopback unless --bind names another address); "
                  "required unless --print-config");
  cmd->add_option("--reference", o->reference,
                  "Reference channel: bind udp://127.0.0.1:PORT for a commander streaming targets (same bind rule "
                  "and --key-file as --listen; pressure-tracking problems only; docs/reference-channel.md)");
  cmd->add_flag("--print-config", o->print_config,
                "Print exactly what would run (solver, settings, planner, N, dt, weights, model, source) and exit");
  cmd->add_option("--bind", o->bind,
                  "Bind this IPv4 address instead of loopback (e.g. 0.0.0.0); then --listen may be udp://:PORT");
  cmd->add_option("--key-file", o->key_file,
                  "Authenticate the link: a file (mode 600) of 32+ secret bytes or 64+ hex digits; the driver "
                  "needs the same file (docs/link-security.md)");
  cmd->add_option("--inject-planner-faults", o->inject_planner_faults,
                  "TEST ONLY: make the planner throw or return NaN in windows KIND@START+LENGTH[,...] "
                  "(KIND throw|nan, seconds after start), e.g. throw@10+0.3,nan@20+1");
  cmd->add_option("--problem", o->problem,
                  "Shipped problem or YAML problem file (optional with --solver winner:FILE: the winner's own)");
  cmd->add_option("--controller", o->controller, "mpc (default) or pidf");
  cmd->add_option("--feedback", o->feedback, "Scale of the feedback gains, 0..1 (default 0.2)");
  auto* iterations = cmd->add_option("--iterations", o->iterations,
                                     "Solver iterations per planner update (default 10, or the winner's)");
  auto* tolerance = cmd->add_option("--tolerance", o->tolerance,
                                    "Relative cost tolerance of a planner update (default 1e-4, or the winner's)");
  cmd->add_option("--disturbance-gain", o->disturbance_gain,
                  "Offset-free tracking: gain of the output-disturbance estimate, 0..1 (default 0: off)");
  cmd->add_option("--duration", o->duration, "Seconds from the first HELLO (default: until SIGINT/SIGTERM)")
      ->check(cli::NonNegativeSeconds());
  cmd->add_option("--rate", o->rate,
                  "Loop rate announced in HELLO replies [Hz]; the MPC's is 1 / horizon.dt of its problem (a different "
                  "value is refused), the PIDF's defaults to 200")
      ->check(cli::PositiveHz());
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
  cmd->add_flag("--force", o->force, "Replace existing --log, --summary and --adapt-log files");
  cmd->add_flag("--adapt", o->adapt,
                "Online model adaptation (off by default; docs/adaptation.md): refit each actuator's parametric "
                "constants from the run's own samples and swap them into the planner, behind safety rails");
  cmd->add_option("--adapt-every", o->adapt_options.every_s, "With --adapt: refit period of each actuator [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--adapt-window", o->adapt_options.window_s, "With --adapt: samples kept per actuator [s]")
      ->check(cli::PositiveSeconds())
      ->capture_default_str();
  cmd->add_option("--adapt-log", o->adapt_options.log,
                  "With --adapt: CSV of every candidate (time, actuator, constants, held-out error before/after, "
                  "accepted or why not), streamed to FILE.partial while the run goes on and moved to FILE at its end");
  cmd->add_option("--kp", o->pidf.kp, "PIDF proportional gain [V/MPa]");
  cmd->add_option("--ki", o->pidf.ki, "PIDF integral gain [V/(MPa s)]");
  cmd->add_option("--kd", o->pidf.kd, "PIDF derivative gain [V s/MPa]");
  cmd->callback([o, iterations, tolerance] {
    o->iterations_given = iterations->count() > 0;
    o->tolerance_given = tolerance->count() > 0;
    RunMpc(*o);
  });
}

}  // namespace pneuma::cli
