#pragma once
// The DDP iteration shared by iLQG, box-DDP and (inside its outer loop)
// AL-DDP: Gauss-Newton backward pass with Levenberg-Marquardt regularization
// on Vxx (Tassa, Erez & Todorov, IROS 2012), backtracking line search on the
// feed-forward term accepted by the ratio of actual to expected reduction.
// Control limits are either clamped in the forward pass only (iLQG) or handled
// by the box QP in the backward pass (Tassa, Mansard & Todorov, ICRA 2014).
//
// The iteration itself lives in ddp_kernel.h, written once as a template on
// the state and control dimensions. DdpCore picks the instantiation at Setup:
// fixed-size arithmetic for the chamber block shape (nx = 2, nu = 1: every
// block of a separable hand problem) and the joint (6, 2), run-time sizes for
// everything else.
#include <memory>

#include "pneuma/problems/ocp.h"
#include "pneuma/solvers/ddp/augmented_lagrangian.h"
#include "pneuma/solvers/result.h"
#include "pneuma/solvers/solver.h"

namespace pneuma {

enum class ControlLimits {
  kClampInForwardPass,  ///< iLQG baseline: the backward pass ignores bounds
  kBoxQp,               ///< box-DDP: projected-Newton QP on Quu
};

/// Settings of the DDP iteration itself (units: mu in the units of Vxx).
struct DdpSettings {
  double mu_init = 0.0;      ///< start unregularized: exact Newton steps on LQ problems
  double mu_min = 1e-6;      ///< below this mu snaps to 0
  double mu_max = 1e10;      ///< regularization_limit beyond this
  double mu_factor = 1.6;    ///< growth of the adaptive schedule
  int line_search_steps = 11;    ///< alpha = 10^linspace(0, -3, steps)
  double min_reduction_ratio = 1e-4;  ///< accept when actual/expected > this
};

/// What DdpCore needs of a kernel instantiation.
class DdpIteration {
 public:
  virtual ~DdpIteration() = default;
  virtual void Run(const Problem& p, const Trajectory* warm_start, const SolverSettings& s, const DdpSettings& ds,
                   int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r) = 0;
  virtual double cost() const = 0;
  /// True when this instantiation runs on compile-time sizes (for benchmarks).
  virtual bool fixed_size() const = 0;
};

class DdpCore {
 public:
  DdpCore();
  ~DdpCore();
  DdpCore(DdpCore&&) noexcept;
  DdpCore& operator=(DdpCore&&) noexcept;

  /// Sizes every workspace for problems shaped like p with N <= max_n.
  void Setup(const Problem& p, int max_n, ControlLimits limits);

  /// Runs DDP iterations from the warm start (or u = 0), both projected onto
  /// the bounds. `al` adds augmented-Lagrangian terms to the cost when set.
  /// `max_iterations` caps this call (AL-DDP runs it per outer iteration).
  /// Writes status, iterations, trace (appends), trajectory and gains into r.
  void Run(const Problem& p, const Trajectory* warm_start, const SolverSettings& s, const DdpSettings& ds,
           int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r);

  /// Total (augmented) cost of the current trajectory.
  double cost() const;
  bool fixed_size() const;

 private:
  std::unique_ptr<DdpIteration> impl_;
};

}  // namespace pneuma
