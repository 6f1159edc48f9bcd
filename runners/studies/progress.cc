#include "pneuma/runners/studies/progress.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <numeric>

namespace pneuma {

double WeightedEtaSeconds(double elapsed_s, double done_cost, double remaining_cost) {
  if (!(done_cost > 0) || !(elapsed_s >= 0)) return 0;
  return elapsed_s * std::max(0.0, remaining_cost) / done_cost;
}

Progress::Progress(std::string label, std::vector<double> expected_cost, bool enabled)
    // Only a terminal gets progress: a log or a pipe gets the results and the summary, nothing extra.
    : label_(std::move(label)),
      cost_(std::move(expected_cost)),
      total_(static_cast<int>(cost_.size())),
      total_cost_(std::accumulate(cost_.begin(), cost_.end(), 0.0)),
      tty_(::isatty(2) == 1),
      enabled_(enabled && total_ > 0 && tty_),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

void Progress::Tick(std::size_t i) {
  std::lock_guard<std::mutex> lock(mu_);
  ++done_;
  if (i < cost_.size()) done_cost_ += cost_[i];
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_print_).count();
  if (enabled_ && since > 0.1) {  // redrawn in place at most 10 times a second
    last_print_ = now;
    Print(false);
  }
}

void Progress::Finish() {
  std::lock_guard<std::mutex> lock(mu_);
  if (enabled_) Print(true);
}

void Progress::Print(bool final_line) {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const double rate = elapsed > 0 ? done_ / elapsed : 0;
  const double eta = WeightedEtaSeconds(elapsed, done_cost_, total_cost_ - done_cost_);
  const int width = 30, filled = total_ ? width * done_ / total_ : width;
  fmt::print(stderr, "\r{} [{}{}] {}/{} {:.1f}/s ETA {:.0f} s ", label_, std::string(filled, '#'),
             std::string(width - filled, '.'), done_, total_, rate, eta);
  if (final_line) fmt::print(stderr, "\n");
}

}  // namespace pneuma
