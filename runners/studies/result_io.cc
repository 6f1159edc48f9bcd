#include "pneuma/runners/studies/result_io.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>
#include <stdexcept>

namespace pneuma {
namespace {

// JSON has no NaN/inf: write null so every reader loads the line.
nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

// Trace values to 6 significant digits: a kPa trace needs no more, and it
// keeps a line a third of the size of full doubles.
nlohmann::json Rounded(double v) {
  if (!std::isfinite(v)) return nullptr;
  return std::stod(fmt::format("{:.6g}", v));
}

// One value per kept tick for one channel, a list of channels per tick for several.
nlohmann::json PerTick(const std::vector<std::vector<double>>& ch, int every) {
  nlohmann::json out = nlohmann::json::array();
  const size_t n = ch.empty() ? 0 : ch[0].size();
  for (size_t k = 0; k < n; k += static_cast<size_t>(every)) {
    if (ch.size() == 1) {
      out.push_back(Rounded(ch[0][k]));
      continue;
    }
    nlohmann::json row = nlohmann::json::array();
    for (const auto& c : ch) row.push_back(Rounded(c[k]));
    out.push_back(row);
  }
  return out;
}

// Log-spaced bins, 10 per decade from 1 us to 10 s: the fast backends' tens of
// microseconds and a slow plan's hundreds of milliseconds on one axis.
nlohmann::json ComputeHistogram(const std::vector<double>& ms) {
  constexpr int kPerDecade = 10, kLo = -3, kHi = 4;
  std::vector<long> counts((kHi - kLo) * kPerDecade, 0);
  for (double v : ms) {
    const double d = std::log10(std::max(v, 1e-3)) - kLo;
    counts[std::min<size_t>(counts.size() - 1, static_cast<size_t>(std::max(0.0, d * kPerDecade)))]++;
  }
  size_t first = 0, last = counts.size();
  while (first < last && counts[first] == 0) ++first;
  while (last > first && counts[last - 1] == 0) --last;
  nlohmann::json edges = nlohmann::json::array(), c = nlohmann::json::array();
  for (size_t i = first; i <= last && first < last; ++i)
    edges.push_back(Rounded(std::pow(10.0, kLo + static_cast<double>(i) / kPerDecade)));
  for (size_t i = first; i < last; ++i) c.push_back(counts[i]);
  return {{"edges_ms", edges}, {"counts", c}, {"plans", ms.size()}};
}

}  // namespace

nlohmann::json ResultToJson(const Problem& p, const Solver& solver, const SolveResult& r) {
  nlohmann::json j;
  j["solver"] = solver.name();
  j["problem"] = p.name;
  j["status"] = StatusCategory(r.status);
  j["status_detail"] = StatusName(r.status);
  j["message"] = r.message;
  j["cost"] = Num(r.cost);
  j["objective"] = Num(r.objective);
  j["iterations"] = r.iterations;
  j["solve_time_s"] = r.timings.solve_s;
  j["time_per_iteration_s"] = r.iterations > 0 ? r.timings.solve_s / r.iterations : r.timings.solve_s;
  j["max_constraint_violation"] = Num(r.max_constraint_violation);
  j["primal_infeasibility"] = Num(r.primal_infeasibility);
  j["dual_infeasibility"] = Num(r.dual_infeasibility);
  j["timings"] = {{"setup_s", r.timings.setup_s},
                  {"solve_s", r.timings.solve_s},
                  {"model_s", r.timings.model_s},
                  {"linear_algebra_s", r.timings.linear_algebra_s}};
  if (r.native_status != 0 || !r.native_name.empty())
    j["native"] = {{"status", r.native_status}, {"name", r.native_name}};
  j["N"] = p.N;
  j["dt"] = p.dt;
  j["nx"] = p.nx();
  j["nu"] = p.nu();
  j["settings"] = solver.DescribeSettings();
  nlohmann::json trace = nlohmann::json::array();
  for (const auto& it : r.trace)
    trace.push_back({{"iteration", it.iteration},
                     {"cost", Num(it.cost)},
                     {"expected_reduction", Num(it.expected_reduction)},
                     {"actual_reduction", Num(it.actual_reduction)},
                     {"step", Num(it.step)},
                     {"regularization", Num(it.regularization)},
                     {"max_violation", Num(it.max_violation)},
                     {"wall_time_s", it.wall_time_s}});
  j["trace"] = trace;
  // Trajectories: scalars for one channel, lists per node for several.
  auto channel_list = [](int n, auto value) {
    nlohmann::json a = nlohmann::json::array();
    for (int i = 0; i < n; ++i) a.push_back(value(i));
    return a;
  };
  const int nu = p.nu(), np = static_cast<int>(p.pressure_index.size());
  nlohmann::json u = nlohmann::json::array(), pk = nlohmann::json::array(), pdes = nlohmann::json::array();
  for (int k = 0; k < p.N && k < static_cast<int>(r.traj.us.size()); ++k)
    u.push_back(nu == 1 ? Num(r.traj.us[k][0]) : channel_list(nu, [&](int i) { return Num(r.traj.us[k][i]); }));
  for (int k = 0; k <= p.N && k < static_cast<int>(r.traj.xs.size()); ++k) {
    auto pressure = [&](int i) { return Num(r.traj.xs[k][p.pressure_index[i]] * 1e3); };
    auto desired = [&](int i) {
      const int c = p.pressure_ref_index[i];
      return c < 0 ? nlohmann::json(nullptr) : Num(p.ref[static_cast<size_t>(k) * p.n_ref() + c] * 1e3);
    };
    pk.push_back(np == 1 ? pressure(0) : channel_list(np, pressure));
    pdes.push_back(np == 1 ? desired(0) : channel_list(np, desired));
  }
  j["u"] = u;
  j["p"] = pk;
  j["pdes"] = pdes;
  // The joint's tracked quantity: its angle and target [rad].
  if (!p.angle_index.empty()) {
    const int na = static_cast<int>(p.angle_index.size());
    nlohmann::json th = nlohmann::json::array(), th_des = nlohmann::json::array();
    for (int k = 0; k <= p.N && k < static_cast<int>(r.traj.xs.size()); ++k) {
      auto angle = [&](int i) { return Num(r.traj.xs[k][p.angle_index[i]]); };
      auto target = [&](int i) { return Num(p.ref[static_cast<size_t>(k) * p.n_ref() + p.angle_ref_index[i]]); };
      th.push_back(na == 1 ? angle(0) : channel_list(na, angle));
      th_des.push_back(na == 1 ? target(0) : channel_list(na, target));
    }
    j["theta"] = th;
    j["theta_des"] = th_des;
  }
  return j;
}

int TraceEvery(size_t ticks, size_t channels) {
  constexpr double kBytesPerValue = 10;  // "-123.456," and the list brackets
  const double bytes = static_cast<double>(ticks) * static_cast<double>(channels) * kBytesPerValue;
  return std::max(1, static_cast<int>(std::ceil(bytes / kTraceBudgetBytes)));
}

nlohmann::json ClosedLoopToJson(const ClosedLoopMetrics& m, const ClosedLoopTrace& tr, bool joint, double settle_s) {
  nlohmann::json j;
  j["plant"] = m.plant;
  j["settle_s"] = settle_s;
  j["metrics"] = {{"command_total_variation", m.command_total_variation},
                  {"valve_range_fraction", m.valve_range_fraction},
                  {"compute_ms_p50", m.compute_ms_p50},
                  {"compute_ms_p99", m.compute_ms_p99},
                  {"compute_ms_max", m.compute_ms_max},
                  {"deadline_misses", m.deadline_misses},
                  {"safe_replies", m.safe_replies},
                  {"ticks", tr.t.size()}};
  if (joint) {
    j["metrics"]["angle_rmse_rad"] = m.angle_rmse_rad;
    j["metrics"]["angle_max_error_rad"] = m.angle_max_error_rad;
  } else {
    j["metrics"]["rmse_kPa"] = m.rmse_kPa;
    j["metrics"]["max_error_kPa"] = m.max_error_kPa;
  }
  const size_t channels = 1 + 2 * tr.p_kPa.size() + tr.u.size() + 2 * tr.theta_rad.size();
  const int every = TraceEvery(tr.t.size(), channels);
  j["trace_every"] = every;
  j["t"] = PerTick({tr.t}, every);
  j["p"] = PerTick(tr.p_kPa, every);
  j["pdes"] = PerTick(tr.pdes_kPa, every);
  j["u"] = PerTick(tr.u, every);
  if (!tr.theta_rad.empty()) {
    j["theta"] = PerTick(tr.theta_rad, every);
    j["theta_des"] = PerTick(tr.theta_des_rad, every);
  }
  j["compute_ms_histogram"] = ComputeHistogram(tr.compute_ms);
  return j;
}

nlohmann::json FailedResultJson(const std::string& problem, const std::string& solver, const std::string& reason) {
  return {{"solver", solver},     {"problem", problem}, {"status", "error"}, {"status_detail", "backend_failure"},
          {"message", reason},    {"cost", nullptr},    {"iterations", 0},   {"solve_time_s", 0.0},
          {"time_per_iteration_s", 0.0}, {"max_constraint_violation", nullptr}, {"trace", nlohmann::json::array()},
          {"u", nlohmann::json::array()}, {"p", nlohmann::json::array()}, {"pdes", nlohmann::json::array()}};
}

void AppendJsonLine(const std::string& path, const nlohmann::json& line) {
  const std::string text = line.dump() + "\n";
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0644);
  if (fd < 0) throw std::runtime_error(fmt::format("{}: cannot open for appending: {}", path, std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw std::runtime_error(fmt::format("{}: not a regular file; result lines go into regular files only", path));
  }
  // A failed append is undone: the file keeps only whole lines.
  const auto fail = [&](const char* what, int err) {
    if (::ftruncate(fd, st.st_size) == 0) ::fsync(fd);
    ::close(fd);
    throw std::runtime_error(fmt::format("{}: {}: {} (the line was not added)", path, what, std::strerror(err)));
  };
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      fail("write failed", errno);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) fail("fsync failed", errno);
  if (::close(fd) != 0)
    throw std::runtime_error(fmt::format("{}: close failed: {}", path, std::strerror(errno)));
}

std::string RepairTornTail(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDWR | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) {
    if (errno == ENOENT) return {};
    throw std::runtime_error(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  }
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw std::runtime_error(fmt::format("{}: cannot stat: {}", path, std::strerror(errno)));
  if (!S_ISREG(st.st_mode)) throw std::runtime_error(fmt::format("{}: not a regular file", path));
  const off_t size = st.st_size;
  if (size == 0) return {};
  // Scan back from the end in blocks for the last newline.
  char last = 0;
  if (::pread(fd, &last, 1, size - 1) != 1) throw std::runtime_error(fmt::format("{}: cannot read", path));
  if (last == '\n') return {};
  off_t start = 0;  // start of the unterminated last line
  char block[4096];
  for (off_t end = size; end > 0 && start == 0;) {
    const off_t from = end > static_cast<off_t>(sizeof block) ? end - static_cast<off_t>(sizeof block) : 0;
    const ssize_t n = ::pread(fd, block, static_cast<size_t>(end - from), from);
    if (n != end - from) throw std::runtime_error(fmt::format("{}: cannot read", path));
    for (ssize_t i = n - 1; i >= 0; --i)
      if (block[i] == '\n') {
        start = from + i + 1;
        break;
      }
    end = from;
  }
  std::string tail(static_cast<size_t>(size - start), '\0');
  if (::pread(fd, tail.data(), tail.size(), start) != static_cast<ssize_t>(tail.size()))
    throw std::runtime_error(fmt::format("{}: cannot read", path));
  const nlohmann::json j = nlohmann::json::parse(tail, nullptr, /*allow_exceptions=*/false);
  if (j.is_object()) {
    if (::pwrite(fd, "\n", 1, size) != 1) throw std::runtime_error(fmt::format("{}: write failed", path));
    ::fsync(fd);
    return fmt::format("{}: terminated an unterminated last line", path);
  }
  if (::ftruncate(fd, start) != 0)
    throw std::runtime_error(fmt::format("{}: cannot truncate the torn last line: {}", path, std::strerror(errno)));
  ::fsync(fd);
  return fmt::format("{}: removed a torn last line ({} bytes) before appending", path, tail.size());
}

}  // namespace pneuma
