#pragma once
// The one interface every backend implements. Public entry points are
// non-virtual: they validate and time, then call DoSetup / DoSolve.
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pneuma/problems/ocp.h"
#include "pneuma/solvers/result.h"

namespace pneuma {

class BlockPool;

/// How a separable problem (Problem::blocks) is solved.
enum class BlockMode {
  kBlocks,   ///< one instance of the same backend per block (in parallel with threads > 1)
  kStacked,  ///< the stacked dense problem, as one
};

/// Settings every backend shares; backend-specific ones live in the backend.
struct SolverSettings {
  int max_iterations = 200;
  double tolerance = 1e-9;           ///< relative cost change / KKT tolerance
  double gradient_tolerance = 1e-7;  ///< feed-forward (DDP) or dual (Ipopt) tolerance
  double time_limit_s = 1e9;         ///< wall-clock limit per Solve [s]
  int verbosity = 0;                 ///< 0 silent; backends never print in their loops
  BlockMode block_mode = BlockMode::kBlocks;
  int threads = 1;                   ///< block path: worker threads (results identical for any count)
};

class Solver {
 public:
  explicit Solver(SolverSettings settings = {});
  virtual ~Solver();
  Solver(const Solver&) = delete;
  Solver& operator=(const Solver&) = delete;

  virtual std::string name() const = 0;
  /// Empty when this backend can solve p, else why not. On the block path
  /// (separable p, BlockMode::kBlocks) every block is asked instead of the stack.
  std::string ExplainUnsupported(const Problem& p) const;

  /// Sets a setting from text (CLI --set key=value). Throws std::invalid_argument
  /// naming the valid keys on an unknown key or a bad value.
  void Set(const std::string& key, const std::string& value);
  /// Every setting with its current value (for result files).
  std::map<std::string, std::string> DescribeSettings() const;

  /// Allocates every workspace for problems shaped like p with N <= max_horizon
  /// (0: p.N). The only call that allocates. Throws on an unsupported problem.
  void Setup(const Problem& p, int max_horizon = 0);
  /// Solves p (same shape as at Setup) from the warm start (nullptr: u = 0, or
  /// the projection of the warm start onto the bounds where a backend needs it).
  /// The returned reference stays valid until the next Solve or Setup.
  const SolveResult& Solve(const Problem& p, const Trajectory* warm_start = nullptr);

  const SolverSettings& settings() const { return settings_; }
  SolverSettings& mutable_settings() { return settings_; }
  const SolveResult& last_result() const { return result_; }

 protected:
  /// The backend's own support check for one (non-block) problem.
  virtual std::string DoExplainUnsupported(const Problem& p) const;
  virtual void DoSetup(const Problem& p, int max_horizon) = 0;
  /// Fills r: status, us (and xs), iterations, trace, gains. The base then
  /// rolls us out through F (unless xs_are_rollout) and evaluates J and violations.
  virtual void DoSolve(const Problem& p, const Trajectory* warm_start, SolveResult& r) = 0;
  /// A fresh, not-set-up instance with the same settings (for the block path).
  virtual std::unique_ptr<Solver> Clone() const = 0;
  virtual bool SetBackendOption(const std::string& key, const std::string& value);
  virtual void DescribeBackendSettings(std::map<std::string, std::string>& out) const;
  /// Set by backends whose xs already are the rollout of us through F.
  bool xs_are_rollout_ = false;
  /// Set by backends whose r.objective is J of those xs, us computed as
  /// Problem::Evaluate does (same terms, same order): Finish skips the re-evaluation.
  bool objective_is_cost_ = false;
  SolverSettings settings_;

 private:
  void SolveBlocks(const Problem& p, const Trajectory* warm_start);
  void Finish(const Problem& p);

  SolveResult result_;
  bool setup_done_ = false;
  int setup_nx_ = 0, setup_nu_ = 0, setup_max_n_ = 0;
  double setup_time_s_ = 0;
  std::unique_ptr<DynamicsData> data_;
  Eigen::VectorXd violation_scratch_;
  // Block path.
  std::vector<std::unique_ptr<Solver>> block_solvers_;
  std::vector<Trajectory> block_warm_;
  std::unique_ptr<BlockPool> pool_;
  const Problem* block_problem_ = nullptr;
  const Trajectory* block_warm_start_ = nullptr;
  // Each block task slices its warm start in and writes its result out, so
  // the copies run on the pool's threads too.
  void SolveOneBlock(int b);
  std::function<void(int)> block_task_;  // built once in the constructor: no allocation per solve
};

/// Parses "true/false", numbers and enums for Set(); throws naming the key.
double ParseNumber(const std::string& key, const std::string& value);
int ParseInt(const std::string& key, const std::string& value);

}  // namespace pneuma
