#include "pneuma/runners/loops/tick_log.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <stdexcept>

namespace pneuma {

TickLog::TickLog(const std::string& path, bool force, int n_act, int n_joints, std::size_t ring_rows,
                 double flush_period_s)
    : file_(path, force, WhileWriting::kTailable),
      n_(static_cast<std::size_t>(n_act)),
      nj_(static_cast<std::size_t>(n_joints)),
      capacity_(std::max<std::size_t>(ring_rows, 16)),
      flush_period_s_(flush_period_s),
      records_(capacity_),
      values_(capacity_ * (3 * n_ + 2 * nj_)) {
  writer_ = std::thread([this] { WriterLoop(); });
}

TickLog::~TickLog() { StopWriter(); }

void TickLog::Push(const TickRecord& r, const TickValues& v) noexcept {
  const uint64_t head = head_.load(std::memory_order_relaxed);
  if (head - tail_.load(std::memory_order_acquire) >= capacity_) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::size_t slot = head % capacity_;
  records_[slot] = r;
  float* out = values_.data() + slot * (3 * n_ + 2 * nj_);
  for (std::size_t i = 0; i < n_; ++i) {
    out[i] = static_cast<float>(v.p_Pa[i] * 1e-3);
    out[n_ + i] = static_cast<float>(v.u[i]);
    out[2 * n_ + i] = static_cast<float>(v.pdes_Pa[i] * 1e-3);
  }
  for (std::size_t j = 0; j < nj_; ++j) {
    out[3 * n_ + j] = static_cast<float>(v.th[j]);
    out[3 * n_ + nj_ + j] = static_cast<float>(v.th_des[j]);
  }
  head_.store(head + 1, std::memory_order_release);
}

void TickLog::WriterLoop() {
  const auto period = std::chrono::duration<double>(flush_period_s_);
  std::unique_lock<std::mutex> lock(m_);
  while (!stop_) {
    cv_.wait_for(lock, period, [this] { return stop_; });
    lock.unlock();
    Drain();
    file_.Flush();  // a failure is sticky: Commit reports it
    lock.lock();
  }
}

void TickLog::Drain() {
  const uint64_t head = head_.load(std::memory_order_acquire);
  uint64_t tail = tail_.load(std::memory_order_relaxed);
  for (; tail < head; ++tail) {
    const std::size_t slot = tail % capacity_;
    const TickRecord& tr = records_[slot];
    const float* v = values_.data() + slot * (3 * n_ + 2 * nj_);
    nlohmann::json j = {{"seq", tr.seq},           {"t", tr.t},
                        {"reply_us", tr.reply_us}, {"policy_age_ms", tr.policy_age_ms},
                        {"plan_ms", tr.plan_ms},   {"iterations", tr.iterations},
                        {"flags", tr.flags},       {"mono_ns", tr.received_ns}};
    j["p_kPa"] = std::vector<float>(v, v + n_);
    j["u"] = std::vector<float>(v + n_, v + 2 * n_);
    j["pdes_kPa"] = std::vector<float>(v + 2 * n_, v + 3 * n_);  // NaN (null) where the problem tracks an angle
    if (nj_ > 0) {
      j["th_rad"] = std::vector<float>(v + 3 * n_, v + 3 * n_ + nj_);
      j["thdes_rad"] = std::vector<float>(v + 3 * n_ + nj_, v + 3 * n_ + 2 * nj_);
    }
    line_ = j.dump();
    line_ += '\n';
    file_.TryWrite(line_.data(), line_.size());
    ++written_;
    tail_.store(tail + 1, std::memory_order_release);  // the slot may be reused now
  }
}

void TickLog::StopWriter() {
  if (!writer_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(m_);
    stop_ = true;
  }
  cv_.notify_one();
  writer_.join();
}

void TickLog::Commit() {
  StopWriter();
  Drain();
  file_.Commit();
}

}  // namespace pneuma
