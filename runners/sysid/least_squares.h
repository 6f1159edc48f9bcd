#pragma once
// Bounded nonlinear least squares, min_theta 0.5 ||r(theta)||^2 subject to
// lower <= theta <= upper, solved by Ipopt (interior point) with the exact
// gradient J^T r and the Gauss-Newton Hessian J^T J. The residual function
// supplies r and, on request, its exact Jacobian J (the fits use AutoDiff).
//
// Ipopt works on theta / scale (scale: the typical magnitude of each
// parameter) and on the mean cost 0.5 ||r||^2 / m, so its tolerances mean
// the same whatever the units and the number of residuals. The solve runs
// through ipopt::RunTnlp, under the process-wide lock every Ipopt use shares.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

namespace pneuma::sysid {

/// r (size m) at theta (size n), and J (m x n, dr/dtheta) when jac is not null.
using ResidualFunction = std::function<void(const Eigen::VectorXd& theta, Eigen::VectorXd& r, Eigen::MatrixXd* jac)>;

struct LeastSquaresProblem {
  int num_params = 0;
  int num_residuals = 0;
  ResidualFunction residuals;
  Eigen::VectorXd lower;  ///< size n; -inf allowed
  Eigen::VectorXd upper;  ///< size n; +inf allowed
  Eigen::VectorXd scale;  ///< size n, > 0: typical |theta_i| (empty: all 1)
  std::vector<std::string> names;  ///< size n, for messages
};

struct LeastSquaresOptions {
  int max_iterations = 200;
  double tolerance = 1e-10;    ///< Ipopt tol on the scaled problem
  double time_limit_s = 600;   ///< wall-clock limit of one fit [s]
  int print_level = 0;         ///< Ipopt print_level (0: silent)
};

struct LeastSquaresResult {
  Eigen::VectorXd theta;      ///< the optimum (or the last iterate)
  Eigen::VectorXd residuals;  ///< r(theta)
  Eigen::MatrixXd jacobian;   ///< J(theta)
  double cost = 0;            ///< 0.5 ||r||^2
  double initial_cost = 0;    ///< at theta0
  int iterations = 0;
  std::string status;         ///< Ipopt's return status, e.g. "Solve_Succeeded"
  bool converged = false;     ///< Solve_Succeeded or Solved_To_Acceptable_Level
  std::vector<bool> at_bound; ///< theta_i within 1e-6 (scaled) of a bound
};

/// Throws std::invalid_argument for inconsistent sizes, theta0 outside the
/// bounds or a non-finite residual at theta0; otherwise returns the outcome
/// (a failed optimization is a status, not an exception).
LeastSquaresResult SolveLeastSquares(const LeastSquaresProblem& problem, const Eigen::VectorXd& theta0,
                                     const LeastSquaresOptions& options = {});

}  // namespace pneuma::sysid
