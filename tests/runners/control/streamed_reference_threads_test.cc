// The reference stream's hand-over under threads (run under ThreadSanitizer
// in the CI's TSan stage): a writer applies REFERENCEs while the planner and
// the reply readers sample; each reader only ever sees a whole target
// (every channel from the same REFERENCE) and never an older one after a
// newer one.
#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "pneuma/runners/control/streamed_reference.h"

namespace pneuma {
namespace {

constexpr int kActuators = 8;
constexpr int kReferences = 3000;

// REFERENCE k: every channel and point at 1e5 + k Pa, from t = 0.
std::unique_ptr<ReferenceMessage> Constant(int k) {
  auto m = std::make_unique<ReferenceMessage>();
  m->header.n_act = kActuators;
  m->t_start = 0.0;
  m->dt = 0.01;
  m->n_points = 4;
  for (int i = 0; i < 4 * kActuators; ++i) m->values[i] = 1e5 + k;
  return m;
}

constexpr double kNewest = 1e5 + kReferences;

// Reads until the newest target arrives, so the check does not depend on how
// the scheduler interleaves the threads (on a loaded 2-core machine the
// writer can finish before a reader first runs).
template <typename View>
void CheckWholeAndMonotone(std::atomic<int>& started, View view, int& seen, bool& ok) {
  started.fetch_add(1, std::memory_order_acq_rel);
  double last = 0;
  while (last != kNewest) {
    const StreamedTarget& t = view();
    if (!t.active()) continue;
    const double v = t.At(0, 0.02);
    for (int c = 1; c < kActuators; ++c)
      if (t.At(c, 0.02) != v) ok = false;  // a torn target
    if (v < last) ok = false;              // an older target after a newer one
    last = v;
    ++seen;
  }
}

TEST(ReferenceStreamThreads, ReadersSeeWholeTargetsInOrder) {
  ReferenceStream stream(kActuators, TorqueMapping{});
  std::atomic<int> started{0};
  int planner_seen = 0, replies_seen = 0;
  bool planner_ok = true, replies_ok = true;
  std::thread planner([&] {
    CheckWholeAndMonotone(started, [&]() -> const StreamedTarget& { return stream.ForPlanner(); }, planner_seen,
                          planner_ok);
  });
  std::thread replies([&] {
    CheckWholeAndMonotone(started, [&]() -> const StreamedTarget& { return stream.ForReplies(); }, replies_seen,
                          replies_ok);
  });
  while (started.load(std::memory_order_acquire) < 2) std::this_thread::yield();  // overlap the readers
  for (int k = 1; k <= kReferences; ++k) {
    const auto m = Constant(k);
    stream.Apply(*m, 0.01 * k, false, 0, 0);
  }
  planner.join();
  replies.join();
  EXPECT_TRUE(planner_ok);
  EXPECT_TRUE(replies_ok);
  EXPECT_GT(planner_seen, 0);  // each reader ended on the newest target
  EXPECT_GT(replies_seen, 0);
}

}  // namespace
}  // namespace pneuma
