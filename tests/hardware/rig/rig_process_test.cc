// The rig process over real UDP, in process: RunRig on a thread against a
// tiny fake controller built from wire_protocol + UdpSocket. Seeded; no
// timing asserts beyond generous timeouts.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstring>
#include <random>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "pneuma/hardware/sim/rig_log.h"
#include "pneuma/hardware/rig/rig_process.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

namespace pneuma {
namespace {

namespace fs = std::filesystem;

fs::path ScratchDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("pneuma_rig_test_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(dir);
  return dir;
}

std::vector<std::string> Lines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

double Field(const std::string& row, int index) {
  std::stringstream ss(row);
  std::string cell;
  for (int i = 0; i <= index; ++i) std::getline(ss, cell, ',');
  return std::stod(cell);
}

/// A controller that answers HELLO and (while `answer` says so) each STATE.
class FakeController {
 public:
  FakeController() : socket_(PeerAddress{kLoopbackIp, 0}) {}
  std::string url() const { return FormatUdpUrl(socket_.local_address()); }

  struct Seen {
    std::vector<std::uint32_t> seqs;
    std::vector<std::uint16_t> flags;
    std::vector<std::uint64_t> t_ns;
    std::vector<std::uint32_t> fault_codes;
    int hellos = 0;
  };

  /// Serves until `done` is set and nothing arrived for a while (or the
  /// overall timeout). answer(seq) decides whether a STATE gets a COMMAND.
  int random_datagrams = 0;  ///< extra random datagrams before each COMMAND

  template <class Answer>
  Seen Serve(const std::atomic<bool>& done, Answer answer, int reply_n_act = -1, bool reject_hello = false,
             double u_value = 0.5) {
    Seen seen;
    std::uint8_t in[kMaxDatagramSize], out[kMaxDatagramSize];
    const auto start = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() - start < std::chrono::seconds(60)) {
      const UdpRecvResult r = socket_.RecvFrom(in, sizeof in, 20000);
      if (r.status != UdpStatus::kOk) {
        if (done.load()) break;
        continue;
      }
      Header h;
      if (DecodeHeader(in, r.size, &h) != DecodeResult::kOk) continue;
      if (h.type == MessageType::kHello) {
        HelloMessage hello;
        CheckOk(DecodeHello(in, r.size, &hello));
        ++seen.hellos;
        n_act_ = reply_n_act > 0 ? reply_n_act : hello.header.n_act;
        if (reject_hello) {
          const FaultMessage f = MakeFault(kFaultProtocolError, hello.header.seq, static_cast<std::uint16_t>(n_act_),
                                           0, "expected n_act 64");
          socket_.SendTo(out, EncodeFault(f, out, sizeof out), r.from);
          continue;
        }
        HelloMessage reply;
        reply.header.seq = hello.header.seq;
        reply.header.t_ns = hello.header.t_ns;
        reply.header.n_act = static_cast<std::uint16_t>(n_act_);
        reply.rate_hz = hello.rate_hz;
        socket_.SendTo(out, EncodeHello(reply, out, sizeof out), r.from);
      } else if (h.type == MessageType::kState) {
        StateMessage state;
        CheckOk(DecodeState(in, r.size, &state));
        seen.seqs.push_back(state.header.seq);
        seen.flags.push_back(state.header.flags);
        seen.t_ns.push_back(state.header.t_ns);
        if (!answer(state.header.seq)) continue;
        // Garbage first: the rig must count and ignore it. A framing error,
        // a sealed COMMAND for another n_act, and the right COMMAND with a
        // corrupted byte (bad CRC).
        const std::uint8_t junk[40] = {0x50, 0x4E, 0x4D, 0x31, 1, 0, 2, 0};
        socket_.SendTo(junk, sizeof junk, r.from);
        CommandMessage cmd;
        cmd.header.seq = state.header.seq;
        cmd.header.t_ns = state.header.t_ns;
        cmd.header.n_act = static_cast<std::uint16_t>(state.header.n_act + 1);
        for (int i = 0; i < kMaxActuators; ++i) cmd.u[i] = u_value;
        cmd.u[0] = 9.0;  // out of the valve range: clamped to 5 V
        socket_.SendTo(out, EncodeCommand(cmd, out, sizeof out), r.from);
        cmd.header.n_act = state.header.n_act;
        const std::size_t size = EncodeCommand(cmd, out, sizeof out);
        out[40] ^= 0x10;
        socket_.SendTo(out, size, r.from);
        out[40] ^= 0x10;
        for (int extra = 0; extra < random_datagrams; ++extra) {  // seeded noise of every length
          std::uint8_t noise[kMaxDatagramSize + 200];
          const std::size_t len = rng_() % sizeof noise;
          for (std::size_t b = 0; b < len; ++b) noise[b] = static_cast<std::uint8_t>(rng_());
          if (len >= 8 && extra % 2 == 0) std::memcpy(noise, out, 8);  // plausible magic, version, type
          socket_.SendTo(noise, len, r.from);
        }
        socket_.SendTo(out, size, r.from);
      } else if (h.type == MessageType::kFault) {
        FaultMessage f;
        CheckOk(DecodeFault(in, r.size, &f));
        seen.fault_codes.push_back(f.code);
      }
    }
    return seen;
  }

 private:
  static void CheckOk(DecodeResult r) { ASSERT_EQ(r, DecodeResult::kOk); }
  UdpSocket socket_;
  int n_act_ = 1;
  std::mt19937 rng_{12345};
};

RigOptions LockstepOptions(const FakeController& c) {
  RigOptions o;
  o.controller = c.url();
  o.config.n_act = 4;  // two joints
  o.config.seed = 5;
  o.lockstep = true;
  o.tick_timeout_s = 0.05;
  o.hello_timeout_s = 20.0;
  o.install_signal_handlers = false;
  o.quiet = true;
  return o;
}

TEST(RigProcess, LockstepRunLogsAndVentsWhenTheControllerStops) {
  FakeController controller;
  RigOptions o = LockstepOptions(controller);
  const fs::path dir = ScratchDir("lockstep");
  o.log_dir = dir.string();
  o.summary_path = (dir / "summary.json").string();
  o.ticks = 40;
  std::atomic<bool> done{false};
  RigSummary summary;
  int code = -1;
  std::thread rig([&] {
    code = RunRig(o, &summary);
    done.store(true);
  });
  const auto seen = controller.Serve(done, [](std::uint32_t seq) { return seq < 20; });
  rig.join();

  ASSERT_EQ(code, kRigExitOk);
  EXPECT_GE(seen.hellos, 1);
  ASSERT_EQ(seen.seqs.size(), 40u);
  for (std::size_t k = 0; k < seen.seqs.size(); ++k) {
    EXPECT_EQ(seen.seqs[k], k);
    EXPECT_EQ(seen.t_ns[k], k * 5000000u);  // the plant clock in lockstep
  }
  // Ticks 20, 21, 22 go unanswered: the third trips the watchdog, so from
  // STATE 23 on the rig reports safe mode.
  for (std::size_t k = 0; k < 40; ++k)
    EXPECT_EQ((seen.flags[k] & kStateFlagSafeMode) != 0, k >= 23) << "STATE " << k;
  ASSERT_EQ(seen.fault_codes.size(), 1u);
  EXPECT_EQ(seen.fault_codes[0], kFaultWatchdog);

  EXPECT_EQ(summary.ticks, 40u);
  EXPECT_EQ(summary.commands_in_time, 20u);
  EXPECT_EQ(summary.missed_ticks, 20u);
  EXPECT_EQ(summary.watchdog_trips, 1u);
  EXPECT_EQ(summary.watchdog_faults_sent, 1u);
  EXPECT_EQ(summary.decode_errors, 40u);  // two malformed datagrams per answered STATE
  EXPECT_EQ(summary.wrong_n_act, 20u);
  EXPECT_EQ(summary.clamped_commands, 20u);
  EXPECT_EQ(summary.log_rows, 41u);

  for (int i = 0; i < 4; ++i) {
    const auto lines = Lines(dir / RigLog::FileName(i));
    ASSERT_EQ(lines.size(), 42u) << "header + 40 ticks + the final vent row";
    EXPECT_EQ(lines[0], "t,u,p,v,v_dot,p_c,p_r");
    EXPECT_DOUBLE_EQ(Field(lines[1], 0), 0.0);
    EXPECT_DOUBLE_EQ(Field(lines[2], 0), 0.005);
    EXPECT_DOUBLE_EQ(Field(lines[1], 1), i == 0 ? 5.0 : 0.5);   // answered, clamped
    EXPECT_DOUBLE_EQ(Field(lines[21], 1), i == 0 ? 5.0 : 0.5);  // tick 20: missed, held
    EXPECT_DOUBLE_EQ(Field(lines[23], 1), -1.0);                // tick 22: tripped, vented
    EXPECT_DOUBLE_EQ(Field(lines[41], 1), -1.0);                // the final vent row
    EXPECT_DOUBLE_EQ(Field(lines[41], 0), 0.2);
    EXPECT_DOUBLE_EQ(Field(lines[10], 6), 101325.0);            // p_r
    EXPECT_GT(Field(lines[10], 5), 500e3);                      // p_c
    EXPECT_GT(Field(lines[10], 3), 1e-6);                       // v
  }
  std::ifstream json(o.summary_path);
  std::string text((std::istreambuf_iterator<char>(json)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("\"ticks\":40"), std::string::npos) << text;
  EXPECT_NE(text.find("\"watchdog_trips\":1"), std::string::npos) << text;
  fs::remove_all(dir);
}

TEST(RigProcess, RandomDatagramsAreCountedAndIgnored) {
  FakeController controller;
  controller.random_datagrams = 30;
  RigOptions o = LockstepOptions(controller);
  o.ticks = 60;
  std::atomic<bool> done{false};
  RigSummary summary;
  int code = -1;
  std::thread rig([&] {
    code = RunRig(o, &summary);
    done.store(true);
  });
  const auto seen = controller.Serve(done, [](std::uint32_t) { return true; });
  rig.join();
  ASSERT_EQ(code, kRigExitOk);
  EXPECT_EQ(summary.ticks, 60u);
  EXPECT_EQ(summary.commands_in_time, 60u) << RigSummaryJson(summary);
  EXPECT_EQ(summary.watchdog_trips, 0u);
  EXPECT_GE(summary.decode_errors, 60u * 2);
  EXPECT_EQ(seen.seqs.size(), 60u);
}

TEST(RigProcess, SafeModeEndsWithTheNextValidCommand) {
  FakeController controller;
  RigOptions o = LockstepOptions(controller);
  o.ticks = 30;
  std::atomic<bool> done{false};
  RigSummary summary;
  int code = -1;
  std::thread rig([&] {
    code = RunRig(o, &summary);
    done.store(true);
  });
  // Silent for ticks 5..9, answering again from 10.
  const auto seen = controller.Serve(done, [](std::uint32_t seq) { return seq < 5 || seq >= 10; });
  rig.join();
  ASSERT_EQ(code, kRigExitOk);
  ASSERT_EQ(seen.seqs.size(), 30u);
  for (std::size_t k = 0; k < 30; ++k)
    EXPECT_EQ((seen.flags[k] & kStateFlagSafeMode) != 0, k >= 8 && k <= 10) << "STATE " << k;
  EXPECT_EQ(summary.watchdog_trips, 1u);
  EXPECT_EQ(summary.missed_ticks, 5u);
}

TEST(RigProcess, WatchdogFaultsAreRateLimitedButEveryTripVents) {
  FakeController controller;
  RigOptions o = LockstepOptions(controller);
  o.ticks = 60;
  o.tick_timeout_s = 0.01;
  o.watchdog_fault_interval_s = 3600.0;  // one FAULT 3 for the whole run
  std::atomic<bool> done{false};
  RigSummary summary;
  int code = -1;
  std::thread rig([&] {
    code = RunRig(o, &summary);
    done.store(true);
  });
  // A flapping link: one answered tick in five, so the watchdog trips again and again.
  const auto seen = controller.Serve(done, [](std::uint32_t seq) { return seq % 5 == 0; });
  rig.join();
  ASSERT_EQ(code, kRigExitOk);
  EXPECT_GE(summary.watchdog_trips, 10u);
  EXPECT_EQ(summary.watchdog_faults_sent, 1u);
  EXPECT_EQ(summary.watchdog_faults_sent + summary.watchdog_faults_suppressed, summary.watchdog_trips);
  EXPECT_EQ(std::count(seen.fault_codes.begin(), seen.fault_codes.end(), kFaultWatchdog), 1);
  // Each trip vents: the 4th and 5th tick of every silent run of four.
  EXPECT_GE(summary.vented_ticks, summary.watchdog_trips);
  // The garbage the fake controller sends is counted by reason.
  EXPECT_GT(summary.decode_errors_by_reason[static_cast<int>(DecodeResult::kBadCrc)], 0u);
  std::uint64_t by_reason = 0;
  for (auto n : summary.decode_errors_by_reason) by_reason += n;
  EXPECT_EQ(by_reason + summary.oversized, summary.decode_errors);
}

TEST(RigProcess, NActMismatchIsAClearErrorWithExitTwo) {
  FakeController controller;
  RigOptions o = LockstepOptions(controller);
  o.ticks = 10;
  std::atomic<bool> done{false};
  int code = -1;
  std::thread rig([&] {
    code = RunRig(o);
    done.store(true);
  });
  const auto seen = controller.Serve(done, [](std::uint32_t) { return true; }, 64, /*reject_hello=*/true);
  rig.join();
  EXPECT_EQ(code, kRigExitBadInput);
  EXPECT_TRUE(seen.seqs.empty());
}

TEST(RigProcess, NoControllerTimesOutWithExitThree) {
  UdpSocket silent(PeerAddress{kLoopbackIp, 0});  // bound, never answers
  RigOptions o;
  o.controller = FormatUdpUrl(silent.local_address());
  o.config.n_act = 2;
  o.lockstep = true;
  o.hello_interval_s = 0.05;
  o.hello_timeout_s = 0.3;
  o.install_signal_handlers = false;
  o.quiet = true;
  RigSummary summary;
  EXPECT_EQ(RunRig(o, &summary), kRigExitNoController);
  EXPECT_GE(summary.hellos_sent, 3u);
  // Every HELLO carries n_act and the rate.
  std::uint8_t buf[kMaxDatagramSize];
  const UdpRecvResult r = silent.RecvFrom(buf, sizeof buf, 0);
  ASSERT_EQ(r.status, UdpStatus::kOk);
  HelloMessage hello;
  ASSERT_EQ(DecodeHello(buf, r.size, &hello), DecodeResult::kOk);
  EXPECT_EQ(hello.header.n_act, 2);
  EXPECT_EQ(hello.rate_hz, 200.0);
}

TEST(RigProcess, BadOptionsAreRejected) {
  RigOptions o;
  o.quiet = true;
  o.install_signal_handlers = false;
  EXPECT_EQ(RunRig(o), kRigExitBadInput);  // no controller
  o.controller = "udp://127.0.0.1:9";
  o.config.n_act = 3;  // odd in hand mode
  EXPECT_EQ(RunRig(o), kRigExitBadInput);
  o.config.n_act = 2;
  o.controller = "tcp://x";
  EXPECT_EQ(RunRig(o), kRigExitBadInput);
}

TEST(RigProcess, RealTimeRunMeasuresJitter) {
  FakeController controller;
  RigOptions o = LockstepOptions(controller);
  o.lockstep = false;
  o.config.mode = RigMode::kChamber;
  o.config.n_act = 2;
  o.ticks = 40;
  std::atomic<bool> done{false};
  RigSummary summary;
  int code = -1;
  std::thread rig([&] {
    code = RunRig(o, &summary);
    done.store(true);
  });
  const auto seen = controller.Serve(done, [](std::uint32_t) { return true; });
  rig.join();
  ASSERT_EQ(code, kRigExitOk);
  EXPECT_EQ(summary.ticks, 40u);
  EXPECT_EQ(summary.commands_in_time + summary.missed_ticks, 40u);
  EXPECT_LE(summary.commands_in_time + summary.late_commands, 40u);
  EXPECT_TRUE(summary.jitter_measured);
  EXPECT_GE(summary.jitter_max_us, summary.jitter_p50_us);
  ASSERT_EQ(seen.seqs.size(), 40u);
  for (std::size_t k = 1; k < seen.seqs.size(); ++k) {
    EXPECT_EQ(seen.seqs[k], seen.seqs[k - 1] + 1);
    EXPECT_GT(seen.t_ns[k], seen.t_ns[k - 1]);  // CLOCK_MONOTONIC
  }
}

TEST(RigProcess, StopFlagEndsAnOpenEndedRunAndVents) {
  FakeController controller;
  RigOptions o = LockstepOptions(controller);
  const fs::path dir = ScratchDir("stop");
  o.log_dir = dir.string();
  o.ticks = 0;  // no limit
  std::atomic<bool> stop{false};
  o.stop = &stop;
  std::atomic<bool> done{false};
  RigSummary summary;
  int code = -1;
  std::thread rig([&] {
    code = RunRig(o, &summary);
    done.store(true);
  });
  controller.Serve(done, [&](std::uint32_t seq) {
    if (seq >= 25) stop.store(true);
    return true;
  });
  rig.join();
  ASSERT_EQ(code, kRigExitOk);
  EXPECT_TRUE(summary.stopped_by_signal);
  EXPECT_GE(summary.ticks, 25u);
  const auto lines = Lines(dir / RigLog::FileName(1));
  ASSERT_EQ(lines.size(), summary.ticks + 2);
  EXPECT_DOUBLE_EQ(Field(lines.back(), 1), -1.0);
  EXPECT_DOUBLE_EQ(Field(lines[lines.size() - 2], 1), 0.5);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace pneuma
