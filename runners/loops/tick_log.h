#pragma once
// The per-tick JSONL log of `pneuma mpc`, written while the run goes on:
// the reply path pushes fixed-size rows into a ring sized once; a writer
// thread formats them, appends them to LOG.partial and flushes it every
// second (so `tail -f LOG.partial` follows the run); Commit moves the file to
// LOG (common/output_file.h). Memory stays bounded for any run length.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "pneuma/common/output_file.h"

namespace pneuma {

/// One answered STATE: the fixed fields of a log row.
struct TickRecord {
  uint32_t seq;
  uint16_t flags;
  float t, reply_us, policy_age_ms, plan_ms;
  uint32_t iterations;
  uint64_t received_ns;  // steady clock (CLOCK_MONOTONIC): lines the log up with other processes
};

/// A row's per-actuator and per-joint values (kPa, V, rad).
struct TickValues {
  const double* p_Pa;
  const double* u;
  const double* pdes_Pa;  // NaN where the problem tracks an angle
  const double* th;
  const double* th_des;
};

class TickLog {
 public:
  /// Opens PATH.partial (throws std::runtime_error naming the path) and
  /// starts the writer. ring_rows: rows that may wait for the writer.
  TickLog(const std::string& path, bool force, int n_act, int n_joints, std::size_t ring_rows,
          double flush_period_s = 1.0);
  ~TickLog();  ///< not committed: the writer stops and the partial file is removed
  TickLog(const TickLog&) = delete;
  TickLog& operator=(const TickLog&) = delete;

  /// Reply path: copies the row into the ring; never blocks or allocates.
  /// A full ring (the writer stalled for ring_rows ticks) drops the row and
  /// counts it.
  void Push(const TickRecord& r, const TickValues& v) noexcept;
  /// Stops the writer, writes what is left and moves the log into place.
  /// Throws std::runtime_error naming the path and the reason.
  void Commit();

  uint64_t rows_written() const { return written_; }
  uint64_t rows_dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  void WriterLoop();
  void Drain();  // writer side: formats and writes every published row
  void StopWriter();

  OutputFile file_;
  const std::size_t n_, nj_, capacity_;
  const double flush_period_s_;
  std::vector<TickRecord> records_;
  std::vector<float> values_;  // per row: p, u, pdes (n each), th, thdes (nj each)
  std::atomic<uint64_t> head_{0}, tail_{0}, dropped_{0};
  uint64_t written_ = 0;
  std::string line_;  // writer's scratch
  std::mutex m_;
  std::condition_variable cv_;
  bool stop_ = false;
  std::thread writer_;
};

}  // namespace pneuma
