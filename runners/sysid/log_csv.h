#pragma once
// Identification logs: one actuator, one CSV file.
//
// Format: a header row naming the columns, then one row per sample, SI units:
//   t      plant time [s], strictly increasing (any constant rate; see below)
//   u      valve command [V] applied over the interval that STARTS at this
//          sample, i.e. from t[k] to t[k+1] (the convention of the rig's own
//          log, hardware/rig_log.h, and of `pneuma excite`): row k and row k+1
//          together say "from p[k], under u[k], the chamber reached p[k+1]"
//   p      chamber pressure, absolute [Pa]
//   v      chamber volume [m^3]
//   v_dot  chamber volume rate [m^3/s]
//   p_c    supply pressure, absolute [Pa]
//   p_r    room (exhaust) pressure, absolute [Pa]
// Columns may come in any order; extra columns are ignored (their content is
// not read). Blank lines and lines starting with '#' are skipped. Every value
// of a required column must be a finite decimal number; p, v, p_c, p_r must be
// > 0 and physically possible (the limits below). The sample interval may
// jitter; a gap (an interval longer than 1.5x the median interval, e.g. a
// dropped sample) splits the log into contiguous runs, and no prediction
// window or fit segment spans a gap.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <vector>

namespace pneuma::sysid {

/// A bad log: the message names the file, and the line and column where known.
struct LogError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Physically possible readings (a row outside is refused with its line and
/// column): a chamber between a tenth of the room pressure and ten times the
/// supply, a room pressure from near vacuum to 10 bar, a supply at most 100
/// times the room pressure, a volume at most 1 m^3.
inline constexpr double kMinPressureOverRoom = 0.1;
inline constexpr double kMaxPressureOverSupply = 10.0;
inline constexpr double kMinRoomPressurePa = 1.0e3;
inline constexpr double kMaxRoomPressurePa = 1.0e6;
inline constexpr double kMaxSupplyOverRoom = 100.0;
inline constexpr double kMaxVolumeM3 = 1.0;

/// Fewer rows than this are an error: a fit needs transients, not a handful of samples.
inline constexpr std::size_t kMinLogRows = 20;

/// The required columns, in the order WriteLogCsv writes them.
inline constexpr const char* kLogColumns[] = {"t", "u", "p", "v", "v_dot", "p_c", "p_r"};

/// One actuator's log, column-wise. All vectors have size().
struct SysidLog {
  std::string source;  ///< file name (or a label), for messages and reports
  std::vector<double> t, u, p, v, v_dot, p_c, p_r;

  std::size_t size() const { return t.size(); }
  void Reserve(std::size_t n);
  void Append(double t_s, double u_v, double p_pa, double v_m3, double v_dot_m3s, double p_c_pa, double p_r_pa);
  /// Rows [begin, end) as a new log with the same source.
  SysidLog Slice(std::size_t begin, std::size_t end) const;
  /// Median of t[k+1] - t[k] [s]; 0 for fewer than two rows.
  double MedianInterval() const;
  /// True when the step from row k to row k+1 is usable (k + 1 < size() and
  /// the interval is at most 1.5x the median interval).
  bool Contiguous(std::size_t k, double median_interval) const;
};

/// Parses CSV text; `origin` names the source in messages. Throws LogError for
/// a missing header or required column (naming the missing ones), a row with
/// too few fields, a value that is not a finite number (line and column),
/// a non-positive pressure or volume, time that does not strictly increase
/// (line), or fewer than min_rows rows.
SysidLog ParseLogCsv(const std::string& text, const std::string& origin, std::size_t min_rows = kMinLogRows);

/// Reads and parses a file (LogError also when it cannot be read, is not a
/// regular file or exceeds kMaxLogFileBytes, common/input_file.h).
SysidLog ReadLogCsv(const std::string& path, std::size_t min_rows = kMinLogRows);

/// Writes the header `t,u,p,v,v_dot,p_c,p_r` and every row with shortest
/// round-trip decimals, whole or not at all (common/output_file.h; force
/// replaces a regular file only). Throws LogError naming the path and the
/// reason when writing fails.
void WriteLogCsv(const std::string& path, const SysidLog& log, bool force = false);
/// The CSV text WriteLogCsv writes (header and shortest round-trip decimals).
std::string LogCsvText(const SysidLog& log);

}  // namespace pneuma::sysid
