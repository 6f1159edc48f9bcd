#include "pneuma/runners/studies/progress.h"

#include <fmt/format.h>
#include <unistd.h>

namespace pneuma {

Progress::Progress(std::string label, int total, bool enabled)
    // Only a terminal gets progress: a log or a pipe gets the results and the summary, nothing extra.
    : label_(std::move(label)), total_(total), tty_(::isatty(2) == 1), enabled_(enabled && total > 0 && tty_),
      start_(std::chrono::steady_clock::now()), last_print_(start_) {}

void Progress::Tick() {
  std::lock_guard<std::mutex> lock(mu_);
  ++done_;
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
  const double eta = rate > 0 ? (total_ - done_) / rate : 0;
  const int width = 30, filled = total_ ? width * done_ / total_ : width;
  fmt::print(stderr, "\r{} [{}{}] {}/{} {:.1f}/s ETA {:.0f} s ", label_, std::string(filled, '#'),
             std::string(width - filled, '.'), done_, total_, rate, eta);
  if (final_line) fmt::print(stderr, "\n");
}

}  // namespace pneuma
