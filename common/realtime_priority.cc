#include "pneuma/common/realtime_priority.h"

#include <pthread.h>
#include <sched.h>

#include <cstring>

#include "fmt/format.h"

namespace pneuma {

std::string RaiseThreadToRealtime(int priority) {
  if (priority == 0) return {};
  if (priority < 1 || priority > 99) return fmt::format("real-time priority {} is outside 1..99", priority);
  sched_param param{};
  param.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param);
  if (rc != 0) return fmt::format("SCHED_FIFO {} refused: {}", priority, std::strerror(rc));
  return {};
}

std::string ThreadSchedulingName() {
  int policy = 0;
  sched_param param{};
  if (pthread_getschedparam(pthread_self(), &policy, &param) != 0) return "unknown";
  switch (policy) {
    case SCHED_FIFO: return fmt::format("SCHED_FIFO {}", param.sched_priority);
    case SCHED_RR: return fmt::format("SCHED_RR {}", param.sched_priority);
    case SCHED_OTHER: return "SCHED_OTHER";
    default: return fmt::format("policy {}", policy);
  }
}

}  // namespace pneuma
