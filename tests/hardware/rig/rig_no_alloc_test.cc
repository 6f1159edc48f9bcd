// The rig's tick loop does not allocate: the plant step (CVODES + KLU
// included), the in-process driver, the CSV log, and RunRig's loop over UDP.
//
// Counts C allocations by interposing malloc / calloc / realloc in this test
// binary (glibc forwards to __libc_*); per thread, so a peer thread's
// allocations do not count. The global operator new of no_alloc_test.cc
// calls malloc, so C++ allocations are seen too. Off under sanitizers, which
// own malloc.
#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <thread>
#include <vector>

#include "pneuma/hardware/sim/in_process_driver.h"
#include "pneuma/hardware/sim/rig_log.h"
#include "pneuma/hardware/rig/rig_process.h"
#include "pneuma/hardware/sim/sim_rig.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/hardware/protocol/wire_protocol.h"

#if defined(__GLIBC__) && !defined(__SANITIZE_ADDRESS__) && !defined(__SANITIZE_THREAD__)
#define PNEUMA_RIG_COUNT_MALLOC 1
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
}
namespace {
thread_local bool t_counting = false;
thread_local long t_allocations = 0;
}  // namespace
extern "C" void* malloc(std::size_t size) noexcept {
  if (t_counting) ++t_allocations;
  return __libc_malloc(size);
}
extern "C" void* calloc(std::size_t n, std::size_t size) noexcept {
  if (t_counting) ++t_allocations;
  return __libc_calloc(n, size);
}
extern "C" void* realloc(void* p, std::size_t size) noexcept {
  if (t_counting) ++t_allocations;
  return __libc_realloc(p, size);
}
#endif

namespace pneuma {
namespace {

#ifdef PNEUMA_RIG_COUNT_MALLOC
struct Counting {
  Counting() {
    t_allocations = 0;
    t_counting = true;
  }
  ~Counting() { t_counting = false; }
  long count() const { return t_allocations; }
};

TEST(RigNoAlloc, CountingSeesAllocations) {
  Counting c;
  void* p = std::malloc(64);
  std::free(p);
  auto* q = new std::vector<int>(10);
  delete q;
  EXPECT_GE(c.count(), 3);
}

TEST(RigNoAlloc, PlantStepDoesNotAllocate) {
  for (RigIntegrator integrator : {RigIntegrator::kCvodes, RigIntegrator::kRk4}) {
    RigConfig config;  // 40 muscles, every noise source on
    config.integrator = integrator;
    config.rk4_substeps = 50;
    config.disturbance_std = 0.01;
    config.stale_probability = 0.01;
    SimRig rig(config);
    std::vector<double> u(config.n_act);
    for (int k = 0; k < 3; ++k) rig.Advance(u.data());  // warm up (KLU's symbolic analysis)
    long allocations = 0;
    {
      Counting c;
      for (int k = 0; k < 200; ++k) {
        for (int i = 0; i < config.n_act; ++i) u[i] = (k % 40 < 20 ? 2.0 : -0.2) * std::sin(0.1 * k + i);
        rig.Advance(u.data(), 0.001 * (k % 5));
      }
      allocations = c.count();
    }
    EXPECT_EQ(allocations, 0) << RigIntegratorName(integrator);
    EXPECT_TRUE(rig.healthy());
  }
}

TEST(RigNoAlloc, DriverLogAndEncodeDoNotAllocate) {
  RigConfig config;
  config.n_act = 8;
  InProcessDriver driver(config);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("pneuma_rig_noalloc_" + std::to_string(::getpid()));
  RigLog log(dir.string(), config.n_act);
  std::vector<double> u(config.n_act, 0.1);
  StateSnapshot s;
  std::uint8_t out[kMaxDatagramSize];
  driver.WriteCommands(u.data(), config.n_act);
  long allocations = 0;
  {
    Counting c;
    for (int k = 0; k < 300; ++k) {
      driver.ReadState(s);
      EncodeState(s, out, sizeof out);
      log.Append(static_cast<double>(s.header.t_ns) / 1e9, u.data(), driver.plant().sensors());
      if (k % 7 == 3) driver.SkipTick();
      else driver.WriteCommands(u.data(), config.n_act);
    }
    allocations = c.count();
  }
  EXPECT_EQ(allocations, 0);
  std::filesystem::remove_all(dir);
}

// RunRig allocates while it sets up, never per tick: two runs that differ
// only in their length allocate the same amount.
long RigThreadAllocations(std::int64_t ticks) {
  UdpSocket controller(PeerAddress{kLoopbackIp, 0});
  RigOptions o;
  o.controller = FormatUdpUrl(controller.local_address());
  o.config.n_act = 4;
  o.config.WithoutNoise();
  o.lockstep = true;
  o.ticks = ticks;
  o.tick_timeout_s = 0.05;
  o.install_signal_handlers = false;
  o.quiet = true;
  o.log_dir = (std::filesystem::temp_directory_path() / ("pneuma_rig_noalloc_run_" + std::to_string(::getpid())))
                  .string();
  std::atomic<bool> done{false};
  long allocations = -1;
  std::thread rig([&] {
    t_allocations = 0;
    t_counting = true;
    RunRig(o);
    t_counting = false;
    allocations = t_allocations;
    done.store(true);
  });
  std::uint8_t in[kMaxDatagramSize], out[kMaxDatagramSize];
  int states = 0;
  while (!done.load()) {
    const UdpRecvResult r = controller.RecvFrom(in, sizeof in, 20000);
    if (r.status != UdpStatus::kOk) continue;
    Header h;
    if (DecodeHeader(in, r.size, &h) != DecodeResult::kOk) continue;
    if (h.type == MessageType::kHello) {
      HelloMessage reply;
      reply.header = h;
      reply.rate_hz = 200;
      controller.SendTo(out, EncodeHello(reply, out, sizeof out), r.from);
    } else if (h.type == MessageType::kState) {
      ++states;
      if (states % 9 == 4) continue;  // a missed tick now and then
      CommandMessage cmd;
      cmd.header.seq = h.seq;
      cmd.header.n_act = h.n_act;
      for (int i = 0; i < h.n_act; ++i) cmd.u[i] = 0.3 * std::sin(0.1 * states + i);
      controller.SendTo(out, EncodeCommand(cmd, out, sizeof out), r.from);
      const std::uint8_t junk[12] = {1, 2, 3};
      controller.SendTo(junk, sizeof junk, r.from);
    }
  }
  rig.join();
  std::filesystem::remove_all(o.log_dir);
  return allocations;
}

TEST(RigNoAlloc, RunRigTickLoopDoesNotAllocate) {
  const long short_run = RigThreadAllocations(20);
  const long long_run = RigThreadAllocations(220);
  std::printf("[ figures  ] RunRig allocations on the rig thread: %ld (20 ticks), %ld (220 ticks)\n", short_run,
              long_run);
  EXPECT_GT(short_run, 0);  // the setup does allocate
  EXPECT_EQ(long_run, short_run);
}
#endif

}  // namespace
}  // namespace pneuma
