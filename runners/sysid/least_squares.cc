#include "pneuma/runners/sysid/least_squares.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "pneuma/solvers/ipopt/run_tnlp.h"
#include "pneuma/solvers/ipopt/status_map.h"

namespace pneuma::sysid {
namespace {

constexpr double kIpoptInf = 1e19;

/// min 0.5/m ||r(scale .* x)||^2 over x, bounds divided by scale.
class LeastSquaresTnlp final : public Ipopt::TNLP {
 public:
  LeastSquaresTnlp(const LeastSquaresProblem& p, const Eigen::VectorXd& scale, const Eigen::VectorXd& x0)
      : p_(p), scale_(scale), x0_(x0), weight_(1.0 / std::max(1, p.num_residuals)) {}

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g, Ipopt::Index& nnz_h_lag,
                    IndexStyleEnum& index_style) override {
    n = p_.num_params;
    m = 0;
    nnz_jac_g = 0;
    nnz_h_lag = n * (n + 1) / 2;
    index_style = C_STYLE;
    return true;
  }
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index, Ipopt::Number*,
                       Ipopt::Number*) override {
    for (int i = 0; i < n; ++i) {
      x_l[i] = std::isfinite(p_.lower[i]) ? p_.lower[i] / scale_[i] : -kIpoptInf;
      x_u[i] = std::isfinite(p_.upper[i]) ? p_.upper[i] / scale_[i] : kIpoptInf;
    }
    return true;
  }
  bool get_starting_point(Ipopt::Index n, bool, Ipopt::Number* x, bool, Ipopt::Number*, Ipopt::Number*,
                          Ipopt::Index, bool, Ipopt::Number*) override {
    for (int i = 0; i < n; ++i) x[i] = x0_[i];
    return true;
  }
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number& obj) override {
    if (!Evaluate(n, x, new_x, false)) return false;
    obj = 0.5 * weight_ * r_.squaredNorm();
    return true;
  }
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number* grad) override {
    if (!Evaluate(n, x, new_x, true)) return false;
    const Eigen::VectorXd g = weight_ * (J_.transpose() * r_);
    for (int i = 0; i < n; ++i) grad[i] = g[i] * scale_[i];
    return true;
  }
  bool eval_g(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Number*) override { return true; }
  bool eval_jac_g(Ipopt::Index, const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index, Ipopt::Index*, Ipopt::Index*,
                  Ipopt::Number*) override {
    return true;
  }
  bool eval_h(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Number obj_factor, Ipopt::Index,
              const Ipopt::Number*, bool, Ipopt::Index, Ipopt::Index* iRow, Ipopt::Index* jCol,
              Ipopt::Number* values) override {
    if (values == nullptr) {
      int e = 0;
      for (int i = 0; i < n; ++i)
        for (int j = 0; j <= i; ++j, ++e) {
          iRow[e] = i;
          jCol[e] = j;
        }
      return true;
    }
    if (!Evaluate(n, x, new_x, true)) return false;
    const Eigen::MatrixXd H = J_.transpose() * J_;  // Gauss-Newton
    int e = 0;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j <= i; ++j, ++e) values[e] = obj_factor * weight_ * H(i, j) * scale_[i] * scale_[j];
    return true;
  }
  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index n, const Ipopt::Number* x, const Ipopt::Number*,
                         const Ipopt::Number*, Ipopt::Index, const Ipopt::Number*, const Ipopt::Number*,
                         Ipopt::Number, const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    x_final_.resize(n);
    for (int i = 0; i < n; ++i) x_final_[i] = x[i];
  }

  const Eigen::VectorXd& x_final() const { return x_final_; }

 private:
  bool Evaluate(int n, const Ipopt::Number* x, bool new_x, bool need_jac) {
    if (new_x || !have_r_) {
      theta_.resize(n);
      for (int i = 0; i < n; ++i) theta_[i] = x[i] * scale_[i];
      have_r_ = have_j_ = false;
    }
    try {
      if (need_jac && !have_j_) {
        p_.residuals(theta_, r_, &J_);
        have_r_ = have_j_ = true;
      } else if (!have_r_) {
        p_.residuals(theta_, r_, nullptr);
        have_r_ = true;
      }
    } catch (const std::exception&) {
      have_r_ = have_j_ = false;
      return false;
    }
    if (!r_.allFinite() || (have_j_ && !J_.allFinite())) {
      have_r_ = have_j_ = false;
      return false;
    }
    return true;
  }

  const LeastSquaresProblem& p_;
  Eigen::VectorXd scale_, x0_, theta_, x_final_;
  double weight_;
  Eigen::VectorXd r_;
  Eigen::MatrixXd J_;
  bool have_r_ = false, have_j_ = false;
};

void SetOption(Ipopt::IpoptApplication& app, const std::string& key, const std::string& value) {
  if (!app.Options()->SetStringValue(key, value)) throw std::runtime_error("Ipopt rejected option " + key);
}
void SetOption(Ipopt::IpoptApplication& app, const std::string& key, double value) {
  if (!app.Options()->SetNumericValue(key, value)) throw std::runtime_error("Ipopt rejected option " + key);
}
void SetOption(Ipopt::IpoptApplication& app, const std::string& key, int value) {
  if (!app.Options()->SetIntegerValue(key, value)) throw std::runtime_error("Ipopt rejected option " + key);
}

}  // namespace

LeastSquaresResult SolveLeastSquares(const LeastSquaresProblem& p, const Eigen::VectorXd& theta0,
                                     const LeastSquaresOptions& o) {
  const int n = p.num_params;
  if (n < 1 || p.num_residuals < n)
    throw std::invalid_argument(fmt::format("least squares: {} residuals for {} parameters (need at least as many)",
                                            p.num_residuals, n));
  if (theta0.size() != n || p.lower.size() != n || p.upper.size() != n ||
      (p.scale.size() != 0 && p.scale.size() != n) || !p.residuals)
    throw std::invalid_argument("least squares: inconsistent problem sizes");
  const auto name = [&](int i) { return i < static_cast<int>(p.names.size()) ? p.names[i] : fmt::format("theta[{}]", i); };
  Eigen::VectorXd scale = p.scale.size() ? p.scale : Eigen::VectorXd::Ones(n);
  for (int i = 0; i < n; ++i) {
    if (!(scale[i] > 0) || !std::isfinite(scale[i]))
      throw std::invalid_argument(fmt::format("least squares: scale of {} must be > 0", name(i)));
    if (!(theta0[i] >= p.lower[i] && theta0[i] <= p.upper[i]) || !std::isfinite(theta0[i]))
      throw std::invalid_argument(fmt::format("least squares: start {} = {} outside its bounds [{}, {}]", name(i),
                                              theta0[i], p.lower[i], p.upper[i]));
  }
  LeastSquaresResult res;
  {
    Eigen::VectorXd r;
    p.residuals(theta0, r, nullptr);
    if (r.size() != p.num_residuals) throw std::invalid_argument("least squares: residual size differs from num_residuals");
    if (!r.allFinite()) throw std::invalid_argument("least squares: non-finite residuals at the starting point");
    res.initial_cost = 0.5 * r.squaredNorm();
  }

  const Eigen::VectorXd x0 = theta0.cwiseQuotient(scale);
  auto* tnlp_raw = new LeastSquaresTnlp(p, scale, x0);
  Ipopt::SmartPtr<Ipopt::TNLP> tnlp = tnlp_raw;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  SetOption(*app, "print_level", o.print_level);
  SetOption(*app, "sb", std::string("yes"));
  if (app->Initialize(std::string()) != Ipopt::Solve_Succeeded) throw std::runtime_error("Ipopt failed to initialize");
  SetOption(*app, "max_iter", std::max(o.max_iterations, 0));
  SetOption(*app, "tol", o.tolerance);
  SetOption(*app, "acceptable_tol", std::max(1e-6, o.tolerance));
  SetOption(*app, "max_cpu_time", std::clamp(o.time_limit_s, 1e-3, 1e9));
  SetOption(*app, "hessian_approximation", std::string("exact"));  // the Gauss-Newton J^T J
  SetOption(*app, "mu_strategy", std::string("adaptive"));
  SetOption(*app, "bound_push", 1e-8);
  SetOption(*app, "bound_frac", 1e-8);
  const ipopt::TnlpRun run = ipopt::RunTnlp(*app, tnlp);
  ipopt::ReleaseUnderIpoptLock(app);
  res.status = ipopt::IpoptStatusName(run.status);  // the solvers' one table of Ipopt names
  res.converged = run.status == Ipopt::Solve_Succeeded || run.status == Ipopt::Solved_To_Acceptable_Level;
  res.iterations = run.iterations;

  Eigen::VectorXd x = tnlp_raw->x_final().size() == n ? tnlp_raw->x_final() : x0;
  res.theta = x.cwiseProduct(scale);
  for (int i = 0; i < n; ++i) res.theta[i] = std::clamp(res.theta[i], p.lower[i], p.upper[i]);
  p.residuals(res.theta, res.residuals, &res.jacobian);
  if (!res.residuals.allFinite()) {  // keep the start rather than return garbage
    res.theta = theta0;
    p.residuals(res.theta, res.residuals, &res.jacobian);
    res.converged = false;
  }
  res.cost = 0.5 * res.residuals.squaredNorm();
  res.at_bound.resize(n);
  for (int i = 0; i < n; ++i) {
    const double tol = 1e-6 * scale[i];
    res.at_bound[i] = (std::isfinite(p.lower[i]) && res.theta[i] - p.lower[i] < tol) ||
                      (std::isfinite(p.upper[i]) && p.upper[i] - res.theta[i] < tol);
  }
  return res;
}

}  // namespace pneuma::sysid
