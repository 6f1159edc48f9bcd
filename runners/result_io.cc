#include "runners/result_io.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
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
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) throw std::runtime_error(fmt::format("{}: cannot open for appending: {}", path, std::strerror(errno)));
  size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      throw std::runtime_error(fmt::format("{}: write failed: {}", path, std::strerror(err)));
    }
    done += static_cast<size_t>(n);
  }
  ::fsync(fd);
  ::close(fd);
}

}  // namespace pneuma
