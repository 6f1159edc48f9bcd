#include "pneuma/solvers/solver.h"

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pneuma/solvers/block_pool.h"

namespace pneuma {
namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Worse statuses win when combining blocks: any failure beats success.
int Severity(SolveStatus s) {
  switch (s) {
    case SolveStatus::kConverged: return 0;
    case SolveStatus::kAcceptable: return 1;
    case SolveStatus::kMaxIterations: return 2;
    case SolveStatus::kTimeLimit: return 3;
    case SolveStatus::kStepTooSmall: return 4;
    case SolveStatus::kRegularizationLimit: return 5;
    case SolveStatus::kInfeasible: return 6;
    case SolveStatus::kNonFinite: return 7;
    case SolveStatus::kEvaluationFailure: return 8;
    case SolveStatus::kBackendFailure: return 9;
  }
  return 9;
}

}  // namespace

double ParseNumber(const std::string& key, const std::string& value) {
  try {
    size_t used = 0;
    const double v = std::stod(value, &used);
    if (used == value.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw std::invalid_argument(fmt::format("setting {}: expected a finite number, got '{}'", key, value));
}

int ParseInt(const std::string& key, const std::string& value) {
  try {
    size_t used = 0;
    const long v = std::stol(value, &used);
    if (used == value.size() && v >= -1000000000L && v <= 1000000000L) return static_cast<int>(v);
  } catch (const std::exception&) {
  }
  throw std::invalid_argument(fmt::format("setting {}: expected an integer, got '{}'", key, value));
}

Solver::Solver(SolverSettings settings) : settings_(settings) {
  block_task_ = [this](int b) { SolveOneBlock(b); };
}
Solver::~Solver() = default;

std::string Solver::DoExplainUnsupported(const Problem&) const { return {}; }

std::string Solver::ExplainUnsupported(const Problem& p) const {
  if (p.separable() && settings_.block_mode == BlockMode::kBlocks) {
    for (const Problem& b : p.blocks)
      if (auto why = DoExplainUnsupported(b); !why.empty()) return "block " + b.name + ": " + why;
    return {};
  }
  return DoExplainUnsupported(p);
}
bool Solver::SetBackendOption(const std::string&, const std::string&) { return false; }
void Solver::DescribeBackendSettings(std::map<std::string, std::string>&) const {}

void Solver::Set(const std::string& key, const std::string& value) {
  if (key == "max_iterations") {
    settings_.max_iterations = ParseInt(key, value);
    if (settings_.max_iterations < 1) throw std::invalid_argument("setting max_iterations: expected >= 1");
  } else if (key == "tolerance") {
    settings_.tolerance = ParseNumber(key, value);
  } else if (key == "gradient_tolerance") {
    settings_.gradient_tolerance = ParseNumber(key, value);
  } else if (key == "time_limit_s") {
    settings_.time_limit_s = ParseNumber(key, value);
  } else if (key == "verbosity") {
    settings_.verbosity = ParseInt(key, value);
  } else if (key == "threads") {
    settings_.threads = ParseInt(key, value);
    if (settings_.threads < 1) throw std::invalid_argument("setting threads: expected >= 1");
  } else if (key == "separable") {
    if (value == "blocks") settings_.block_mode = BlockMode::kBlocks;
    else if (value == "stacked") settings_.block_mode = BlockMode::kStacked;
    else throw std::invalid_argument(fmt::format("setting separable: expected blocks or stacked, got '{}'", value));
  } else if (!SetBackendOption(key, value)) {
    std::string keys = "max_iterations, tolerance, gradient_tolerance, time_limit_s, verbosity, threads, separable";
    std::map<std::string, std::string> own;
    DescribeBackendSettings(own);
    for (const auto& [k, v] : own) keys += ", " + k;
    throw std::invalid_argument(fmt::format("solver {}: unknown setting '{}'; valid: {}", name(), key, keys));
  }
}

std::map<std::string, std::string> Solver::DescribeSettings() const {
  std::map<std::string, std::string> out = {
      {"max_iterations", std::to_string(settings_.max_iterations)},
      {"tolerance", fmt::format("{}", settings_.tolerance)},
      {"gradient_tolerance", fmt::format("{}", settings_.gradient_tolerance)},
      {"time_limit_s", fmt::format("{}", settings_.time_limit_s)},
      {"threads", std::to_string(settings_.threads)},
      {"separable", settings_.block_mode == BlockMode::kBlocks ? "blocks" : "stacked"},
  };
  DescribeBackendSettings(out);
  return out;
}

void Solver::Setup(const Problem& p, int max_horizon) {
  const double t_start = Now();
  if (auto why = p.Explain(); !why.empty()) throw std::invalid_argument(fmt::format("{}: {}", p.name, why));
  if (auto why = ExplainUnsupported(p); !why.empty())
    throw std::invalid_argument(fmt::format("solver {} does not support {}: {}", name(), p.name, why));
  setup_done_ = false;
  setup_nx_ = p.nx();
  setup_nu_ = p.nu();
  setup_max_n_ = std::max(max_horizon, p.N);
  data_ = p.dynamics->CreateData();
  int rows = 1;
  for (const auto& c : p.constraints) rows = std::max({rows, c->n_stage(), c->n_terminal()});
  violation_scratch_.setZero(rows);
  result_ = SolveResult{};
  result_.traj.Resize(setup_max_n_, setup_nx_, setup_nu_);
  // Gains: block-diagonal (only each block's own entries stored) on the block path.
  if (p.separable() && settings_.block_mode == BlockMode::kBlocks) result_.K.Resize(setup_max_n_, p);
  else result_.K.ResizeDense(setup_max_n_, setup_nu_, setup_nx_);
  block_solvers_.clear();
  block_warm_.clear();
  pool_.reset();
  if (p.separable() && settings_.block_mode == BlockMode::kBlocks) {
    for (const Problem& b : p.blocks) {
      block_solvers_.push_back(Clone());
      block_solvers_.back()->settings_.threads = 1;
      block_solvers_.back()->Setup(b, setup_max_n_);
      block_warm_.emplace_back();
      block_warm_.back().Resize(setup_max_n_, b.nx(), b.nu());
    }
    pool_ = std::make_unique<BlockPool>(settings_.threads);
    result_.trace.reserve(1);
  } else {
    DoSetup(p, setup_max_n_);
    result_.trace.reserve(static_cast<size_t>(settings_.max_iterations) + 2);
  }
  setup_done_ = true;
  setup_time_s_ = Now() - t_start;
}

const SolveResult& Solver::Solve(const Problem& p, const Trajectory* warm_start) {
  const double t_start = Now();
  if (!setup_done_ || p.nx() != setup_nx_ || p.nu() != setup_nu_ || p.N > setup_max_n_ ||
      (warm_start && (warm_start->N() < p.N))) {
    result_.status = SolveStatus::kBackendFailure;
    result_.message = "Solve called without a matching Setup (or with a short warm start)";
    return result_;
  }
  result_.trace.clear();
  result_.timings = SolveTimings{};
  result_.iterations = 0;
  result_.message = "";
  result_.native_status = 0;
  xs_are_rollout_ = false;
  objective_is_cost_ = false;
  // Trajectories keep their Setup capacity; N may be shorter for this solve.
  result_.traj.xs.resize(p.N + 1);
  result_.traj.us.resize(p.N);
  if (!block_solvers_.empty() && p.separable() && p.blocks.size() == block_solvers_.size()) {
    SolveBlocks(p, warm_start);
  } else {
    DoSolve(p, warm_start, result_);
    Finish(p);
  }
  result_.timings.setup_s = setup_time_s_;
  result_.timings.solve_s = Now() - t_start;
  return result_;
}

void Solver::Finish(const Problem& p) {
  if (!xs_are_rollout_) p.Rollout(result_.traj, *data_);
  result_.cost = xs_are_rollout_ && objective_is_cost_ ? result_.objective : p.Evaluate(result_.traj);
  // Bounds and path constraints on the rollout, without allocating.
  // A non-finite command or constraint value counts as an infinite violation (std::max would drop NaN).
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double worst = 0;
  for (int k = 0; k < p.N; ++k)
    for (int i = 0; i < p.nu(); ++i) {
      const double u = result_.traj.us[k][i];
      worst = std::isfinite(u) ? std::max({worst, p.u_min[i] - u, u - p.u_max[i]}) : kInf;
    }
  for (const auto& c : p.constraints) {
    for (int k = 0; k < p.N; ++k) {
      auto g = violation_scratch_.head(c->n_stage());
      c->Stage(p.View(k), result_.traj.xs[k], result_.traj.us[k], g);
      if (g.size()) worst = g.allFinite() ? std::max(worst, g.maxCoeff()) : kInf;
    }
    if (c->n_terminal() > 0) {
      auto g = violation_scratch_.head(c->n_terminal());
      c->Terminal(p.View(p.N), result_.traj.xs[p.N], g);
      worst = g.allFinite() ? std::max(worst, g.maxCoeff()) : kInf;
    }
  }
  result_.max_constraint_violation = worst;
  if (!std::isfinite(result_.cost) && IsSuccess(result_.status)) {
    result_.status = SolveStatus::kNonFinite;
    result_.message = "final cost is not finite";
  }
}

void Solver::SolveOneBlock(int b) {
  const Problem& p = *block_problem_;
  const Problem& block = p.blocks[b];
  const int nx = block.nx(), nu = block.nu(), xo = p.block_layout.x[b], uo = p.block_layout.u[b];
  // Slice the warm start (no allocation: sized at Setup).
  if (block_warm_start_) {
    Trajectory& w = block_warm_[b];
    w.xs.resize(p.N + 1);
    w.us.resize(p.N);
    for (int k = 0; k <= p.N; ++k) w.xs[k] = block_warm_start_->xs[k].segment(xo, nx);
    for (int k = 0; k < p.N; ++k) w.us[k] = block_warm_start_->us[k].segment(uo, nu);
  }
  const SolveResult& r = block_solvers_[b]->Solve(block, block_warm_start_ ? &block_warm_[b] : nullptr);
  // Scatter into the stacked trajectory and gains: each block owns its rows.
  for (int k = 0; k <= p.N; ++k) result_.traj.xs[k].segment(xo, nx) = r.traj.xs[k];
  for (int k = 0; k < p.N; ++k) {
    result_.traj.us[k].segment(uo, nu) = r.traj.us[k];
    if (r.has_gains)
      for (int i = 0; i < nu; ++i) result_.K.Row(k, uo + i) = r.K.Row(k, i);
  }
}

void Solver::SolveBlocks(const Problem& p, const Trajectory* warm_start) {
  const int nb = static_cast<int>(block_solvers_.size());
  block_problem_ = &p;
  block_warm_start_ = warm_start;
  pool_->Run(nb, block_task_);
  // Reduce: cost, status, iterations and timings over the blocks.
  result_.status = SolveStatus::kConverged;
  result_.cost = 0;
  result_.objective = 0;
  result_.max_constraint_violation = 0;
  result_.has_gains = true;
  for (int b = 0; b < nb; ++b) {
    const SolveResult& r = block_solvers_[b]->last_result();
    result_.has_gains = result_.has_gains && r.has_gains;
    if (Severity(r.status) > Severity(result_.status)) {
      result_.status = r.status;
      result_.message = r.message;
    }
    result_.cost += r.cost;
    result_.objective += r.objective;
    result_.iterations = std::max(result_.iterations, r.iterations);
    result_.max_constraint_violation = std::max(result_.max_constraint_violation, r.max_constraint_violation);
    result_.timings.model_s += r.timings.model_s;
    result_.timings.linear_algebra_s += r.timings.linear_algebra_s;
  }
}

}  // namespace pneuma
