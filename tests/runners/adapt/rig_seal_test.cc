// The rig's chamber seal leak (chamber.a_seal), which `pneuma experiment
// adapt` uses to make the plant unlike the planning model: parsed, checked,
// and it drains a closed chamber that stays sealed without it.
#include <gtest/gtest.h>

#include <cmath>

#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/runners/control/rig_plant.h"

namespace pneuma {
namespace {

TEST(RigChamberSeal, ParsedAndChecked) {
  const RigConfig c = ParseRigConfig("mode: chamber\nn_act: 1\nchamber: {a_seal: 1.0e-8}\n");
  EXPECT_DOUBLE_EQ(c.chamber_a_seal, 1e-8);
  EXPECT_DOUBLE_EQ(ParseRigConfig("mode: chamber\nn_act: 1\n").chamber_a_seal, 0.0);
  EXPECT_THROW(ParseRigConfig("mode: chamber\nn_act: 1\nchamber: {a_seal: -1}\n"), std::invalid_argument);
}

// Pressure after 0.5 s with the valve held near its closed centre, from a
// charged chamber: the leak lets it fall toward the room pressure.
double PressureAfterHold(double a_seal) {
  RigConfig rc;
  rc.mode = RigMode::kChamber;
  rc.n_act = 1;
  rc.chamber_a_seal = a_seal;
  rc.WithoutNoise();
  auto plant = MakeRigPlant(rc);
  PlantSample s;
  double u = 2.0;
  for (int k = 0; k < 100; ++k) plant->Apply(&u);  // charge
  u = rc.valve.u0 - 0.4;  // both ports nearly closed (hardware/sim: Gompertz opening around u0)
  for (int k = 0; k < 100; ++k) plant->Apply(&u);
  plant->Sample(s);
  return s.p[0];
}

TEST(RigChamberSeal, ALeakDrainsTheChamber) {
  const double sealed = PressureAfterHold(0.0), leaking = PressureAfterHold(1e-8);
  EXPECT_TRUE(std::isfinite(sealed) && std::isfinite(leaking));
  EXPECT_LT(leaking, sealed - 1e3) << "sealed " << sealed << " Pa, leaking " << leaking << " Pa";
}

}  // namespace
}  // namespace pneuma
