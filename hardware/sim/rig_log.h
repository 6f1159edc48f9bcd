#pragma once
// Per-tick identification log of the rig: one CSV per actuator,
// DIR/actuator_XX.csv, header `t,u,p,v,v_dot,p_c,p_r`, SI units (t [s] on
// the plant clock, u the command applied over the tick [V], then the readings
// sent in that tick's STATE). Rows are formatted into fixed buffers with
// shortest round-trip decimals: appending never allocates. While the rig runs
// each file is DIR/actuator_XX.csv.partial, flushed every second so it can be
// followed with `tail -f`; Commit moves them to their names.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "pneuma/common/output_file.h"

#include "pneuma/hardware/sim/sim_rig.h"

namespace pneuma {

class RigLog {
 public:
  /// Creates dir (and its parents) and one ".partial" file per actuator
  /// beside its final name (common/output_file.h). Throws std::runtime_error
  /// naming the path that failed.
  RigLog(const std::string& dir, int n_act, bool force = false);
  ~RigLog();  ///< not committed: the temporary files are removed
  RigLog(const RigLog&) = delete;
  RigLog& operator=(const RigLog&) = delete;

  /// "actuator_07.csv" for i = 7.
  static std::string FileName(int i);
  static constexpr const char* kHeader = "t,u,p,v,v_dot,p_c,p_r";

  /// One row per actuator: t [s], u[i] [V] and the readings of s; hands the
  /// rows to the files once a second have passed since the last time. Returns
  /// false (and counts it) when a write fails; Commit then reports it.
  bool Append(double t_s, const double* u, const RigSensors& s);
  /// Checks every write through fsync and close and moves the files into
  /// place, as a set (CommitTogether). Throws std::runtime_error naming the
  /// file and the reason (no log file is left then).
  void Commit();

  int n_act() const { return static_cast<int>(files_.size()); }
  std::uint64_t rows() const { return rows_; }  ///< rows per file
  std::uint64_t write_errors() const { return write_errors_; }

 private:
  std::vector<std::unique_ptr<OutputFile>> files_;
  std::uint64_t rows_ = 0;
  std::uint64_t write_errors_ = 0;
  std::int64_t last_flush_ns_ = 0;
};

}  // namespace pneuma
