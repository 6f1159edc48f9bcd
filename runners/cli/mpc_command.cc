// `pneuma mpc --solver NAME|winner:PATH --listen udp://127.0.0.1:PORT --problem FILE
//   [--feedback 0.2] [--duration S] [--log FILE] [--controller mpc|pidf] ...`
#include <fmt/core.h>

#include <atomic>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "problems/problem_file.h"
#include "runners/cli/commands.h"
#include "runners/mpc/mpc_controller.h"
#include "runners/mpc/pidf_controller.h"
#include "runners/mpc/udp_loop.h"
#include "solvers/registry.h"

namespace pneuma::cli {
namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop.store(true); }

struct MpcOptions {
  std::string solver = "boxddp";
  std::string listen;
  std::string problem;
  std::string controller = "mpc";
  double feedback = 0.2;
  int iterations = 10;
  double disturbance_gain = 0.0;
  double duration = 0;
  double rate = 200;
  std::string log, summary;
  std::vector<std::string> sets;
  bool sync = false;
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
  if (!o.log.empty() && std::filesystem::exists(o.log) && !o.force)
    throw std::invalid_argument(fmt::format("{} exists; pass --force to replace it", o.log));
  const ProblemConfig config = ResolveProblem(o.problem);
  std::unique_ptr<Controller> controller;
  if (o.controller == "pidf") {
    controller = std::make_unique<PidfController>(config, o.pidf);
  } else if (o.controller == "mpc") {
    auto solver = ResolveSolver(o.solver, config.name);
    for (const auto& kv : o.sets) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos) throw std::invalid_argument(fmt::format("--set expects key=value, got '{}'", kv));
      solver->Set(kv.substr(0, eq), kv.substr(eq + 1));
    }
    MpcSettings ms;
    ms.feedback = o.feedback;
    ms.iterations = o.iterations;
    ms.disturbance_gain = o.disturbance_gain;
    controller = std::make_unique<MpcController>(config, std::move(solver), ms);
  } else {
    throw std::invalid_argument(fmt::format("--controller: expected mpc or pidf, got '{}'", o.controller));
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  UdpLoopOptions lo;
  lo.listen = o.listen;
  lo.duration_s = o.duration;
  lo.rate_hz = o.rate;
  lo.log_path = o.log;
  lo.synchronous_planning = o.sync;
  lo.stop = &g_stop;
  lo.on_bound = [](int port, void*) { fmt::print(stderr, "mpc: listening on 127.0.0.1:{}\n", port); };
  const UdpLoopSummary s = RunUdpController(*controller, lo);
  const nlohmann::json j = s.ToJson();
  fmt::print(stderr, "mpc: {} states answered, {} late, {} safe replies, reply latency p50/p99/max {:.0f}/{:.0f}/{:.0f} us, "
             "policy lag p50/p99 {:.2f}/{:.2f} ms, planner failures {}\n",
             s.states_answered, s.late_replies, s.safe_replies, s.reply_us_p50, s.reply_us_p99, s.reply_us_max,
             s.lag_ms_p50, s.lag_ms_p99, s.planner_failures);
  std::cout << j.dump() << std::endl;
  if (!o.summary.empty()) std::ofstream(o.summary) << j.dump(2) << "\n";
}

}  // namespace

void AddMpcCommand(CLI::App& app) {
  auto o = std::make_shared<MpcOptions>();
  auto* cmd = app.add_subcommand("mpc", "Run a controller (MPC or the PIDF baseline) for a driver over UDP");
  cmd->add_option("--solver", o->solver, "Solver backend, or winner:PATH (a compare run's winner.json)");
  cmd->add_option("--listen", o->listen, "Address to bind, udp://127.0.0.1:PORT")->required();
  cmd->add_option("--problem", o->problem, "Shipped problem or YAML problem file")->required();
  cmd->add_option("--controller", o->controller, "mpc (default) or pidf");
  cmd->add_option("--feedback", o->feedback, "Scale of the feedback gains, 0..1 (default 0.2)");
  cmd->add_option("--iterations", o->iterations, "Solver iterations per planner update (default 10)");
  cmd->add_option("--disturbance-gain", o->disturbance_gain,
                  "Offset-free tracking: gain of the output-disturbance estimate, 0..1 (default 0: off)");
  cmd->add_option("--duration", o->duration, "Seconds from the first HELLO (default: until SIGINT/SIGTERM)");
  cmd->add_option("--rate", o->rate, "Loop rate announced in HELLO replies [Hz]");
  cmd->add_option("--log", o->log, "Per-tick JSONL log");
  cmd->add_option("--summary", o->summary, "Write the end-of-run summary JSON here");
  cmd->add_option("--set", o->sets, "Solver setting key=value (repeatable)");
  cmd->add_flag("--sync", o->sync, "Plan inline before each reply (for a lockstep driver)");
  cmd->add_flag("--force", o->force, "Replace an existing --log file");
  cmd->add_option("--kp", o->pidf.kp, "PIDF proportional gain [V/MPa]");
  cmd->add_option("--ki", o->pidf.ki, "PIDF integral gain [V/(MPa s)]");
  cmd->add_option("--kd", o->pidf.kd, "PIDF derivative gain [V s/MPa]");
  cmd->callback([o] { RunMpc(*o); });
}

}  // namespace pneuma::cli
