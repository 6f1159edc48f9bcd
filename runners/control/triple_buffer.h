#pragma once
// Lock-free triple buffer: one writer publishes, one reader takes the newest.
// Neither side ever blocks or waits on the other (policies planner -> reply
// path, samples reply path -> planner).
#include <atomic>
#include <cstdint>

namespace pneuma {

template <class T>
class TripleBuffer {
 public:
  /// Applies f to every slot (sizing them once, before use).
  template <class F>
  void ForEach(F&& f) {
    for (auto& s : slots_) f(s);
  }
  /// Writer: fill this slot, then Publish().
  T& WriteSlot() { return slots_[write_]; }
  void Publish() { write_ = latest_.exchange(write_ | kFresh, std::memory_order_acq_rel) & kIndex; }
  /// Reader: true when something newer than the last Read() was published.
  bool HasFresh() const { return (latest_.load(std::memory_order_acquire) & kFresh) != 0; }
  /// Reader: the newest published slot (valid until the reader's next Read()).
  const T& Read() {
    if (HasFresh()) read_ = latest_.exchange(read_, std::memory_order_acq_rel) & kIndex;
    return slots_[read_];
  }

 private:
  static constexpr uint32_t kFresh = 4, kIndex = 3;
  T slots_[3]{};  // value-initialized: a reader before the first publish sees T{}
  std::atomic<uint32_t> latest_{1};
  uint32_t write_ = 0;  // writer-owned
  uint32_t read_ = 2;   // reader-owned
};

}  // namespace pneuma
