#pragma once
// A persistent pool that runs f(i) for i in [0, n). Workers take the next
// index as they come free (blocks differ in their iteration counts, a static
// split left one thread idle at the end); f(i) must depend on i only (each
// block has its own solver), so results never depend on timing.
#include <atomic>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace pneuma {

class BlockPool {
 public:
  explicit BlockPool(int threads);  ///< threads >= 1; the caller's thread is worker 0
  ~BlockPool();
  BlockPool(const BlockPool&) = delete;
  BlockPool& operator=(const BlockPool&) = delete;

  int threads() const { return threads_; }
  /// Runs f(0..n-1) and returns when all are done. f must not throw.
  void Run(int n, const std::function<void(int)>& f);

 private:
  void Worker();
  void Drain();  ///< runs f(next++) until none is left
  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  const std::function<void(int)>* task_ = nullptr;
  int n_ = 0;
  std::atomic<int> next_{0};
  long generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
};

}  // namespace pneuma
