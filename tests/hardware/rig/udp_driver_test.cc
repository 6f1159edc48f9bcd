// The Driver interface over UDP: a controller loop written against Driver
// alone runs the rig process (in lockstep, in a thread) to the end, every
// tick served; and both ends of the run lease, reconnect, shutdown and
// authentication rules over loopback.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "pneuma/hardware/rig/rig_process.h"
#include "pneuma/hardware/protocol/udp_driver.h"

namespace pneuma {
namespace {

TEST(UdpDriver, ServesTheRigThroughTheDriverInterface) {
  UdpDriver driver("udp://127.0.0.1:0", 2, 200);
  RigOptions ro;
  ro.controller = "udp://127.0.0.1:" + std::to_string(driver.local_port());
  ro.config.n_act = 2;
  ro.config.mode = RigMode::kChamber;
  ro.lockstep = true;
  ro.ticks = 300;
  ro.install_signal_handlers = false;
  ro.quiet = true;
  RigSummary summary;
  int rc = -1;
  std::atomic<bool> done{false};
  std::thread rig([&] {
    rc = RunRig(ro, &summary);
    done = true;
  });
  Driver& d = driver;  // only the interface from here on
  StateSnapshot s;
  uint32_t last_seq = ~0u;
  int answered = 0;
  const double u[2] = {0.1, -0.1};
  while (!done) {
    if (d.ReadState(s) && s.header.seq != last_seq) {
      last_seq = s.header.seq;
      d.WriteCommands(u, 2);
      ++answered;
      EXPECT_TRUE(d.Healthy());
    } else {
      std::this_thread::yield();
    }
  }
  rig.join();
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(summary.ticks, 300u);
  EXPECT_EQ(summary.commands_in_time, 300u);
  EXPECT_EQ(summary.watchdog_trips, 0u);
  EXPECT_GE(answered, 300);
  EXPECT_EQ(d.n_act(), 2);
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

// Serves every new STATE of `driver` until `done`, answering with u; sets
// *opened once the first STATE of a run was answered.
// Answers every new STATE until `done` (or `max_answered` STATEs, when >= 0).
int ServeUntil(UdpDriver& driver, const std::atomic<bool>& done, double u = 0.1,
               std::atomic<bool>* opened = nullptr, int max_answered = -1) {
  StateSnapshot s;
  std::uint32_t last_seq = ~0u;
  bool any = false;
  int answered = 0;
  const double cmd[2] = {u, u};
  while (!done && (max_answered < 0 || answered < max_answered)) {
    if (driver.ReadState(s) && (!any || s.header.seq != last_seq)) {
      any = true;
      last_seq = s.header.seq;
      driver.WriteCommands(cmd, 2);
      ++answered;
      if (opened) *opened = true;
    } else {
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  }
  return answered;
}

RigOptions RigFor(const UdpDriver& d) {
  RigOptions ro;
  ro.controller = "udp://127.0.0.1:" + std::to_string(d.local_port());
  ro.config.n_act = 2;
  ro.config.mode = RigMode::kChamber;
  ro.install_signal_handlers = false;
  ro.quiet = true;
  return ro;
}

// Spec "shutdown": a lockstep driver ends its run on the controller's FAULT 6.
TEST(UdpDriver, ALockstepRigEndsItsRunOnTheControllersShutdown) {
  UdpDriver driver("udp://127.0.0.1:0", 2, 200);
  RigOptions ro = RigFor(driver);
  ro.lockstep = true;  // no tick or duration limit: only FAULT 6 ends it
  RigSummary summary;
  int rc = -1;
  std::atomic<bool> done{false};
  std::thread rig([&] {
    rc = RunRig(ro, &summary);
    done = true;
  });
  // 100 STATEs served on this thread (the session's counters belong to it), then shutdown.
  ServeUntil(driver, done, 0.1, nullptr, 100);
  driver.Shutdown();
  rig.join();
  EXPECT_EQ(rc, kRigExitOk);
  EXPECT_TRUE(summary.shutdown_received);
  EXPECT_EQ(summary.controller_faults_by_code[kFaultShutdown], 1u);
  EXPECT_GE(summary.ticks, 100u);
  EXPECT_FALSE(summary.stopped_by_signal);
}

// Reconnect: the controller restarts on the same port; a real-time rig
// re-sends HELLO by itself and the new controller serves it.
TEST(UdpDriver, ARealTimeRigReconnectsToAControllerRestartedOnTheSamePort) {
  auto first = std::make_unique<UdpDriver>("udp://127.0.0.1:0", 2, 200);
  const int port = first->local_port();
  RigOptions ro = RigFor(*first);
  ro.duration_s = 3.0;
  RigSummary summary;
  int rc = -1;
  std::atomic<bool> done{false};
  std::thread rig([&] {
    rc = RunRig(ro, &summary);
    done = true;
  });
  std::atomic<bool> stop{false};
  std::thread timer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(800));
    stop = true;
  });
  ServeUntil(*first, stop);
  timer.join();
  first.reset();  // FAULT 6, then the socket closes: the rig keeps ticking, in safe mode
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  UdpDriver second("udp://127.0.0.1:" + std::to_string(port), 2, 200);
  const int answered = ServeUntil(second, done);
  rig.join();
  EXPECT_EQ(rc, kRigExitOk);
  EXPECT_TRUE(summary.shutdown_received || summary.reconnects >= 1);
  EXPECT_GE(summary.reconnects, 1u);
  EXPECT_EQ(second.session().runs(), 1u);
  EXPECT_GT(answered, 100) << "the restarted controller served the run";
  EXPECT_GE(summary.watchdog_trips, 1u) << "the rig vented while no controller answered";
}

// The run lease, both ends: a second rig's HELLO during the first rig's run
// gets FAULT 5; it retries every 0.25 s and gives up at its HELLO timeout;
// the first rig is served throughout.
TEST(UdpDriver, ASecondRigIsBusyUntilItsHelloTimeoutAndTheFirstIsServed) {
  UdpDriver driver("udp://127.0.0.1:0", 2, 200);
  RigOptions first = RigFor(driver), second = RigFor(driver);
  first.duration_s = 2.0;
  second.hello_timeout_s = 1.0;
  RigSummary s1, s2;
  int rc1 = -1, rc2 = -1;
  std::atomic<bool> done{false}, opened{false};
  std::thread rig1([&] {
    rc1 = RunRig(first, &s1);
    done = true;
  });
  std::thread rig2([&] {  // once the first rig's run is open (before, its HELLO would win)
    while (!opened && !done) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    rc2 = RunRig(second, &s2);
  });
  ServeUntil(driver, done, 0.1, &opened);
  rig1.join();
  rig2.join();
  EXPECT_EQ(rc1, kRigExitOk);
  EXPECT_EQ(rc2, kRigExitNoController);
  EXPECT_GE(s2.controller_faults_by_code[kFaultBusy], 1u);
  EXPECT_GE(s2.hellos_sent, 4u) << "retried every 0.25 s after FAULT 5";
  EXPECT_EQ(driver.session().runs(), 1u);
  EXPECT_GE(driver.session().counters().hellos_busy, 4u);
  EXPECT_LE(driver.session().counters().busy_faults_sent, 2u) << "FAULT 5 at most once per second";
  // The run stayed the first rig's (no timing bound: a loaded machine may
  // make it miss ticks, which is not what this test is about).
  EXPECT_EQ(s1.controller_faults_by_code[kFaultBusy], 0u);
  EXPECT_EQ(s1.reconnects, 0u);
  EXPECT_GE(s1.commands_in_time, s1.ticks / 2);
}

// Authentication, both ends: with the same key file the run works; a
// stranger without the key is dropped and counted, never answered.
TEST(UdpDriver, AnAuthenticatedRunIgnoresAnUnauthenticatedStranger) {
  const std::string key = (std::filesystem::temp_directory_path() /
                           ("pneuma_udp_key_" + std::to_string(::getpid()))).string();
  std::ofstream(key) << std::string(64, 'c') << "\n";
  ::chmod(key.c_str(), 0600);
  UdpDriverOptions o;
  o.n_act = 2;
  o.rate_hz = 200;
  o.key_file = key;
  UdpDriver driver(o);
  RigOptions ro = RigFor(driver);
  ro.key_file = key;
  ro.duration_s = 1.5;
  RigSummary summary;
  int rc = -1;
  std::atomic<bool> done{false};
  std::thread rig([&] {
    rc = RunRig(ro, &summary);
    done = true;
  });
  std::thread stranger([&] {
    UdpSocket s(PeerAddress{kLoopbackIp, 0});
    std::uint8_t buf[kMaxWireDatagramSize];
    HelloMessage h;
    h.header.n_act = 2;
    h.rate_hz = 200;
    StateMessage st;
    st.header.n_act = 2;
    const PeerAddress to{kLoopbackIp, static_cast<std::uint16_t>(driver.local_port())};
    int replies = 0;
    for (int i = 0; i < 200 && !done; ++i) {
      h.header.t_ns = st.header.seq = static_cast<std::uint32_t>(1000000 + i);
      s.SendTo(buf, i % 2 ? EncodeHello(h, buf, sizeof buf) : EncodeState(st, buf, sizeof buf), to);
      std::this_thread::sleep_for(std::chrono::milliseconds(3));
      replies += s.RecvFrom(buf, sizeof buf, 0).status == UdpStatus::kOk;
    }
    EXPECT_EQ(replies, 0) << "nothing unauthenticated is answered";
  });
  ServeUntil(driver, done);
  rig.join();
  stranger.join();
  std::filesystem::remove(key);
  EXPECT_EQ(rc, kRigExitOk);
  EXPECT_GE(driver.session().counters().unauthenticated, 100u);
  EXPECT_EQ(FormatUdpUrl(driver.session().peer()), summary.bound) << "the run is the rig's";
  EXPECT_GE(summary.commands_in_time, summary.ticks / 2);
  EXPECT_EQ(summary.unauthenticated, 0u);
}

// A rig without the key cannot open a run on a keyed controller.
TEST(UdpDriver, ARigWithoutTheKeyGetsNoAnswer) {
  const std::string key = (std::filesystem::temp_directory_path() /
                           ("pneuma_udp_key2_" + std::to_string(::getpid()))).string();
  std::ofstream(key) << std::string(64, 'd');
  ::chmod(key.c_str(), 0600);
  UdpDriverOptions o;
  o.n_act = 2;
  o.key_file = key;
  UdpDriver driver(o);
  RigOptions ro = RigFor(driver);
  ro.hello_timeout_s = 0.6;
  std::atomic<bool> done{false};
  RigSummary summary;
  int rc = -1;
  std::thread rig([&] {
    rc = RunRig(ro, &summary);
    done = true;
  });
  ServeUntil(driver, done);
  rig.join();
  std::filesystem::remove(key);
  EXPECT_EQ(rc, kRigExitNoController);
  EXPECT_EQ(driver.session().runs(), 0u);
  EXPECT_GE(driver.session().counters().unauthenticated, 1u);
}

}  // namespace
}  // namespace pneuma

namespace pneuma {
namespace {

// A controller that dies without a word (no FAULT 6): the session answers
// HELLO and each STATE until `states` newer ones, then the socket closes.
void ServeAndDie(UdpSocket socket, std::uint64_t states) {
  SessionSettings st;
  st.n_act = 2;
  st.rate_hz = 200;
  ProtocolSession session(st);
  std::uint8_t in[kMaxWireDatagramSize], out[kMaxWireDatagramSize];
  while (session.counters().states_newer < states) {
    const UdpRecvResult r = socket.RecvFrom(in, sizeof in, 20000);
    if (r.status != UdpStatus::kOk) continue;
    const SessionAction a = session.Handle(in, r.size, r.from, 0);
    if (a.reply == SessionReply::kHello) socket.SendTo(out, EncodeHello(a.hello, out, sizeof out), a.to);
    if (a.reply == SessionReply::kCommand) {
      CommandMessage c;
      c.header = a.command_header;
      c.u[0] = c.u[1] = 0.2;
      socket.SendTo(out, EncodeCommand(c, out, sizeof out), a.to);
    }
  }
}

// Reconnect in lockstep: the restarted controller answers the first STATE
// with FAULT 4 "STATE before HELLO"; the rig re-sends HELLO at once and then
// this tick's STATE, and runs on to its end.
TEST(UdpDriver, ALockstepRigReconnectsAfterTheControllerDiedSilently) {
  UdpSocket first(PeerAddress{kLoopbackIp, 0});
  const int port = first.local_port();
  RigOptions ro;
  ro.controller = "udp://127.0.0.1:" + std::to_string(port);
  ro.config.n_act = 2;
  ro.config.mode = RigMode::kChamber;
  ro.lockstep = true;
  ro.ticks = 200;
  ro.tick_timeout_s = 0.05;
  ro.install_signal_handlers = false;
  ro.quiet = true;
  RigSummary summary;
  int rc = -1;
  std::atomic<bool> done{false};
  std::thread rig([&] {
    rc = RunRig(ro, &summary);
    done = true;
  });
  ServeAndDie(std::move(first), 50);
  UdpDriver second("udp://127.0.0.1:" + std::to_string(port), 2, 200);
  ServeUntil(second, done);
  rig.join();
  EXPECT_EQ(rc, kRigExitOk);
  EXPECT_EQ(summary.ticks, 200u);
  EXPECT_EQ(summary.reconnects, 1u);
  EXPECT_GE(summary.controller_faults_by_code[kFaultProtocolError], 1u) << "STATE before HELLO";
  EXPECT_EQ(second.session().runs(), 1u);
  EXPECT_GE(second.session().counters().states_newer, 140u) << "the new controller served the rest";
}

}  // namespace
}  // namespace pneuma
