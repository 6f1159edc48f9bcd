#pragma once
// Sparse triplet matrices for Ipopt built by one walk over the nonzeros.
// The same walk runs twice: once in structure mode (records (row, col),
// merges duplicates into slots; cold path, allocates) and then in value mode
// on every evaluation (replays the recorded slots in order, accumulating;
// no allocation). The walk must visit the same entries in the same order in
// both modes; entries with a negative row or column (fixed variables) are
// skipped identically in both.
#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace pneuma::ipopt {

class TripletSink {
 public:
  /// Structure mode. lower_triangle: keep only entries with row >= col (the
  /// caller adds full symmetric blocks, so each off-diagonal pair counts once).
  void BeginStructure(bool lower_triangle);
  /// Value mode into values[0..nnz()), zeroed first.
  void BeginValues(double* values);
  /// Ends either mode; in structure mode freezes the slot table.
  void End();

  bool numeric() const { return values_ != nullptr; }
  void Add(int row, int col, double v) {
    if (row < 0 || col < 0 || (lower_ && col > row)) return;
    if (values_) {
      if (cursor_ < slot_of_entry_.size()) values_[slot_of_entry_[cursor_]] += v;
      ++cursor_;  // an overrun is reported by consistent(), never written
    } else {
      Register(row, col);
    }
  }

  int nnz() const { return static_cast<int>(rows_.size()); }
  const std::vector<int>& rows() const { return rows_; }
  const std::vector<int>& cols() const { return cols_; }
  /// True when the last value walk visited exactly the structure's entries.
  bool consistent() const { return consistent_; }

 private:
  void Register(int row, int col);

  bool lower_ = false;
  double* values_ = nullptr;
  std::size_t cursor_ = 0;
  bool consistent_ = true;
  std::vector<int> rows_, cols_;          // unique entries (slots)
  std::vector<int> slot_of_entry_;        // walk order -> slot
  std::unordered_map<int64_t, int> index_;  // structure mode only
};

}  // namespace pneuma::ipopt
