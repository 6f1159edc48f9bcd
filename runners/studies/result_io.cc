#include "pneuma/runners/studies/result_io.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>
#include <stdexcept>

namespace pneuma {
namespace {

// JSON has no NaN/inf: write null so every reader loads the line.
nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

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
