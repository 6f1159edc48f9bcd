#pragma once
// Where the MPC controller meets online model adaptation (docs/adaptation.md):
// the reply path pushes every answered sample into a single-producer,
// single-consumer ring (never blocks: a full ring drops the row and counts
// it); the adaptation thread publishes per-actuator parametric constants
// through a triple buffer that the planner reads at the start of an update.
// Everything is sized once at construction; neither side allocates.
#include <array>
#include <atomic>
#include <cstdint>
#include <vector>

#include "pneuma/models/parametric.h"
#include "pneuma/runners/control/plant_sample.h"
#include "pneuma/runners/control/triple_buffer.h"

namespace pneuma {

/// One answered tick of one run, as identification wants it: the command
/// applied from t until the next sample (u), what the STATE carried, and the
/// target the controller tracked (for the revert rail's tracking error).
struct AdaptSample {
  double t = 0;  ///< plant time [s]
  int n_act = 0;
  double p_c = 0, p_r = 0;  ///< [Pa]
  uint64_t bad_mask = 0;
  std::array<double, kMaxActuators> u{}, p{}, v{}, v_dot{}, p_des{};  ///< [V], [Pa], [m^3], [m^3/s], [Pa]
};

/// The planner's constants, one set per actuator; version counts swaps.
struct AdaptedConstants {
  int n_act = 0;
  uint64_t version = 0;
  std::array<ParametricParams, kMaxActuators> c{};
};

class AdaptationChannel {
 public:
  /// capacity: rows the ring holds (the consumer drains it far more often).
  explicit AdaptationChannel(int capacity = 2048) : ring_(static_cast<size_t>(capacity)) {}

  /// Producer (the reply path). False (and counted) when the ring is full.
  bool Push(const PlantSample& s, const double* u, const double* p_des) {
    const uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_.load(std::memory_order_acquire) >= ring_.size()) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    AdaptSample& r = ring_[head % ring_.size()];
    r.t = s.t;
    r.n_act = s.n_act;
    r.p_c = s.p_c;
    r.p_r = s.p_r;
    r.bad_mask = s.bad_mask;
    for (int a = 0; a < s.n_act; ++a) {
      r.u[a] = u[a];
      r.p[a] = s.p[a];
      r.v[a] = s.v[a];
      r.v_dot[a] = s.v_dot[a];
      r.p_des[a] = p_des[a];
    }
    head_.store(head + 1, std::memory_order_release);
    return true;
  }
  /// Consumer (the adaptation thread): the next row, or false when empty.
  bool Pop(AdaptSample& out) {
    const uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return false;
    out = ring_[tail % ring_.size()];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }
  uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

  /// Writer: the adaptation thread. Reader: the planner (one thread).
  TripleBuffer<AdaptedConstants>& constants() { return constants_; }

 private:
  std::vector<AdaptSample> ring_;
  std::atomic<uint64_t> head_{0}, tail_{0}, dropped_{0};
  TripleBuffer<AdaptedConstants> constants_;
};

}  // namespace pneuma
