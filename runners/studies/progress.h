#pragma once
// Progress on stderr: a live bar on a terminal, nothing when stderr is not one.
#include <chrono>
#include <mutex>
#include <string>

namespace pneuma {

class Progress {
 public:
  Progress(std::string label, int total, bool enabled = true);
  /// One more entry done (thread-safe).
  void Tick();
  void Finish();

 private:
  void Print(bool final_line);
  std::string label_;
  int total_, done_ = 0;
  bool tty_, enabled_;
  std::chrono::steady_clock::time_point start_, last_print_;
  std::mutex mu_;
};

}  // namespace pneuma
