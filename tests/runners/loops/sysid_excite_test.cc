// `pneuma excite` against the simulated rig over UDP (lockstep, so the run is
// deterministic): the plan reaches the plant, the log has the documented
// convention and matches the rig's own log, and failures are reported.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "pneuma/hardware/rig/rig_process.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/runners/loops/excite.h"
#include "pneuma/runners/sysid/fit_data.h"
#include "pneuma/runners/sysid/log_csv.h"
#include "tests/runners/sysid/sysid_test_support.h"

namespace pneuma::sysid {
namespace {

using test_support::TempDir;

ExciteOptions ShortSteps(const std::string& out) {
  ExciteOptions o;
  o.plan.kind = ExcitationKind::kSteps;
  o.plan.steps.levels = {0.0, 0.3};
  o.plan.steps.hold_s = 0.4;
  o.plan.steps.reset_s = 0.1;
  o.out = out;
  o.quiet = true;
  o.hello_timeout_s = 20;
  return o;
}

RigOptions ChamberRig(PeerAddress controller, int n_act, double duration_s, const std::atomic<bool>* stop,
                      const std::string& log_dir) {
  RigOptions r;
  r.controller = FormatUdpUrl(controller);
  r.config.mode = RigMode::kChamber;
  r.config.n_act = n_act;
  r.config.seed = 3;
  r.lockstep = true;
  r.duration_s = duration_s;
  r.tick_timeout_s = 0.05;
  r.hello_interval_s = 0.05;
  r.install_signal_handlers = false;
  r.stop = stop;
  r.quiet = true;
  r.log_dir = log_dir;
  return r;
}

TEST(SysidExcite, StepsThroughTheRigGiveALogInTheRigsConvention) {
  TempDir dir("sysid_excite");
  ExciteOptions o = ShortSteps(dir.File("steps.csv"));
  ExciteController controller(o);
  std::atomic<bool> stop{false};
  int rig_code = -1;
  std::thread rig([&] { rig_code = RunRig(ChamberRig(controller.local_address(), 1, 60.0, &stop, dir.File("rig"))); });
  ExciteSummary s;
  try {
    s = controller.Run();
  } catch (...) {
    stop = true;
    rig.join();
    throw;
  }
  stop = true;
  rig.join();
  EXPECT_EQ(rig_code, 0);

  const std::size_t plan = 2 * 2 * (20 + 80);  // levels x extremes x (reset + hold) ticks at 200 Hz
  EXPECT_EQ(s.plan_ticks, plan);
  EXPECT_EQ(s.rows, plan);
  EXPECT_EQ(s.missed_ticks, 0u);
  EXPECT_EQ(s.driver_rate_hz, 200.0);
  ASSERT_EQ(s.files.size(), 1u);

  const SysidLog log = ReadLogCsv(s.files[0]);
  ASSERT_EQ(log.size(), plan);
  ExcitationSettings es = o.plan;
  const std::vector<double> u = MakeExcitation(es, 200.0);
  for (std::size_t k = 0; k < plan; ++k) {
    EXPECT_NEAR(log.t[k], static_cast<double>(k) * 0.005, 1e-9) << k;
    EXPECT_EQ(log.u[k], u[k]) << k;
  }
  EXPECT_EQ(ClassifyLog(log), ExcitationKind::kSteps);
  // Physics: full vent reaches the room pressure, full fill the supply.
  const std::size_t first_fill_end = 20 + 80 + 20 - 1;  // last tick of the first full fill
  EXPECT_GT(log.p[first_fill_end], 0.9 * log.p_c[first_fill_end]);
  EXPECT_LT(log.p[19], 1.1 * log.p_r[19]);

  // The rig's own log pairs the same readings with the same commands.
  const SysidLog rig_log = ReadLogCsv(dir.File("rig/actuator_00.csv"));
  ASSERT_GE(rig_log.size(), plan);
  for (std::size_t k = 0; k < plan; ++k) {
    ASSERT_NEAR(rig_log.t[k], log.t[k], 1e-9) << k;
    EXPECT_EQ(rig_log.u[k], log.u[k]) << k;
    EXPECT_EQ(rig_log.p[k], log.p[k]) << k;
    EXPECT_EQ(rig_log.v[k], log.v[k]) << k;
    EXPECT_EQ(rig_log.p_c[k], log.p_c[k]) << k;
  }
  // After the plan the rig was vented.
  EXPECT_EQ(rig_log.u[plan], -1.0);
}

TEST(SysidExcite, SeveralActuatorsGetOneLogEachWithTheirOwnSeed) {
  TempDir dir("sysid_excite_multi");
  ExciteOptions o;
  o.plan.kind = ExcitationKind::kRandom;
  o.plan.random.duration_s = 0.5;
  o.n_act = 2;
  o.out = dir.File("rnd.csv");
  o.quiet = true;
  ExciteController controller(o);
  std::atomic<bool> stop{false};
  std::thread rig([&] { RunRig(ChamberRig(controller.local_address(), 2, 30.0, &stop, "")); });
  ExciteSummary s;
  try {
    s = controller.Run();
  } catch (...) {
    stop = true;
    rig.join();
    throw;
  }
  stop = true;
  rig.join();
  ASSERT_EQ(s.files, (std::vector<std::string>{dir.File("rnd_00.csv"), dir.File("rnd_01.csv")}));
  const SysidLog a = ReadLogCsv(s.files[0]), b = ReadLogCsv(s.files[1]);
  ASSERT_EQ(a.size(), 100u);
  ASSERT_EQ(b.size(), 100u);
  EXPECT_NE(a.u, b.u);
  ExcitationSettings es = o.plan;
  es.seed = o.plan.seed + 1;
  EXPECT_EQ(b.u, MakeExcitation(es, 200.0));
}

TEST(SysidExcite, NoDriverIsATimeoutError) {
  TempDir dir("sysid_excite_none");
  ExciteOptions o = ShortSteps(dir.File("x.csv"));
  o.hello_timeout_s = 0.3;
  ExciteController controller(o);
  try {
    controller.Run();
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("no driver said HELLO within 0.3 s"), std::string::npos) << e.what();
  }
}

TEST(SysidExcite, ADriverWithAnotherActuatorCountIsRefused) {
  TempDir dir("sysid_excite_nact");
  ExciteOptions o = ShortSteps(dir.File("x.csv"));
  o.hello_timeout_s = 1.5;
  ExciteController controller(o);
  int rig_code = -1;
  std::thread rig([&] {
    RigOptions r = ChamberRig(controller.local_address(), 3, 5.0, nullptr, "");
    r.hello_timeout_s = 1.0;
    rig_code = RunRig(r);
  });
  EXPECT_THROW(controller.Run(), std::runtime_error);
  rig.join();
  EXPECT_EQ(rig_code, kRigExitBadInput);  // the rig got FAULT 4 naming the expected n_act
}

TEST(SysidExcite, BadOptionsAreRejected) {
  ExciteOptions o = ShortSteps("");
  EXPECT_THROW(ExciteController{o}, std::invalid_argument);
  o = ShortSteps("/tmp/x.csv");
  o.n_act = 0;
  EXPECT_THROW(ExciteController{o}, std::invalid_argument);
  o = ShortSteps("/tmp/x.csv");
  o.plan.u_min = 2;
  EXPECT_THROW(ExciteController{o}, std::invalid_argument);
  o = ShortSteps("/tmp/x.csv");
  o.listen = "udp://not-an-address:1";
  EXPECT_ANY_THROW(ExciteController{o});
  EXPECT_EQ(ExciteOutputPaths("/a/b/log.csv", 1), (std::vector<std::string>{"/a/b/log.csv"}));
  EXPECT_EQ(ExciteOutputPaths("/a/b/log.csv", 2), (std::vector<std::string>{"/a/b/log_00.csv", "/a/b/log_01.csv"}));
}


// FAULT 6: excite's end ends a lockstep rig that has no limit of its own
// (before, it waited for the next COMMAND until SIGINT).
TEST(SysidExcite, ALockstepRigWithoutALimitEndsWhenTheExperimentEnds) {
  TempDir dir("sysid_excite_end");
  ExciteOptions o = ShortSteps(dir.File("steps.csv"));
  ExciteController controller(o);
  RigSummary rs;
  int rig_code = -1;
  std::thread rig([&] { rig_code = RunRig(ChamberRig(controller.local_address(), 1, 0.0, nullptr, ""), &rs); });
  ExciteSummary s;
  EXPECT_NO_THROW(s = controller.Run());
  rig.join();  // would hang without FAULT 6
  EXPECT_EQ(rig_code, 0);
  EXPECT_TRUE(rs.shutdown_received);
  EXPECT_FALSE(rs.stopped_by_signal);
  EXPECT_EQ(s.rows, s.plan_ticks);
}

// The run lease: a stranger's HELLO and forged STATEs during the experiment
// get FAULT 5 / are dropped, and the log holds only the rig's readings. The
// rig runs in real time here, so the 2 s plan is still running when the
// stranger starts (once the rig's run is open).
TEST(SysidExcite, AStrangersHelloAndStatesDuringTheRunChangeNothing) {
  TempDir dir("sysid_excite_hijack");
  ExciteOptions o = ShortSteps(dir.File("steps.csv"));
  o.plan.steps.hold_s = 0.4;  // 2 s of plan at 200 Hz
  ExciteController controller(o);
  std::atomic<bool> stop{false}, rig_done{false};
  std::thread rig([&] {
    RigOptions r = ChamberRig(controller.local_address(), 1, 60.0, &stop, "");
    r.lockstep = false;
    RunRig(r);
    rig_done = true;
  });
  int busy = 0, commands = 0, hellos = 0;
  std::thread stranger([&] {
    UdpSocket sock(PeerAddress{kLoopbackIp, 0});
    std::uint8_t buf[kMaxWireDatagramSize];
    // Wait until the rig's run is open: a STATE from here is then dropped as
    // "other than the run's peer" (a HELLO before the run would take it).
    for (bool open = false; !open && !rig_done;) {
      StateMessage probe;
      probe.header.n_act = 1;
      sock.SendTo(buf, EncodeState(probe, buf, sizeof buf), controller.local_address());
      const UdpRecvResult r = sock.RecvFrom(buf, sizeof buf, 50000);
      FaultMessage f;
      open = r.status == UdpStatus::kOk && DecodeFault(buf, r.size, &f) == DecodeResult::kOk &&
             f.Reason().find("other than the run's peer") != std::string_view::npos;
    }
    for (int i = 0; i < 300 && !rig_done; ++i) {
      HelloMessage h;
      h.header.n_act = 1;
      h.rate_hz = 200;
      StateMessage st;
      st.header.n_act = 1;
      st.header.seq = 1000 + static_cast<std::uint32_t>(i);
      st.p_c = 6e5;
      st.p_r = 1e5;
      st.p[0] = 4.2e5;  // fake pressures
      st.v[0] = 1e-5;
      st.valid[0] = true;
      sock.SendTo(buf, i % 3 == 0 ? EncodeHello(h, buf, sizeof buf) : EncodeState(st, buf, sizeof buf),
                  controller.local_address());
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      for (UdpRecvResult r = sock.RecvFrom(buf, sizeof buf, 0); r.status == UdpStatus::kOk;
           r = sock.RecvFrom(buf, sizeof buf, 0)) {
        Header hd;
        if (DecodeHeader(buf, r.size, &hd) != DecodeResult::kOk) continue;
        FaultMessage f;
        if (hd.type == MessageType::kFault && DecodeFault(buf, r.size, &f) == DecodeResult::kOk &&
            f.code == kFaultBusy)
          ++busy;
        if (hd.type == MessageType::kCommand) ++commands;
        if (hd.type == MessageType::kHello) ++hellos;
      }
    }
  });
  ExciteSummary s;
  try {
    s = controller.Run();
  } catch (...) {
    stop = true;
    stranger.join();
    rig.join();
    throw;
  }
  stop = true;
  stranger.join();
  rig.join();
  EXPECT_EQ(s.runs, 1u);
  EXPECT_GE(s.hellos_busy, 10u);
  EXPECT_GE(busy, 1);
  EXPECT_EQ(commands, 0);
  EXPECT_EQ(hellos, 0);
  const SysidLog log = ReadLogCsv(s.files[0]);
  EXPECT_GE(log.size(), s.plan_ticks * 9 / 10);
  for (std::size_t k = 0; k < log.size(); ++k) ASSERT_NE(log.p[k], 4.2e5) << k;
}

}  // namespace
}  // namespace pneuma::sysid
