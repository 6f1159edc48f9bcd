#include "pneuma/solvers/ipopt/triplet_sink.h"

#include <algorithm>

namespace pneuma::ipopt {

void TripletSink::BeginStructure(bool lower_triangle) {
  lower_ = lower_triangle;
  values_ = nullptr;
  rows_.clear();
  cols_.clear();
  slot_of_entry_.clear();
  index_.clear();
}

void TripletSink::BeginValues(double* values) {
  values_ = values;
  cursor_ = 0;
  std::fill(values, values + nnz(), 0.0);
}

void TripletSink::End() {
  if (values_) {
    consistent_ = cursor_ == slot_of_entry_.size();
  } else {
    index_ = {};  // release the map: only the slot table is needed from now on
  }
  values_ = nullptr;
}

void TripletSink::Register(int row, int col) {
  const int64_t key = (static_cast<int64_t>(row) << 32) | static_cast<uint32_t>(col);
  auto [it, inserted] = index_.emplace(key, nnz());
  if (inserted) {
    rows_.push_back(row);
    cols_.push_back(col);
  }
  slot_of_entry_.push_back(it->second);
}

}  // namespace pneuma::ipopt
