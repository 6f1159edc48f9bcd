// Figure 7: real-time headroom. `pneuma mpc` (hand-40, boxddp) and `pneuma rig`
// (40 muscles on 20 joints, real-time pacing) as two processes over UDP on
// loopback, at 200 Hz and faster; both summaries are read back.
#include <fmt/format.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <stdexcept>
#include <thread>

#include "pneuma/runners/bench/bench_suite.h"

extern char** environ;

namespace pneuma::bench {
namespace {

int FreeUdpPort() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    if (fd >= 0) close(fd);
    throw std::runtime_error("bench realtime: no free UDP port on 127.0.0.1");
  }
  close(fd);
  return ntohs(a.sin_port);
}

// Starts args with stdout and stderr into `log` (the table stays readable).
pid_t Spawn(const std::vector<std::string>& args, const std::filesystem::path& log) {
  std::vector<char*> argv;
  for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("bench realtime: cannot start " + args[0]);
  return pid;
}

int Wait(pid_t pid, double timeout_s) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  kill(pid, SIGKILL);
  waitpid(pid, &status, 0);
  return -1;
}

nlohmann::json ReadJson(const std::filesystem::path& p) {
  std::ifstream f(p);
  if (!f) return nullptr;
  try {
    return nlohmann::json::parse(f);
  } catch (const std::exception&) {
    return nullptr;
  }
}

nlohmann::json RunAt(double rate, const BenchOptions& o, const std::filesystem::path& dir) {
  const int port = FreeUdpPort();
  const auto mpc_summary = dir / fmt::format("mpc_{:.0f}.json", rate);
  const auto rig_summary = dir / fmt::format("rig_{:.0f}.json", rate);
  const std::string addr = fmt::format("udp://127.0.0.1:{}", port);
  const double d = o.realtime_seconds;
  // One tick: the MPC plans at its problem's dt, so each rate gets hand-40
  // with horizon.dt = 1 / rate (same N: the same work per plan).
  const auto problem = dir / fmt::format("hand40_{:.0f}.yaml", rate);
  std::ofstream(problem) << fmt::format("problem: hand-40\nhorizon: {{dt: {}}}\n", 1.0 / rate);
  const pid_t mpc = Spawn({o.pneuma_exe, "mpc", "--listen", addr, "--problem", problem.string(), "--solver", "boxddp",
                           "--duration", fmt::format("{}", d + 1.0), "--summary",
                           mpc_summary.string()},
                         dir / fmt::format("mpc_{:.0f}.log", rate));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the controller sets up its solver and binds
  const pid_t rig = Spawn({o.pneuma_exe, "rig", "--controller", addr, "--n-act", "40", "--rate", fmt::format("{}", rate),
                           "--duration", fmt::format("{}", d), "--summary", rig_summary.string(), "--quiet"},
                         dir / fmt::format("rig_{:.0f}.log", rate));
  const int rig_rc = Wait(rig, d + 30);
  const int mpc_rc = Wait(mpc, 15);
  const nlohmann::json m = ReadJson(mpc_summary), r = ReadJson(rig_summary);
  nlohmann::json j = {{"rate_hz", rate}, {"seconds", d}, {"rig_exit", rig_rc}, {"mpc_exit", mpc_rc}};
  if (m.is_object() && r.is_object()) {
    // A deadline miss is a rig tick that closed without a valid COMMAND for its
    // STATE (the late COMMAND that usually follows is not counted again).
    j["ticks"] = r.value("ticks", 0);
    j["deadline_misses"] = r.value("missed_ticks", 0);
    j["rig_missed_ticks"] = r.value("missed_ticks", 0);
    j["rig_late_commands"] = r.value("late_commands", 0);
    j["mpc_late_replies"] = m.value("late_replies", 0);
    j["reply_us"] = {{"p50", m.value("reply_us_p50", 0.0)}, {"p99", m.value("reply_us_p99", 0.0)},
                     {"max", m.value("reply_us_max", 0.0)}};
    // Lag: state received -> policy published; age: -> the first reply using it
    // (at least one tick later: a policy is first used by the next STATE).
    j["policy_lag_ms"] = {{"p50", m.value("policy_lag_ms_p50", 0.0)}, {"p99", m.value("policy_lag_ms_p99", 0.0)}};
    j["policy_first_use_age_ms"] = {{"p50", m.value("policy_first_use_age_ms_p50", 0.0)},
                                    {"p99", m.value("policy_first_use_age_ms_p99", 0.0)}};
    j["reply_scheduling"] = m.value("reply_scheduling", "");
    j["plans"] = m.value("plans", 0);
    j["planner_overruns"] = m.value("planner_overruns", 0);
    j["rig_plant_us"] = r.value("plant_us", nlohmann::json());
    j["rig_jitter_us"] = r.value("jitter_us", nlohmann::json());
  } else {
    j["error"] = "a process wrote no summary (see its exit code)";
  }
  if (o.progress)
    *o.progress << fmt::format("  realtime {:.0f} Hz: {}\n", rate, j.value("deadline_misses", -1.0) >= 0
                                   ? fmt::format("misses {}, reply p99 {} us, lag p99 {} ms",
                                                 j["deadline_misses"].dump(), j["reply_us"]["p99"].dump(),
                                                 j["policy_lag_ms"]["p99"].dump())
                                   : std::string("failed"));
  return j;
}

}  // namespace

nlohmann::json BenchRealtime(const BenchOptions& o) {
  if (o.pneuma_exe.empty()) throw std::invalid_argument("bench realtime: needs the pneuma executable");
  const auto dir = std::filesystem::temp_directory_path() / fmt::format("pneuma-bench-{}", getpid());
  std::filesystem::create_directories(dir);
  nlohmann::json rows = nlohmann::json::array();
  for (double rate : o.realtime_rates_hz) rows.push_back(RunAt(rate, o, dir));
  std::filesystem::remove_all(dir);
  double highest = 0;
  for (const auto& r : rows)
    if (r.value("deadline_misses", 1.0) == 0.0) highest = std::max(highest, r["rate_hz"].get<double>());
  return {{"setup", "pneuma rig --n-act 40 (hand, real time) + pneuma mpc --problem hand-40 --solver boxddp, UDP loopback"},
          {"rows", rows},
          {"highest_rate_without_misses_hz", highest}};
}

}  // namespace pneuma::bench
