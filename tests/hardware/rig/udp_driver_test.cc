// The Driver interface over UDP: a controller loop written against Driver
// alone runs the rig process (in lockstep, in a thread) to the end, every
// tick served.
#include <gtest/gtest.h>

#include <atomic>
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
