#pragma once
// Progress on stderr: a live bar on a terminal, nothing when stderr is not one.
// The ETA weighs the entries left by their expected cost (expected_cost.h):
// the wall time so far per unit of expected cost done, times the units left.
#include <chrono>
#include <mutex>
#include <string>
#include <vector>

namespace pneuma {

/// Seconds left: elapsed_s per unit of done_cost, times remaining_cost
/// (0 before anything is done).
double WeightedEtaSeconds(double elapsed_s, double done_cost, double remaining_cost);

class Progress {
 public:
  /// One entry per element of expected_cost (relative units; all 1: a count).
  Progress(std::string label, std::vector<double> expected_cost, bool enabled = true);
  /// Entry i is done (thread-safe).
  void Tick(std::size_t i);
  void Finish();

 private:
  void Print(bool final_line);
  std::string label_;
  std::vector<double> cost_;
  int total_, done_ = 0;
  double done_cost_ = 0, total_cost_ = 0;
  bool tty_, enabled_;
  std::chrono::steady_clock::time_point start_, last_print_;
  std::mutex mu_;
};

}  // namespace pneuma
