#pragma once
// What ipopt-ms and ipopt-dircol share: one IpoptApplication created in
// DoSetup, options from SolverSettings and the backend keys, the solve
// itself (status mapping, trace, statistics) and the primal-dual warm start.
// Ipopt types stay behind IpoptSession (defined in ipopt_backend.cc).
//
// Allocation: Setup allocates the transcription's workspaces and sparsity and
// the IpoptApplication. Every Solve still allocates inside Ipopt (its
// iterate vectors, the KKT matrix and MUMPS's factors are built per
// OptimizeTNLP call), in the options list (string values), in the stored
// primal-dual vectors when the NLP size changes, in native_name, and in
// Transcription::Bind when the horizon changed since the last solve. The
// model evaluations themselves (dynamics, cost, constraints, sparsity
// replay) do not allocate.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "pneuma/solvers/solver.h"

namespace pneuma::ipopt {

class Transcription;
struct IpoptSession;

enum class HessianMode {
  kExact,  ///< exact sparse Hessian of the Lagrangian
  kLbfgs,  ///< Ipopt's limited-memory quasi-Newton (hessian_approximation limited-memory)
};

/// The Ipopt keys of Solver::Set (see SetBackendOption).
struct IpoptOptions {
  HessianMode hessian = HessianMode::kExact;  ///< hessian: exact | lbfgs
  std::string linear_solver = "mumps";        ///< linear_solver: mumps | ma27 | ma57 | ma77 | ma86 | ma97 | pardiso | wsmp
  std::string mu_strategy = "adaptive";       ///< mu_strategy: adaptive | monotone (ipopt-dircol defaults to monotone)
  bool warm_start = true;                     ///< warm_start: reuse the last multipliers when a warm start is given
  int print_level = -1;                       ///< print_level: 0..12, taken at Setup; -1 maps verbosity (0 -> 0, 1 -> 3, 2+ -> 5)
};

class IpoptBackend : public Solver {
 public:
  IpoptBackend(SolverSettings s, IpoptOptions o);
  ~IpoptBackend() override;
  const IpoptOptions& ipopt_options() const { return options_; }

 protected:
  void DoSetup(const Problem& p, int max_horizon) final;
  void DoSolve(const Problem& p, const Trajectory* warm_start, SolveResult& r) final;
  bool SetBackendOption(const std::string& key, const std::string& value) override;
  void DescribeBackendSettings(std::map<std::string, std::string>& out) const override;

  /// A fresh (unbound) transcription for problems shaped like p.
  virtual std::unique_ptr<Transcription> MakeTranscription(const Problem& p) const = 0;
  /// Why the exact Hessian is unavailable for p (empty: it is available).
  virtual std::string WhyNoExactHessian(const Problem& p) const = 0;

 private:
  void ApplyOptions(bool warm_duals);

  IpoptOptions options_;
  bool exact_ = true;         // the Hessian mode in effect for the set-up problem
  std::string hessian_note_;  // why exact was replaced by L-BFGS ("" when it was not)
  std::vector<double> z_start_;
  std::unique_ptr<Transcription> nlp_;
  std::unique_ptr<IpoptSession> session_;  // last: released first
};

}  // namespace pneuma::ipopt
