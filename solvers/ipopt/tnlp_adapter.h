#pragma once
// Ipopt::TNLP over a Transcription: forwards the callbacks, turns NaN/inf
// and exceptions from the models into `return false` (Ipopt then cuts the
// step or reports Invalid_Number_Detected; it never crashes), records the
// per-iteration trace and keeps the last primal-dual solution for warm starts.
// Internal to solvers/ipopt/.
#include <vector>

#include "pneuma/solvers/ipopt/ipopt_headers.h"
#include "pneuma/solvers/ipopt/status_map.h"
#include "pneuma/solvers/ipopt/transcription.h"
#include "pneuma/solvers/result.h"

namespace pneuma::ipopt {

/// The last solution Ipopt finalized: primal z, bound multipliers, constraint multipliers.
struct PrimalDual {
  int n = -1, m = -1;
  std::vector<double> z, z_l, z_u, lambda;
  bool finite = false;   ///< every entry finite: usable for a warm start
};

/// Per-solve inputs and outputs shared between the backend and the adapter.
struct SolveContext {
  const std::vector<double>* z_start = nullptr;  ///< primal starting point (n)
  bool use_saved_duals = false;                  ///< initialise z_L, z_U, lambda from `last`
  double t_start = 0;                            ///< steady-clock seconds
  double time_limit_s = 1e9;                     ///< wall clock
  std::vector<IterationRecord>* trace = nullptr;
  // Outputs.
  StatusContext flags;
  bool finalized = false;
  double final_objective = 0;
  double model_s = 0;  ///< time in model evaluations (dynamics, cost, constraints)
};

class TnlpAdapter final : public Ipopt::TNLP {
 public:
  TnlpAdapter(Transcription& nlp, SolveContext& context, PrimalDual& last)
      : nlp_(nlp), ctx_(context), last_(last) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override;
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override;
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* z_L,
                          Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda, Ipopt::Number* lambda) override;
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number& obj_value) override;
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number* grad_f) override;
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m, Ipopt::Number* g) override;
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m, Ipopt::Index nele_jac,
                  Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override;
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number obj_factor, Ipopt::Index m,
              const Ipopt::Number* lambda, bool new_lambda, Ipopt::Index nele_hess, Ipopt::Index* iRow,
              Ipopt::Index* jCol, Ipopt::Number* values) override;
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                         const Ipopt::Number* g, const Ipopt::Number* lambda, Ipopt::Number obj_value,
                         const Ipopt::IpoptData* ip_data, Ipopt::IpoptCalculatedQuantities* ip_cq) override;
  bool intermediate_callback(Ipopt::AlgorithmMode mode, Ipopt::Index iter, Ipopt::Number obj_value,
                             Ipopt::Number inf_pr, Ipopt::Number inf_du, Ipopt::Number mu, Ipopt::Number d_norm,
                             Ipopt::Number regularization_size, Ipopt::Number alpha_du, Ipopt::Number alpha_pr,
                             Ipopt::Index ls_trials, const Ipopt::IpoptData* ip_data,
                             Ipopt::IpoptCalculatedQuantities* ip_cq) override;

 private:
  /// Runs a model evaluation: times it, maps false (non-finite) and exceptions to flags.
  template <class F>
  bool Guard(F&& evaluate);

  Transcription& nlp_;
  SolveContext& ctx_;
  PrimalDual& last_;
};

/// Steady-clock seconds.
double NowSeconds();

}  // namespace pneuma::ipopt
