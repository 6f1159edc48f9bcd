#pragma once
// The one SIGINT / SIGTERM handling of the long-running commands (rig,
// relay, mpc): while a StopSignals is alive, either signal records itself
// instead of ending the process, so the loop finishes its tick, vents and
// writes its summary. No SA_RESTART: a blocking sleep or recv returns early
// (EINTR) and the loop sees the request at once. The destructor restores the
// previous handlers.
#include <atomic>
#include <csignal>

namespace pneuma {

class StopSignals {
 public:
  /// install = false: a no-op (tests that run several loops in one process).
  explicit StopSignals(bool install = true);
  ~StopSignals();
  StopSignals(const StopSignals&) = delete;
  StopSignals& operator=(const StopSignals&) = delete;

  /// The last signal received since the newest StopSignals was installed (0: none).
  static int received();
  /// True once a signal was received: for loops that poll an atomic<bool> stop flag.
  static std::atomic<bool>* flag();

 private:
  bool installed_;
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

}  // namespace pneuma
