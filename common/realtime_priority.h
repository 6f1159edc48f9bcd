#pragma once
// Real-time scheduling for the controller's reply path. On a machine whose
// cores are busy (the planner on one, a plant or other jobs on the rest) a
// SCHED_OTHER reply thread waits for a time slice after its STATE arrives
// (the figures are in docs/lab-notes.md). The planner
// thread keeps the normal policy (it is started before the reply thread is
// raised, so it does not inherit the real-time class).
#include <string>

namespace pneuma {

/// Gives the calling thread SCHED_FIFO at priority 1..99; 0 leaves it as is.
/// Returns "" on success, otherwise why not (e.g. no CAP_SYS_NICE): the
/// caller reports it and runs on at the normal policy.
std::string RaiseThreadToRealtime(int priority);

/// "SCHED_FIFO 20", "SCHED_OTHER", ...: the calling thread's policy.
std::string ThreadSchedulingName();

}  // namespace pneuma
