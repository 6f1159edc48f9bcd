#include "pneuma/runners/sysid/log_csv.h"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string_view>
#include <system_error>

#include "pneuma/common/input_file.h"
#include "pneuma/common/output_file.h"

namespace pneuma::sysid {
namespace {

constexpr std::size_t kNumColumns = std::size(kLogColumns);

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> SplitFields(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(Trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

std::string Shorten(std::string_view s) {
  std::string out(s.substr(0, 40));
  if (s.size() > 40) out += "...";
  return out;
}

/// Strict decimal parse: the whole field, finite. No "nan", "inf", hex.
bool ParseFinite(std::string_view s, double& v) {
  if (s.empty()) return false;
  if (s.front() == '+') s.remove_prefix(1);
  for (char ch : s)
    if (!((ch >= '0' && ch <= '9') || ch == '.' || ch == '-' || ch == 'e' || ch == 'E' || ch == '+')) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(v);
}

}  // namespace

void SysidLog::Reserve(std::size_t n) {
  for (auto* c : {&t, &u, &p, &v, &v_dot, &p_c, &p_r}) c->reserve(n);
}

void SysidLog::Append(double t_s, double u_v, double p_pa, double v_m3, double v_dot_m3s, double p_c_pa,
                      double p_r_pa) {
  t.push_back(t_s);
  u.push_back(u_v);
  p.push_back(p_pa);
  v.push_back(v_m3);
  v_dot.push_back(v_dot_m3s);
  p_c.push_back(p_c_pa);
  p_r.push_back(p_r_pa);
}

SysidLog SysidLog::Slice(std::size_t begin, std::size_t end) const {
  end = std::min(end, size());
  begin = std::min(begin, end);
  SysidLog out;
  out.source = source;
  const auto cut = [&](const std::vector<double>& c) {
    return std::vector<double>(c.begin() + static_cast<std::ptrdiff_t>(begin), c.begin() + static_cast<std::ptrdiff_t>(end));
  };
  out.t = cut(t);
  out.u = cut(u);
  out.p = cut(p);
  out.v = cut(v);
  out.v_dot = cut(v_dot);
  out.p_c = cut(p_c);
  out.p_r = cut(p_r);
  return out;
}

double SysidLog::MedianInterval() const {
  if (size() < 2) return 0.0;
  std::vector<double> d(size() - 1);
  for (std::size_t k = 0; k + 1 < size(); ++k) d[k] = t[k + 1] - t[k];
  auto mid = d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2);
  std::nth_element(d.begin(), mid, d.end());
  return *mid;
}

bool SysidLog::Contiguous(std::size_t k, double median_interval) const {
  return k + 1 < size() && t[k + 1] - t[k] <= 1.5 * median_interval;
}

/// Empty when row k is physically possible for a pneumatic chamber, else
/// which column (and field) holds what and the range it must be in.
std::string ExplainImpossibleReading(const SysidLog& log, std::size_t k, const std::array<std::size_t, kNumColumns>& index) {
  const auto where = [&](std::size_t c) { return fmt::format("column '{}' (field {})", kLogColumns[c], index[c] + 1); };
  const double p = log.p[k], pc = log.p_c[k], pr = log.p_r[k];
  if (!(pr >= kMinRoomPressurePa && pr <= kMaxRoomPressurePa))
    return fmt::format("{}: room pressure {} Pa is not physical: expected {} to {} Pa", where(6), pr, kMinRoomPressurePa,
                       kMaxRoomPressurePa);
  if (!(pc <= kMaxSupplyOverRoom * pr))
    return fmt::format("{}: supply pressure {} Pa is not physical: expected at most {} p_r = {} Pa", where(5), pc,
                       kMaxSupplyOverRoom, kMaxSupplyOverRoom * pr);
  if (!(p <= kMaxPressureOverSupply * pc && p >= kMinPressureOverRoom * pr))
    return fmt::format("{}: chamber pressure {} Pa is not physical: expected {} p_r = {} Pa to {} p_c = {} Pa",
                       where(2), p, kMinPressureOverRoom, kMinPressureOverRoom * pr, kMaxPressureOverSupply,
                       kMaxPressureOverSupply * pc);
  if (!(log.v[k] <= kMaxVolumeM3))
    return fmt::format("{}: chamber volume {} m^3 is not physical: expected at most {} m^3", where(3), log.v[k],
                       kMaxVolumeM3);
  return {};
}

SysidLog ParseLogCsv(const std::string& text, const std::string& origin, std::size_t min_rows) {
  SysidLog log;
  log.source = origin;
  std::array<std::size_t, kNumColumns> index{};  // field index of each required column
  std::size_t n_fields = 0;
  bool have_header = false;
  std::vector<double>* cols[kNumColumns] = {&log.t, &log.u, &log.p, &log.v, &log.v_dot, &log.p_c, &log.p_r};

  std::string impossible;  // the first physically impossible row
  std::size_t line_no = 0, pos = 0;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view line =
        Trim(std::string_view(text).substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
    pos = nl == std::string::npos ? text.size() + 1 : nl + 1;
    ++line_no;
    if (line.empty() || line.front() == '#') continue;
    const auto fields = SplitFields(line);
    if (!have_header) {
      std::vector<std::string> missing;
      for (std::size_t c = 0; c < kNumColumns; ++c) {
        const auto it = std::find(fields.begin(), fields.end(), std::string_view(kLogColumns[c]));
        if (it == fields.end()) {
          missing.emplace_back(kLogColumns[c]);
        } else {
          if (std::find(it + 1, fields.end(), std::string_view(kLogColumns[c])) != fields.end())
            throw LogError(fmt::format("{}:{}: column '{}' appears twice in the header", origin, line_no, kLogColumns[c]));
          index[c] = static_cast<std::size_t>(it - fields.begin());
        }
      }
      if (!missing.empty()) {
        std::string list;
        for (const auto& m : missing) list += (list.empty() ? "" : ", ") + m;
        throw LogError(fmt::format("{}:{}: the header lacks the required column(s) {} (a log needs t,u,p,v,v_dot,p_c,p_r;"
                                   " got '{}')",
                                   origin, line_no, list, Shorten(line)));
      }
      n_fields = fields.size();
      have_header = true;
      continue;
    }
    if (fields.size() != n_fields)
      throw LogError(fmt::format("{}:{}: expected {} fields as in the header, got {}", origin, line_no, n_fields,
                                 fields.size()));
    for (std::size_t c = 0; c < kNumColumns; ++c) {
      double v = 0;
      const std::string_view f = fields[index[c]];
      if (!ParseFinite(f, v))
        throw LogError(fmt::format("{}:{}: column '{}' (field {}): expected a finite number, got '{}'", origin, line_no,
                                   kLogColumns[c], index[c] + 1, Shorten(f)));
      cols[c]->push_back(v);
    }
    const std::size_t k = log.size() - 1;
    for (std::size_t c : {2u, 3u, 5u, 6u})
      if (!((*cols[c])[k] > 0))
        throw LogError(fmt::format("{}:{}: column '{}' must be > 0 (absolute pressure / volume, SI), got {}", origin,
                                   line_no, kLogColumns[c], (*cols[c])[k]));
    // Reported after the row-format checks of the whole text, which keep their precedence.
    if (impossible.empty())
      if (auto why = ExplainImpossibleReading(log, k, index); !why.empty())
        impossible = fmt::format("{}:{}: {}", origin, line_no, why);
    if (!(log.p_c[k] > log.p_r[k]))
      throw LogError(fmt::format("{}:{}: the supply pressure p_c ({} Pa) must exceed the room pressure p_r ({} Pa)",
                                 origin, line_no, log.p_c[k], log.p_r[k]));
    if (k > 0 && !(log.t[k] > log.t[k - 1]))
      throw LogError(fmt::format("{}:{}: time must strictly increase: t = {} s after t = {} s on the previous row",
                                 origin, line_no, log.t[k], log.t[k - 1]));
    // Finite times can still be 1e308 apart: an infinite interval would make
    // the median interval and every rate derived from it inf (corpus/log_csv/regress_*).
    if (k > 0 && !std::isfinite(log.t[k] - log.t[k - 1]))
      throw LogError(fmt::format("{}:{}: time step from t = {} s to t = {} s is not a finite number of seconds", origin,
                                 line_no, log.t[k - 1], log.t[k]));
  }
  if (!have_header) throw LogError(fmt::format("{}: empty log: no header row (t,u,p,v,v_dot,p_c,p_r)", origin));
  if (!impossible.empty()) throw LogError(impossible);
  if (log.size() < min_rows)
    throw LogError(fmt::format("{}: {} data row(s); identification needs at least {}", origin, log.size(), min_rows));
  return log;
}

SysidLog ReadLogCsv(const std::string& path, std::size_t min_rows) {
  std::string text;
  try {
    text = ReadInputFile(path, kMaxLogFileBytes, "log");  // regular files only, size capped
  } catch (const InputFileError& e) {
    throw LogError(e.what());
  }
  return ParseLogCsv(text, path, min_rows);
}

std::string LogCsvText(const SysidLog& log) {
  std::string s = "t,u,p,v,v_dot,p_c,p_r\n";
  s.reserve(log.size() * 96 + 32);
  char buf[64];
  const std::vector<double>* cols[kNumColumns] = {&log.t, &log.u, &log.p, &log.v, &log.v_dot, &log.p_c, &log.p_r};
  for (std::size_t k = 0; k < log.size(); ++k) {
    for (std::size_t c = 0; c < kNumColumns; ++c) {
      const auto r = std::to_chars(buf, buf + sizeof buf, (*cols[c])[k]);
      s.append(buf, r.ptr);
      s += c + 1 < kNumColumns ? ',' : '\n';
    }
  }
  return s;
}

void WriteLogCsv(const std::string& path, const SysidLog& log, bool force) {
  try {
    WriteFileAtomic(path, LogCsvText(log), force);
  } catch (const std::runtime_error& e) {
    throw LogError(e.what());
  }
}

}  // namespace pneuma::sysid
