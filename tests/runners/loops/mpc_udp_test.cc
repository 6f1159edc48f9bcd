// `pneuma rig` and `pneuma mpc` as two processes over loopback UDP, exactly
// as on hardware: every STATE answered in time, the tracking metric sane,
// and a controller that disappears makes the rig vent.
#include <gtest/gtest.h>
#include <signal.h>
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tests/support/processes.h"
#include "tests/timing_scale.h"

namespace {

using pneuma_test::kPneuma;
using pneuma_test::Spawn;
using pneuma_test::Wait;

nlohmann::json ReadJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in, nullptr, false);
}

std::string TempDir() { return pneuma_test::MakeTempDir("pneuma_udp"); }

// Waits until `pneuma mpc` reports its socket bound ("mpc: listening"), at
// most 60 s: a fixed sleep is too short when the controller starts slowly
// (sanitizer builds, a loaded CI box), and a rig started before it counts the
// unanswered HELLOs as missed ticks. On timeout the controller is killed.
bool Listening(pid_t mpc, const std::string& err_path) {
  for (int i = 0; i < 6000; ++i) {
    std::ifstream in(err_path);
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find("mpc: listening") != std::string::npos) return true;
    if (waitpid(mpc, nullptr, WNOHANG) == mpc) return false;  // exited before binding
    usleep(10000);
  }
  kill(mpc, SIGKILL);
  waitpid(mpc, nullptr, 0);
  return false;
}

using pneuma_test::Port;

// `pneuma mpc --listen URL MPC_ARGS --summary dir/mpc.json` runs open-ended;
// `pneuma rig --controller URL RIG_ARGS --summary dir/rig.json` runs to its
// end, then the controller is stopped by SIGTERM (a clean shutdown). With
// both given the same duration, a late tick under load stamped a STATE past
// the end in plant time, the controller stopped on it and the rig's last
// STATE went unanswered (999 of 1000). Both must exit 0; returns the
// summaries (rig, mpc), null when a process did not run.
std::pair<nlohmann::json, nlohmann::json> RunControllerAndRig(const std::string& dir, const std::string& url,
                                                              std::vector<std::string> mpc_args,
                                                              std::vector<std::string> rig_args) {
  std::vector<std::string> mpc_cmd = {kPneuma, "mpc", "--listen", url, "--summary", dir + "/mpc.json"};
  mpc_cmd.insert(mpc_cmd.end(), mpc_args.begin(), mpc_args.end());
  const pid_t mpc = Spawn(mpc_cmd, dir + "/mpc.err");
  if (!Listening(mpc, dir + "/mpc.err")) {
    ADD_FAILURE() << "pneuma mpc did not bind its socket";
    return {};
  }
  std::vector<std::string> rig_cmd = {kPneuma, "rig", "--controller", url, "--summary", dir + "/rig.json"};
  rig_cmd.insert(rig_cmd.end(), rig_args.begin(), rig_args.end());
  const pid_t rig = Spawn(rig_cmd, dir + "/rig.err");
  EXPECT_EQ(Wait(rig), 0);
  kill(mpc, SIGTERM);
  EXPECT_EQ(Wait(mpc), 0);
  return {ReadJson(dir + "/rig.json"), ReadJson(dir + "/mpc.json")};
}

TEST(MpcUdp, TwoProcessesRealTime200HzEveryStateAnsweredInTime) {
  const std::string dir = TempDir();
  const std::string url = "udp://127.0.0.1:" + std::to_string(Port(0));
  const auto [r, m] = RunControllerAndRig(dir, url, {"--problem", "chamber-sine"},
                                          {"--n-act", "1", "--mode", "chamber", "--rate", "200", "--duration", "5"});
  ASSERT_TRUE(r.is_object() && m.is_object());
  std::printf("rig: %s\nmpc: %s\n", r.dump().c_str(), m.dump().c_str());
  const uint64_t ticks = r["ticks"];
  EXPECT_GE(ticks, 990u);  // 5 s at 200 Hz
  // The controller answered every STATE. Timing bounds are loose (CI runs
  // other tests beside this one on 2 cores, and the OS may not schedule
  // either process in time): at most 1 % of replies later than a tick, on
  // the controller's and on the driver's side, and no watchdog trip. The
  // strict latency figures are the benchmark's.
  EXPECT_GE(m["states_answered"].get<uint64_t>(), ticks);
  EXPECT_LE(m["late_replies"].get<uint64_t>(), ticks / 100);
  EXPECT_GE(r["commands_in_time"].get<uint64_t>(), ticks * 99 / 100);
  EXPECT_LE(r["missed_ticks"].get<uint64_t>(), ticks / 100);
  EXPECT_EQ(r["watchdog_trips"].get<uint64_t>(), 0u);
  // A policy is ready before its first use, which waits for the next STATE.
  EXPECT_GT(m["policy_lag_ms_p50"].get<double>(), 0.0);
  EXPECT_LE(m["policy_lag_ms_p50"].get<double>(), m["policy_first_use_age_ms_p50"].get<double>());
  EXPECT_FALSE(m["reply_scheduling"].get<std::string>().empty());
  // Loose: the tracking works over the wire (the strict figures are benchmarks).
  EXPECT_LT(m["rmse_kPa"][0].get<double>(), 15.0);
  std::filesystem::remove_all(dir);
}

TEST(MpcUdp, JointOverTheWireTracksTheAngle) {
  // joint-1dof against the rig's two muscles on one joint: the controller
  // estimates the angle from the volume sensors (StateMap).
  const std::string dir = TempDir();
  const std::string url = "udp://127.0.0.1:" + std::to_string(Port(5));
  const std::string problem = std::string(PNEUMA_SOURCE_DIR) + "/problems/files/joint-1dof-rig.yaml";
  const auto [r, m] =
      RunControllerAndRig(dir, url, {"--problem", problem, "--iterations", "4", "--log", dir + "/mpc.jsonl"},
                          {"--n-act", "2", "--mode", "hand", "--rate", "200", "--duration", "4"});
  ASSERT_TRUE(r.is_object() && m.is_object());
  const uint64_t ticks = r["ticks"];
  std::printf("joint over UDP: %llu ticks, %llu answered, %llu late, angle RMSE %.4f rad, max %.4f rad\n",
              static_cast<unsigned long long>(ticks), static_cast<unsigned long long>(m["states_answered"].get<uint64_t>()),
              static_cast<unsigned long long>(m["late_replies"].get<uint64_t>()),
              m["angle_rmse_rad"][0].get<double>(), m["angle_max_error_rad"][0].get<double>());
  EXPECT_GE(m["states_answered"].get<uint64_t>(), ticks);
  EXPECT_LE(m["late_replies"].get<uint64_t>(), ticks / 100);
  EXPECT_FALSE(m.contains("rmse_kPa")) << "the joint tracks an angle; no pressure RMSE";
  // Tracking is a real-time figure: it holds when the planner keeps up with
  // the 5 ms tick. In the Release build it does (1.1 ms per plan; 0.004 rad
  // measured, idle or loaded); the bound is still far below an untracked
  // joint's 0.21 rad (the sine's RMS). Under ASan the 6-state DDP takes
  // ~40 ms per plan, every plan overruns, the policy is 8+ ticks stale and
  // the tracking measures the sanitizer (0.05-0.38 rad seen): not asserted.
  const double overrun_fraction =
      m["planner_overruns"].get<double>() / std::max(1.0, m["plans"].get<double>());
  std::printf("planner: %.0f plans, %.1f %% over the tick\n", m["plans"].get<double>(), 100 * overrun_fraction);
  if (overrun_fraction <= 0.05) {
    EXPECT_LT(m["angle_rmse_rad"][0].get<double>(), 0.06);
  } else {
    std::printf("the planner did not keep up: tracking bound not asserted\n");
  }
  // The log carries the angle and its reference; pressures have no reference.
  std::ifstream log(dir + "/mpc.jsonl");
  std::string line;
  ASSERT_TRUE(static_cast<bool>(std::getline(log, line)));
  const auto first = nlohmann::json::parse(line);
  EXPECT_TRUE(first.contains("th_rad") && first.contains("thdes_rad"));
  EXPECT_TRUE(first["pdes_kPa"][0].is_null());
  std::filesystem::remove_all(dir);
}

TEST(MpcUdp, RigVentsWhenTheControllerStops) {
  const std::string dir = TempDir();
  const std::string url = "udp://127.0.0.1:" + std::to_string(Port(1));
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", url, "--problem", "chamber-sine"}, dir + "/mpc.err");
  ASSERT_TRUE(Listening(mpc, dir + "/mpc.err")) << "pneuma mpc did not bind its socket";
  const pid_t rig = Spawn({kPneuma, "rig", "--controller", url, "--n-act", "1", "--mode", "chamber", "--duration", "3",
                           "--summary", dir + "/rig.json", "--log", dir + "/log"},
                          dir + "/rig.err");
  usleep(1200000);
  kill(mpc, SIGKILL);  // the controller dies mid-run
  Wait(mpc);
  EXPECT_EQ(Wait(rig), 0);
  const auto r = ReadJson(dir + "/rig.json");
  ASSERT_TRUE(r.is_object());
  EXPECT_GE(r["watchdog_trips"].get<uint64_t>(), 1u);
  EXPECT_GT(r["missed_ticks"].get<uint64_t>(), 3u);
  // Well after the kill (at ~1.2 s) and before the run's own final vent,
  // every applied command is the safe value.
  std::ifstream log(dir + "/log/actuator_00.csv");
  std::string line;
  std::getline(log, line);  // header t,u,...
  int checked = 0, safe = 0;
  while (std::getline(log, line)) {
    const double t = std::stod(line);
    if (t < 2.0 || t > 2.8) continue;
    ++checked;
    safe += std::stod(line.substr(line.find(',') + 1)) == -1.0;
  }
  EXPECT_GT(checked, 100);
  EXPECT_EQ(safe, checked);
  std::filesystem::remove_all(dir);
}

TEST(MpcUdp, SigtermSendsSafeCommandsAndExitsCleanly) {
  const std::string dir = TempDir();
  const std::string url = "udp://127.0.0.1:" + std::to_string(Port(2));
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", url, "--problem", "chamber-sine", "--summary", dir + "/mpc.json"},
                          dir + "/mpc.err");
  ASSERT_TRUE(Listening(mpc, dir + "/mpc.err")) << "pneuma mpc did not bind its socket";
  // Mid-run: the rig starts (slower in sanitizer builds, hence the scale) and runs.
  const pid_t rig = Spawn({kPneuma, "rig", "--controller", url, "--n-act", "1", "--mode", "chamber", "--duration",
                           std::to_string(2 * pneuma_test::kTimingScale)},
                          dir + "/rig.err");
  usleep(800000 * pneuma_test::kTimingScale);
  kill(mpc, SIGTERM);
  EXPECT_EQ(Wait(mpc), 0) << "SIGTERM is a clean shutdown";
  Wait(rig);
  const auto m = ReadJson(dir + "/mpc.json");
  ASSERT_TRUE(m.is_object());
  EXPECT_GT(m["states_answered"].get<uint64_t>(), 50u);
  std::filesystem::remove_all(dir);
}

}  // namespace

namespace {

TEST(MpcUdp, ControllerSurvivesJunkAndADriverRestart) {
  const std::string dir = TempDir();
  const int port = Port(3);
  const std::string url = "udp://127.0.0.1:" + std::to_string(port);
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", url, "--problem", "chamber-sine", "--summary", dir + "/mpc.json"},
                          dir + "/mpc.err");
  ASSERT_TRUE(Listening(mpc, dir + "/mpc.err")) << "pneuma mpc did not bind its socket";
  // A first driver run, with junk datagrams sprayed at the controller meanwhile.
  const pid_t rig1 = Spawn({kPneuma, "rig", "--controller", url, "--n-act", "1", "--mode", "chamber", "--duration", "1.5",
                            "--summary", dir + "/rig1.json"},
                           dir + "/rig1.err");
  const int junk = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(static_cast<uint16_t>(port));
  to.sin_addr.s_addr = htonl(0x7F000001);
  unsigned seed = 99;
  for (int i = 0; i < 300; ++i) {
    unsigned char buf[96];
    for (auto& b : buf) b = static_cast<unsigned char>(rand_r(&seed));
    if (i % 3 == 0) std::memcpy(buf, "PNM1", 4);  // plausible magic, broken rest
    sendto(junk, buf, 16 + i % 80, 0, reinterpret_cast<sockaddr*>(&to), sizeof to);
    usleep(3000);
  }
  close(junk);
  EXPECT_EQ(Wait(rig1), 0);
  // The driver restarts: a new HELLO opens a new run on the same controller.
  const pid_t rig2 = Spawn({kPneuma, "rig", "--controller", url, "--n-act", "1", "--mode", "chamber", "--duration", "1",
                            "--summary", dir + "/rig2.json"},
                           dir + "/rig2.err");
  EXPECT_EQ(Wait(rig2), 0);
  kill(mpc, SIGTERM);
  EXPECT_EQ(Wait(mpc), 0);
  const auto m = ReadJson(dir + "/mpc.json"), r1 = ReadJson(dir + "/rig1.json"), r2 = ReadJson(dir + "/rig2.json");
  ASSERT_TRUE(m.is_object() && r1.is_object() && r2.is_object());
  EXPECT_EQ(m["hellos"].get<uint64_t>(), 2u);
  EXPECT_GE(m["dropped"].get<uint64_t>(), 250u) << "junk is dropped and counted";
  for (const auto* r : {&r1, &r2}) {
    const uint64_t ticks = (*r)["ticks"];
    EXPECT_GE((*r)["commands_in_time"].get<uint64_t>(), ticks * 99 / 100);
    EXPECT_EQ((*r)["watchdog_trips"].get<uint64_t>(), 0u);
  }
  EXPECT_LE(m["late_replies"].get<uint64_t>(), m["states_answered"].get<uint64_t>() / 100);
  std::filesystem::remove_all(dir);
}

}  // namespace

namespace {

std::string ReadText(const std::string& path) {
  std::ifstream in(path);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// FAULT 6, both ends: `pneuma mpc --duration` ends, sends its last all-safe
// COMMAND and FAULT 6, and a lockstep rig (no limit of its own) ends on it.
TEST(MpcUdp, ALockstepRigEndsWhenTheControllersDurationEnds) {
  const std::string dir = TempDir();
  const std::string url = "udp://127.0.0.1:" + std::to_string(Port(4));
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", url, "--problem", "chamber-sine", "--sync", "--duration", "1",
                           "--summary", dir + "/mpc.json"},
                          dir + "/mpc.err");
  ASSERT_TRUE(Listening(mpc, dir + "/mpc.err")) << "pneuma mpc did not bind its socket";
  const pid_t rig = Spawn({kPneuma, "rig", "--controller", url, "--n-act", "1", "--mode", "chamber", "--lockstep",
                           "--summary", dir + "/rig.json"},
                          dir + "/rig.err");
  EXPECT_EQ(Wait(mpc), 0);
  EXPECT_EQ(Wait(rig), 0) << ReadText(dir + "/rig.err");
  const auto r = ReadJson(dir + "/rig.json"), m = ReadJson(dir + "/mpc.json");
  ASSERT_TRUE(r.is_object() && m.is_object());
  EXPECT_TRUE(r["shutdown_received"].get<bool>());
  EXPECT_EQ(r["controller_faults_by_code"]["6"].get<uint64_t>(), 1u);
  EXPECT_EQ(m["faults"]["sent"]["6"].get<uint64_t>(), 1u);
  EXPECT_GE(r["ticks"].get<uint64_t>(), 200u);  // 1 s of plant time at 200 Hz
  std::filesystem::remove_all(dir);
}

// Reconnect: the controller is stopped (SIGTERM: FAULT 6) and a new one is
// started on the same port; the real-time rig re-sends HELLO by itself and
// the new controller serves the rest of the run.
TEST(MpcUdp, TheRigReconnectsToAControllerRestartedOnTheSamePort) {
  const std::string dir = TempDir();
  const std::string url = "udp://127.0.0.1:" + std::to_string(Port(5));
  const pid_t mpc1 = Spawn({kPneuma, "mpc", "--listen", url, "--problem", "chamber-sine", "--controller", "pidf",
                            "--summary", dir + "/mpc1.json"},
                           dir + "/mpc1.err");
  ASSERT_TRUE(Listening(mpc1, dir + "/mpc1.err"));
  const pid_t rig = Spawn({kPneuma, "rig", "--controller", url, "--n-act", "1", "--mode", "chamber", "--duration",
                           std::to_string(4 * pneuma_test::kTimingScale), "--summary", dir + "/rig.json"},
                          dir + "/rig.err");
  usleep(1200000 * pneuma_test::kTimingScale);
  kill(mpc1, SIGTERM);
  EXPECT_EQ(Wait(mpc1), 0);
  const pid_t mpc2 = Spawn({kPneuma, "mpc", "--listen", url, "--problem", "chamber-sine", "--controller", "pidf",
                            "--summary", dir + "/mpc2.json"},
                           dir + "/mpc2.err");
  EXPECT_TRUE(Listening(mpc2, dir + "/mpc2.err"));
  EXPECT_EQ(Wait(rig), 0);
  kill(mpc2, SIGTERM);
  EXPECT_EQ(Wait(mpc2), 0);
  const auto r = ReadJson(dir + "/rig.json"), m1 = ReadJson(dir + "/mpc1.json"), m2 = ReadJson(dir + "/mpc2.json");
  ASSERT_TRUE(r.is_object() && m1.is_object() && m2.is_object());
  EXPECT_EQ(m1["faults"]["sent"]["6"].get<uint64_t>(), 1u) << "SIGTERM: FAULT 6 after the all-safe COMMAND";
  EXPECT_GE(r["reconnects"].get<uint64_t>(), 1u) << ReadText(dir + "/rig.err");
  EXPECT_GE(m2["hellos"].get<uint64_t>(), 1u);  // two when a loaded start queued a second retry
  EXPECT_GT(m2["states_answered"].get<uint64_t>(), 100u) << "the new controller served the run";
  std::filesystem::remove_all(dir);
}

// One tick (issue 12): a problem planned at dt 2.5 ms is refused for a rig
// at 200 Hz, at its HELLO, with a reason naming both and the fix.
TEST(MpcUdp, AProblemWhoseDtIsNotTheRigsTickIsRefusedAtHello) {
  const std::string dir = TempDir();
  const std::string url = "udp://127.0.0.1:" + std::to_string(Port(6));
  std::ofstream(dir + "/fast.yaml") << "problem: chamber-sine\nhorizon: {dt: 0.0025}\n";
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", url, "--problem", dir + "/fast.yaml", "--summary",
                           dir + "/mpc.json"},
                          dir + "/mpc.err");
  ASSERT_TRUE(Listening(mpc, dir + "/mpc.err"));
  const pid_t rig = Spawn({kPneuma, "rig", "--controller", url, "--n-act", "1", "--mode", "chamber", "--rate", "200",
                           "--duration", "1"},
                          dir + "/rig.err");
  EXPECT_EQ(Wait(rig), 2);
  kill(mpc, SIGTERM);
  EXPECT_EQ(Wait(mpc), 0);
  const std::string err = ReadText(dir + "/rig.err");
  EXPECT_NE(err.find("problem dt 0.0025 s but the run ticks at 200 Hz (0.005 s): set horizon.dt: 0.005 or run the "
                     "rig at 400 Hz"),
            std::string::npos)
      << err;
  const auto m = ReadJson(dir + "/mpc.json");
  ASSERT_TRUE(m.is_object());
  EXPECT_EQ(m["hellos"].get<uint64_t>(), 0u);
  EXPECT_GE(m["hellos_wrong_rate"].get<uint64_t>(), 1u);
  // --rate that contradicts the problem's dt is refused at start.
  const pid_t bad = Spawn({kPneuma, "mpc", "--listen", url, "--problem", dir + "/fast.yaml", "--rate", "200"},
                          dir + "/bad.err");
  EXPECT_EQ(Wait(bad), 2);
  EXPECT_NE(ReadText(dir + "/bad.err").find("horizon.dt 0.0025 s (400 Hz)"), std::string::npos)
      << ReadText(dir + "/bad.err");
  std::filesystem::remove_all(dir);
}

}  // namespace
