#include "pneuma/solvers/ipopt/ipopt_backend.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "pneuma/solvers/ipopt/ipopt_headers.h"
#include "pneuma/solvers/ipopt/run_tnlp.h"
#include "pneuma/solvers/ipopt/status_map.h"
#include "pneuma/solvers/ipopt/tnlp_adapter.h"
#include "pneuma/solvers/ipopt/transcription.h"

namespace pneuma::ipopt {

/// The Ipopt objects of one backend instance.
struct IpoptSession {
  ~IpoptSession();
  SolveContext context;
  PrimalDual last;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app;
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp;
};

namespace {

constexpr double kMinTolerance = 1e-10;
constexpr const char* kLinearSolvers[] = {"mumps", "ma27", "ma57", "ma77", "ma86", "ma97", "pardiso", "wsmp"};

void SetString(Ipopt::IpoptApplication& app, const std::string& key, const std::string& value) {
  if (!app.Options()->SetStringValue(key, value))
    throw std::invalid_argument(fmt::format("Ipopt rejected option {} = {}", key, value));
}
void SetNumber(Ipopt::IpoptApplication& app, const std::string& key, double value) {
  if (!app.Options()->SetNumericValue(key, value))
    throw std::invalid_argument(fmt::format("Ipopt rejected option {} = {}", key, value));
}
void SetInteger(Ipopt::IpoptApplication& app, const std::string& key, int value) {
  if (!app.Options()->SetIntegerValue(key, value))
    throw std::invalid_argument(fmt::format("Ipopt rejected option {} = {}", key, value));
}

bool ParseBool(const std::string& key, const std::string& value) {
  if (value == "true" || value == "1" || value == "yes") return true;
  if (value == "false" || value == "0" || value == "no") return false;
  throw std::invalid_argument(fmt::format("setting {}: expected true or false, got '{}'", key, value));
}

}  // namespace

// Releasing the application ends its MUMPS instance, which touches MUMPS'
// process-global state like a solve does: under the same lock (TSan caught
// a compare worker freeing its solver beside another worker's solve).
IpoptSession::~IpoptSession() {
  std::lock_guard<std::mutex> lock(IpoptMutex());
  tnlp = nullptr;
  app = nullptr;
}

IpoptBackend::IpoptBackend(SolverSettings s, IpoptOptions o) : Solver(s), options_(std::move(o)) {}
IpoptBackend::~IpoptBackend() = default;

void IpoptBackend::DoSetup(const Problem& p, int /*max_horizon: Ipopt sizes itself per solve*/) {
  exact_ = options_.hessian == HessianMode::kExact;
  hessian_note_.clear();
  if (exact_) {
    if (auto why = WhyNoExactHessian(p); !why.empty()) {
      exact_ = false;
      hessian_note_ = "hessian: limited-memory (exact unavailable: " + why + ")";
    }
  } else {
    hessian_note_ = "hessian: limited-memory";
  }
  session_.reset();
  nlp_ = MakeTranscription(p);
  nlp_->Bind(p, exact_);
  z_start_.assign(nlp_->n(), 0.0);

  session_ = std::make_unique<IpoptSession>();
  session_->app = IpoptApplicationFactory();
  Ipopt::IpoptApplication& app = *session_->app;
  // The console journal takes its level at Initialize: set it (and drop the banner) first.
  const int level = options_.print_level >= 0 ? options_.print_level
                    : settings_.verbosity <= 0 ? 0
                    : settings_.verbosity == 1 ? 3
                                               : 5;
  SetInteger(app, "print_level", level);
  SetString(app, "sb", "yes");
  if (app.Initialize(std::string()) != Ipopt::Solve_Succeeded)  // "": no ipopt.opt file is read
    throw std::runtime_error(fmt::format("{}: Ipopt failed to initialize", name()));
  ApplyOptions(false);  // a bad option value throws here, at Setup
  session_->tnlp = new TnlpAdapter(*nlp_, session_->context, session_->last);
}

void IpoptBackend::ApplyOptions(bool warm_duals) {
  Ipopt::IpoptApplication& app = *session_->app;
  const double tol = std::max(settings_.tolerance, kMinTolerance);
  SetInteger(app, "max_iter", std::max(settings_.max_iterations, 0));
  SetNumber(app, "tol", tol);
  SetNumber(app, "constr_viol_tol", tol);
  SetNumber(app, "compl_inf_tol", tol);
  SetNumber(app, "dual_inf_tol", std::max(settings_.gradient_tolerance, tol));
  SetNumber(app, "max_cpu_time", std::clamp(settings_.time_limit_s, 1e-6, 1e18));
  SetString(app, "linear_solver", options_.linear_solver);
  SetString(app, "mu_strategy", options_.mu_strategy);
  SetString(app, "hessian_approximation", exact_ ? "exact" : "limited-memory");
  SetString(app, "warm_start_init_point", warm_duals ? "yes" : "no");
  // A warm start sits (nearly) on the solution: do not push it back into the
  // interior, and start the barrier small so the first step stays there.
  const double push = warm_duals ? 1e-9 : 1e-2;
  SetNumber(app, "warm_start_bound_push", push);
  SetNumber(app, "warm_start_bound_frac", push);
  SetNumber(app, "warm_start_slack_bound_push", push);
  SetNumber(app, "warm_start_slack_bound_frac", push);
  SetNumber(app, "warm_start_mult_bound_push", push);
  SetNumber(app, "mu_init", warm_duals ? std::max(tol, 1e-9) : 0.1);
}

void IpoptBackend::DoSolve(const Problem& p, const Trajectory* warm_start, SolveResult& r) {
  IpoptSession& s = *session_;
  const double t_start = NowSeconds();
  r.has_gains = false;
  r.objective = std::numeric_limits<double>::quiet_NaN();
  r.primal_infeasibility = r.dual_infeasibility = std::numeric_limits<double>::quiet_NaN();
  if (!nlp_->BoundTo(p, exact_)) {  // the horizon changed since Setup: rebuild (allocates)
    nlp_->Bind(p, exact_);
    z_start_.assign(nlp_->n(), 0.0);
  }
  nlp_->Attach(p);
  const int n = nlp_->n(), m = nlp_->m();
  nlp_->InitialPoint(warm_start, z_start_.data());
  nlp_->Extract(z_start_.data(), r.traj);  // what a solve that fails before its first iterate reports

  const bool duals = warm_start && options_.warm_start && s.last.finite && s.last.n == n && s.last.m == m;
  ApplyOptions(duals);
  s.context = SolveContext{};
  s.context.z_start = &z_start_;
  s.context.use_saved_duals = duals;
  s.context.t_start = t_start;
  s.context.time_limit_s = settings_.time_limit_s;
  s.context.trace = &r.trace;

  // The block path may run several Ipopt solves on worker threads: RunTnlp serializes them.
  const TnlpRun run = RunTnlp(*s.app, s.tnlp);
  const Ipopt::ApplicationReturnStatus status = run.status;

  double dual_inf = std::numeric_limits<double>::quiet_NaN(), constr_viol = dual_inf;
  if (!r.trace.empty()) {  // Ipopt reached its first iterate: its statistics belong to this solve
    if (run.has_statistics) {
      r.iterations = run.iterations;
      dual_inf = run.dual_infeasibility;
      constr_viol = run.constraint_violation;
    } else {
      r.iterations = r.trace.back().iteration;
      constr_viol = r.trace.back().max_violation;
    }
  }
  r.primal_infeasibility = constr_viol;
  r.dual_infeasibility = dual_inf;
  if (s.context.finalized) {
    nlp_->Extract(s.last.z.data(), r.traj);
    r.objective = s.context.final_objective;
  }
  StatusContext flags = s.context.flags;
  flags.primal_infeasible = !(constr_viol <= std::max(settings_.tolerance, kMinTolerance));
  const MappedStatus mapped = MapIpoptStatus(status, flags);
  r.status = mapped.status;
  r.message = mapped.message;
  r.native_status = static_cast<int>(status);
  r.native_name = IpoptStatusName(status);
  if (!hessian_note_.empty()) r.native_name += "; " + hessian_note_;
  r.timings.model_s = s.context.model_s;
  r.timings.linear_algebra_s = std::max(0.0, NowSeconds() - t_start - s.context.model_s);  // Ipopt's own work
}

bool IpoptBackend::SetBackendOption(const std::string& key, const std::string& value) {
  if (key == "hessian") {
    if (value == "exact") options_.hessian = HessianMode::kExact;
    else if (value == "lbfgs") options_.hessian = HessianMode::kLbfgs;
    else throw std::invalid_argument(fmt::format("setting hessian: expected exact or lbfgs, got '{}'", value));
  } else if (key == "linear_solver") {
    if (std::find(std::begin(kLinearSolvers), std::end(kLinearSolvers), value) == std::end(kLinearSolvers))
      throw std::invalid_argument(fmt::format(
          "setting linear_solver: expected mumps, ma27, ma57, ma77, ma86, ma97, pardiso or wsmp, got '{}'", value));
    options_.linear_solver = value;
  } else if (key == "mu_strategy") {
    if (value != "adaptive" && value != "monotone")
      throw std::invalid_argument(fmt::format("setting mu_strategy: expected adaptive or monotone, got '{}'", value));
    options_.mu_strategy = value;
  } else if (key == "warm_start") {
    options_.warm_start = ParseBool(key, value);
  } else if (key == "print_level") {
    const int level = ParseInt(key, value);
    if (level < -1 || level > 12) throw std::invalid_argument("setting print_level: expected -1..12");
    options_.print_level = level;
  } else {
    return false;
  }
  return true;
}

void IpoptBackend::DescribeBackendSettings(std::map<std::string, std::string>& out) const {
  out["hessian"] = options_.hessian == HessianMode::kExact ? "exact" : "lbfgs";
  out["linear_solver"] = options_.linear_solver;
  out["mu_strategy"] = options_.mu_strategy;
  out["warm_start"] = options_.warm_start ? "true" : "false";
  out["print_level"] = std::to_string(options_.print_level);
}

}  // namespace pneuma::ipopt
