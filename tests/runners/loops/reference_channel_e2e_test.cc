// The reference channel end to end (docs/reference-channel.md): `pneuma rig`
// (simulated) and `pneuma mpc --reference` as processes over loopback UDP,
// this test as the commander. The tracked pressure follows a streamed step
// that is not in the problem file (chamber-sine); a second commander is
// busy while the first is live; joint problems refuse --reference.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "pneuma/common/clock.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"
#include "tests/support/processes.h"
#include "tests/timing_scale.h"

namespace {

using namespace pneuma;
using pneuma_test::kPneuma;
using pneuma_test::Port;
using pneuma_test::ReadText;
using pneuma_test::Said;
using pneuma_test::Spawn;
using pneuma_test::Wait;

std::string TempDir() { return pneuma_test::MakeTempDir("pneuma_ref"); }

// A one-point REFERENCE (held) at "now" for one actuator.
std::vector<std::uint8_t> Step(std::uint32_t seq, double p_pa) {
  auto m = std::make_unique<ReferenceMessage>();
  m->header.seq = seq;
  m->header.n_act = 1;
  m->header.t_ns = static_cast<std::uint64_t>(MonoNs());
  m->n_points = 1;
  m->t_start = -1.0;
  m->dt = 0.01;
  m->values[0] = p_pa;
  std::vector<std::uint8_t> b(kMaxReferenceWireSize);
  b.resize(EncodeReference(*m, b.data(), b.size()));
  return b;
}

// Sends b to `to` and returns the reply's type (0: none within 2 s); ack/fault filled.
int Exchange(UdpSocket& s, const std::vector<std::uint8_t>& b, PeerAddress to, ReferenceAckMessage* ack,
             FaultMessage* fault) {
  s.SendTo(b.data(), b.size(), to);
  std::uint8_t in[kMaxWireDatagramSize];
  const UdpRecvResult r = s.RecvFrom(in, sizeof in, 2000000LL * pneuma_test::kTimingScale);
  if (r.status != UdpStatus::kOk) return 0;
  if (DecodeReferenceAck(in, r.size, ack) == DecodeResult::kOk) return 6;
  if (DecodeFault(in, r.size, fault) == DecodeResult::kOk) return 4;
  return -1;
}

struct Row {
  double t, p_kPa, pdes_kPa;
};

std::vector<Row> ReadLog(const std::string& path) {
  std::vector<Row> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    rows.push_back({j["t"].get<double>(), j["p_kPa"][0].get<double>(), j["pdes_kPa"][0].get<double>()});
  }
  return rows;
}

TEST(ReferenceChannelE2E, TrackedPressureFollowsAStreamedStep) {
  const std::string dir = TempDir();
  const PeerAddress listen{kLoopbackIp, static_cast<std::uint16_t>(Port(20))};
  const PeerAddress reference{kLoopbackIp, static_cast<std::uint16_t>(Port(21))};
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", FormatUdpUrl(listen), "--reference", FormatUdpUrl(reference),
                           "--problem", "chamber-sine", "--log", dir + "/mpc.jsonl", "--summary", dir + "/mpc.json",
                           "--rt-priority", "0"},
                          dir + "/mpc.err");
  ASSERT_TRUE(Said(mpc, dir + "/mpc.err", "mpc: reference channel on")) << ReadText(dir + "/mpc.err");
  const int scale = pneuma_test::kTimingScale;
  const pid_t rig = Spawn({kPneuma, "rig", "--controller", FormatUdpUrl(listen), "--n-act", "1", "--mode", "chamber",
                           "--rate", "200", "--duration", std::to_string(5 * scale), "--summary", dir + "/rig.json"},
                          dir + "/rig.err");
  UdpSocket commander(PeerAddress{kLoopbackIp, 0}), other(PeerAddress{kLoopbackIp, 0});
  ReferenceAckMessage a1, a2;
  FaultMessage fault;
  usleep(1000000 * scale);
  ASSERT_EQ(Exchange(commander, Step(1, 250e3), reference, &a1, &fault), 6) << fault.Reason();
  EXPECT_EQ(a1.header.seq, 1u);
  EXPECT_GE(a1.t_plant, 0.0);           // in a run: its plant time
  EXPECT_EQ(a1.t_start, a1.t_plant);    // "now" resolved to it
  // Another commander while the first is live (< 1 s since its REFERENCE): busy, nothing changes.
  // The lease is 1 s of wall time whatever the build: this gap is not scaled.
  usleep(300000);
  ReferenceAckMessage unused;
  EXPECT_EQ(Exchange(other, Step(1, 600e3), reference, &unused, &fault), 4);
  EXPECT_EQ(fault.code, kFaultBusy);
  usleep(500000 * scale);
  // The commander keeps its lease with the same target, then steps it.
  ASSERT_EQ(Exchange(commander, Step(2, 250e3), reference, &unused, &fault), 6) << fault.Reason();
  usleep(500000 * scale);
  ASSERT_EQ(Exchange(commander, Step(3, 480e3), reference, &a2, &fault), 6) << fault.Reason();
  EXPECT_GT(a2.t_start, a1.t_start);
  // A retransmission: the same ACK again.
  ReferenceAckMessage again;
  ASSERT_EQ(Exchange(commander, Step(3, 480e3), reference, &again, &fault), 6);
  EXPECT_EQ(again.t_start, a2.t_start);
  EXPECT_EQ(again.header.seq, 3u);
  EXPECT_EQ(Wait(rig), 0) << ReadText(dir + "/rig.err");
  kill(mpc, SIGTERM);
  ASSERT_EQ(Wait(mpc), 0) << ReadText(dir + "/mpc.err");

  const auto summary = nlohmann::json::parse(ReadText(dir + "/mpc.json"));
  EXPECT_EQ(summary["reference"]["accepted"].get<int>(), 3);
  EXPECT_EQ(summary["reference"]["busy"].get<int>(), 1);
  EXPECT_EQ(summary["reference"]["repeated"].get<int>(), 1);
  const std::vector<Row> rows = ReadLog(dir + "/mpc.jsonl");
  double lo = 1e9, hi = -1e9;  // the problem's sine before the first REFERENCE
  int n1 = 0, n2 = 0, n1_ok = 0, n2_ok = 0;
  for (const Row& r : rows) {
    if (r.t < a1.t_start - 0.05) {
      lo = std::min(lo, r.pdes_kPa);
      hi = std::max(hi, r.pdes_kPa);
    } else if (r.t > a1.t_start + 0.6 && r.t < a2.t_start - 0.05) {
      ++n1;
      EXPECT_NEAR(r.pdes_kPa, 250.0, 1e-6) << r.t;
      n1_ok += std::abs(r.p_kPa - 250.0) < 25.0;
    } else if (r.t > a2.t_start + 0.6) {
      ++n2;
      EXPECT_NEAR(r.pdes_kPa, 480.0, 1e-6) << r.t;
      n2_ok += std::abs(r.p_kPa - 480.0) < 25.0;
    }
  }
  std::printf("sine %.0f..%.0f kPa before; at 250 kPa %d/%d ticks within 25 kPa, at 480 kPa %d/%d\n", lo, hi, n1_ok,
              n1, n2_ok, n2);
  EXPECT_GT(hi - lo, 100.0);  // the file's reference moved; the streamed one holds
  ASSERT_GT(n1, 50);
  ASSERT_GT(n2, 50);
  // Loose (a loaded CI box may stall a tick): 90 % of the ticks settled.
  EXPECT_GE(n1_ok, n1 * 9 / 10);
  EXPECT_GE(n2_ok, n2 * 9 / 10);
  std::filesystem::remove_all(dir);
}

TEST(ReferenceChannelE2E, JointProblemRefusesReferenceAtStartUp) {
  const std::string dir = TempDir();
  const std::string problem = std::string(PNEUMA_SOURCE_DIR) + "/problems/files/joint-1dof-rig.yaml";
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", "udp://127.0.0.1:0", "--reference", "udp://127.0.0.1:0",
                           "--problem", problem},
                          dir + "/mpc.err");
  EXPECT_EQ(Wait(mpc), 2);
  const std::string err = ReadText(dir + "/mpc.err");
  EXPECT_NE(err.find("--reference"), std::string::npos) << err;
  EXPECT_NE(err.find("joint angle"), std::string::npos) << err;
  EXPECT_EQ(err.find("listening"), std::string::npos) << err;
  std::filesystem::remove_all(dir);
}

TEST(ReferenceChannelE2E, ReferenceFollowsTheBindRule) {
  const std::string dir = TempDir();
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", "udp://127.0.0.1:0", "--reference", "udp://0.0.0.0:0",
                           "--problem", "chamber-sine"},
                          dir + "/mpc.err");
  EXPECT_EQ(Wait(mpc), 2);
  EXPECT_NE(ReadText(dir + "/mpc.err").find("--reference"), std::string::npos) << ReadText(dir + "/mpc.err");
  std::filesystem::remove_all(dir);
}


// `pneuma command` against a controller with no run yet: every REFERENCE
// acknowledged with a negative plant time; a bad CSV is refused naming its line.
TEST(ReferenceChannelE2E, CommandCliStreamsAndReportsAcks) {
  const std::string dir = TempDir();
  const std::string reference = "udp://127.0.0.1:" + std::to_string(Port(22));
  const pid_t mpc = Spawn({kPneuma, "mpc", "--listen", "udp://127.0.0.1:0", "--reference", reference, "--problem",
                           "chamber-sine", "--rt-priority", "0"},
                          dir + "/mpc.err");
  ASSERT_TRUE(Said(mpc, dir + "/mpc.err", "mpc: reference channel on")) << ReadText(dir + "/mpc.err");
  const pid_t cmd = Spawn({kPneuma, "command", "--to", reference, "--generator", "jump", "--rate", "20", "--duration",
                           "1", "--summary", dir + "/cmd.json"},
                          dir + "/cmd.err");
  EXPECT_EQ(Wait(cmd), 0) << ReadText(dir + "/cmd.err");
  const auto j = nlohmann::json::parse(ReadText(dir + "/cmd.json"));
  EXPECT_GT(j["acked"].get<int>(), 5);
  EXPECT_LT(j["t_plant_last"].get<double>(), 0.0);  // no run: "negative before any run"
  { std::ofstream(dir + "/bad.csv") << "t,p\n0,2e5\n0.5\n"; }
  const pid_t bad = Spawn({kPneuma, "command", "--to", reference, "--file", dir + "/bad.csv"}, dir + "/bad.err");
  EXPECT_EQ(Wait(bad), 2);
  EXPECT_NE(ReadText(dir + "/bad.err").find("bad.csv:3: expected 2 columns"), std::string::npos)
      << ReadText(dir + "/bad.err");
  kill(mpc, SIGTERM);
  EXPECT_EQ(Wait(mpc), 0);
  std::filesystem::remove_all(dir);
}

}  // namespace
