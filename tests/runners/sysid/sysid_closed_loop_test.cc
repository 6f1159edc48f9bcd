// Closed loop (the MPC runner, runners/mpc/): plans with the fitted parametric
// model track the identified plant at least as well as plans with the default
// constants.
// - Against the thin-plate model with the identified valve (a_max +20 %,
//   k -15 %, u0 +0.05 V), logs from the recovery tests' simulator. Measured
//   (tracking RMSE, fitted vs defaults): chamber-sine 0.82 vs 1.08 kPa,
//   chamber-random 0.80 vs 0.99 kPa, chamber-steps 9.47 vs 9.42 kPa (the
//   steps' RMSE is the reference jumps themselves, which no model removes).
//   Asserted: within 2 % of the defaults everywhere, 10 % better on the sine.
// - End to end on the simulated rig with that valve (spool lag, tube, sensor
//   noise, sagging compressor): `excite` through the rig's UDP driver, `sysid`
//   on its logs, then the MPC on the rig (another seed). Measured: sine 2.28
//   vs 2.46 kPa, random 2.48 vs 2.56 kPa, steps 19.48 vs 19.19 kPa. Asserted:
//   no worse on sine and random, within 3 % on the steps (a tie: the jumps).
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <thread>

#include "pneuma/hardware/rig/rig_process.h"
#include "pneuma/hardware/protocol/udp.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/control/closed_loop.h"
#include "pneuma/runners/control/mpc_controller.h"
#include "pneuma/runners/control/rig_plant.h"
#include "pneuma/runners/loops/excite.h"
#include "pneuma/runners/sysid/fit_parametric.h"
#include "pneuma/solvers/registry.h"
#include "tests/runners/sysid/sysid_test_support.h"

namespace pneuma::sysid {
namespace {

ClosedLoopMetrics Track(const ParametricParams& model, const std::string& base, Plant& plant) {
  ProblemConfig cfg = ShippedProblemConfig(base);
  cfg.parametric = model;
  MpcController mpc(cfg, MakeSolver("boxddp"), MpcSettings{});
  ClosedLoopOptions o;
  o.duration_s = 3.0;
  o.latency = LatencyModel::Parse("0");  // deterministic: no wall-clock in the loop
  return RunClosedLoop(mpc, plant, o);
}

ClosedLoopMetrics TrackModelPlant(const ParametricParams& model, const std::string& base) {
  ProblemConfig plant_cfg = ShippedProblemConfig("chamber-thinplate");
  plant_cfg.thinplate.valve = test_support::TrueValve();
  plant_cfg.reference = ShippedProblemConfig(base).reference;
  auto plant = MakeModelPlant(plant_cfg);
  return Track(model, base, *plant);
}

TEST(SysidClosedLoop, FittedModelTracksTheIdentifiedThinPlateAtLeastAsWell) {
  const std::vector<SysidLog> logs = {test_support::SimulateExperiment(ExcitationKind::kSweep, 2, "sweep.csv"),
                                      test_support::SimulateExperiment(ExcitationKind::kRandom, 3, "random.csv")};
  const ParametricFit fit = FitParametric(PrepareFitLogs(logs, {}, 0.3));
  for (const char* base : {"chamber-sine", "chamber-steps", "chamber-random"}) {
    const ClosedLoopMetrics fitted = TrackModelPlant(fit.params, base), defaults = TrackModelPlant(ParametricParams{}, base);
    std::printf("%s, thin-plate plant with the identified valve: MPC rmse %.3f kPa fitted, %.3f kPa defaults\n", base,
                fitted.rmse_kPa, defaults.rmse_kPa);
    EXPECT_LE(fitted.rmse_kPa, 1.02 * defaults.rmse_kPa) << base;
    if (std::string(base) == "chamber-sine") {
      EXPECT_LT(fitted.rmse_kPa, 0.9 * defaults.rmse_kPa);
    }
  }
}

RigConfig IdentifiedRig(std::uint64_t seed) {
  RigConfig rc;
  rc.mode = RigMode::kChamber;
  rc.n_act = 1;
  rc.seed = seed;
  rc.valve = test_support::TrueValve();
  return rc;
}

/// One excite run through the rig's UDP driver (lockstep); returns the log.
SysidLog ExciteThroughRig(ExcitationKind kind, const std::string& out, std::uint64_t seed) {
  ExciteOptions o;
  o.plan.kind = kind;
  o.plan.seed = seed;
  o.out = out;
  o.quiet = true;
  ExciteController controller(o);
  std::atomic<bool> stop{false};
  RigOptions r;
  r.controller = FormatUdpUrl(controller.local_address());
  r.config = IdentifiedRig(seed);
  r.lockstep = true;
  r.duration_s = 1e6;
  r.tick_timeout_s = 0.05;
  r.hello_interval_s = 0.05;
  r.install_signal_handlers = false;
  r.stop = &stop;
  r.quiet = true;
  std::thread rig([&] { RunRig(r); });
  try {
    controller.Run();
  } catch (...) {
    stop = true;
    rig.join();
    throw;
  }
  stop = true;
  rig.join();
  return ReadLogCsv(out);
}

TEST(SysidClosedLoop, EndToEndOnTheSimulatedRig) {
  test_support::TempDir dir("sysid_closed_rig");
  const std::vector<SysidLog> logs = {ExciteThroughRig(ExcitationKind::kSweep, dir.File("sweep.csv"), 2),
                                      ExciteThroughRig(ExcitationKind::kRandom, dir.File("random.csv"), 3)};
  const ParametricFit fit = FitParametric(PrepareFitLogs(logs, {}, 0.3));
  for (const char* base : {"chamber-sine", "chamber-steps", "chamber-random"}) {
    auto rig_f = MakeRigPlant(IdentifiedRig(9)), rig_d = MakeRigPlant(IdentifiedRig(9));
    const ClosedLoopMetrics fitted = Track(fit.params, base, *rig_f), defaults = Track(ParametricParams{}, base, *rig_d);
    std::printf("%s, simulated rig with the identified valve: MPC rmse %.3f kPa fitted, %.3f kPa defaults\n", base,
                fitted.rmse_kPa, defaults.rmse_kPa);
    if (std::string(base) == "chamber-steps") {
      EXPECT_LE(fitted.rmse_kPa, 1.03 * defaults.rmse_kPa);  // the jumps dominate: a tie
    } else {
      EXPECT_LE(fitted.rmse_kPa, defaults.rmse_kPa) << base;
    }
  }
}

}  // namespace
}  // namespace pneuma::sysid
