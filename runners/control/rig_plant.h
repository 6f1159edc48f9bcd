#pragma once
// The simulated rig as a Plant, through the lockstep in-process driver (the
// driver-side protocol rules apply: clamping, held commands, watchdog).
#include <memory>

#include "pneuma/hardware/sim/in_process_driver.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/runners/control/plant.h"

namespace pneuma {

/// Per-actuator validity of a STATE as the protocol defines it (valid = 0,
/// non-finite fields, p <= 0 or v <= 0; every actuator when p_c or p_r is bad).
uint64_t BadSensorMask(const StateMessage& s, int n_act);

std::unique_ptr<Plant> MakeRigPlant(const RigConfig& config);

}  // namespace pneuma
