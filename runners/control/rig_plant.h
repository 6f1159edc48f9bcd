#pragma once
// The simulated rig as a Plant, through the lockstep in-process driver (the
// driver-side protocol rules apply: clamping, held commands, watchdog).
#include <memory>

#include "pneuma/hardware/sim/in_process_driver.h"
#include "pneuma/hardware/sim/rig_config.h"
#include "pneuma/runners/control/plant.h"

namespace pneuma {

std::unique_ptr<Plant> MakeRigPlant(const RigConfig& config);

}  // namespace pneuma
