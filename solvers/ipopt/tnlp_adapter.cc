#include "pneuma/solvers/ipopt/tnlp_adapter.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <limits>

namespace pneuma::ipopt {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

template <class F>
bool TnlpAdapter::Guard(F&& evaluate) {
  const double t = NowSeconds();
  bool ok = false;
  try {
    ok = evaluate();
    if (!ok) ctx_.flags.saw_non_finite = true;
  } catch (const std::exception&) {
    ctx_.flags.saw_exception = true;  // e.g. a model without second derivatives: a status, never a crash
  }
  ctx_.model_s += NowSeconds() - t;
  return ok;
}

bool TnlpAdapter::get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                               IndexStyleEnum& index_style) {
  n = nlp_.n();
  m = nlp_.m();
  nnz_jac_g = nlp_.jacobian().nnz();
  nnz_h_lag = nlp_.hessian().nnz();
  index_style = C_STYLE;
  return true;
}

bool TnlpAdapter::get_bounds_info(Ipopt::Index, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index,
                                  Ipopt::Number* g_l, Ipopt::Number* g_u) {
  nlp_.Bounds(x_l, x_u, g_l, g_u);
  return true;
}

bool TnlpAdapter::get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z, Ipopt::Number* z_L,
                                     Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda, Ipopt::Number* lambda) {
  if (init_x) std::copy(ctx_.z_start->begin(), ctx_.z_start->end(), x);
  if (init_z || init_lambda) {
    if (!ctx_.use_saved_duals || last_.n != n || last_.m != m) return false;
    if (init_z) {
      std::copy(last_.z_l.begin(), last_.z_l.end(), z_L);
      std::copy(last_.z_u.begin(), last_.z_u.end(), z_U);
    }
    if (init_lambda) std::copy(last_.lambda.begin(), last_.lambda.end(), lambda);
  }
  return true;
}

bool TnlpAdapter::eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& obj_value) {
  return Guard([&] { return nlp_.Objective(x, obj_value); });
}

bool TnlpAdapter::eval_grad_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number* grad_f) {
  return Guard([&] { return nlp_.Gradient(x, grad_f); });
}

bool TnlpAdapter::eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) {
  return Guard([&] { return nlp_.Constraints(x, g); });
}

bool TnlpAdapter::eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index,
                             Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) {
  if (!values) {
    std::copy(nlp_.jacobian().rows().begin(), nlp_.jacobian().rows().end(), iRow);
    std::copy(nlp_.jacobian().cols().begin(), nlp_.jacobian().cols().end(), jCol);
    return true;
  }
  return Guard([&] { return nlp_.Jacobian(x, values); });
}

bool TnlpAdapter::eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number obj_factor, Ipopt::Index,
                         const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* iRow, Ipopt::Index* jCol,
                         Ipopt::Number* values) {
  if (!values) {
    std::copy(nlp_.hessian().rows().begin(), nlp_.hessian().rows().end(), iRow);
    std::copy(nlp_.hessian().cols().begin(), nlp_.hessian().cols().end(), jCol);
    return true;
  }
  return Guard([&] { return nlp_.Hessian(x, obj_factor, lambda, values); });
}

// Allocates when the NLP size changed since the last solve (the stored vectors grow).
void TnlpAdapter::finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x,
                                    const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                                    const Ipopt::Number*, const Ipopt::Number* lambda, Ipopt::Number obj_value,
                                    const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) {
  last_.n = n;
  last_.m = m;
  last_.z.assign(x, x + n);
  last_.z_l.assign(z_L, z_L + n);
  last_.z_u.assign(z_U, z_U + n);
  last_.lambda.assign(lambda, lambda + m);
  auto finite = [](const std::vector<double>& v) {
    return std::all_of(v.begin(), v.end(), [](double a) { return std::isfinite(a); });
  };
  last_.finite = finite(last_.z) && finite(last_.z_l) && finite(last_.z_u) && finite(last_.lambda);
  ctx_.finalized = true;
  ctx_.final_objective = obj_value;
}

// Trace: cost = Ipopt's objective, regularization = log10(mu), max_violation = inf_pr.
bool TnlpAdapter::intermediate_callback(Ipopt::AlgorithmMode, Ipopt::Index iter, Ipopt::Number obj_value,
                                        Ipopt::Number inf_pr, Ipopt::Number, Ipopt::Number mu, Ipopt::Number,
                                        Ipopt::Number, Ipopt::Number, Ipopt::Number alpha_pr, Ipopt::Index,
                                        const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) {
  const double elapsed = NowSeconds() - ctx_.t_start;
  if (ctx_.trace) {
    IterationRecord rec;
    rec.iteration = iter;
    rec.cost = obj_value;
    rec.step = alpha_pr;
    rec.regularization = mu > 0 ? std::log10(mu) : -std::numeric_limits<double>::infinity();
    rec.max_violation = inf_pr;
    rec.wall_time_s = elapsed;
    ctx_.trace->push_back(rec);  // reserved at Setup for max_iterations + 2 rows
  }
  if (elapsed > ctx_.time_limit_s) {
    ctx_.flags.stopped_for_time = true;
    return false;  // Ipopt returns User_Requested_Stop
  }
  return true;
}

}  // namespace pneuma::ipopt
