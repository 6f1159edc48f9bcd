#pragma once
// A seeded linear-quadratic problem and its discrete Riccati solution: the
// oracle every DDP backend must reproduce in one iteration.
#include <Eigen/Dense>
#include <random>

#include "pneuma/problems/chamber_dynamics.h"
#include "pneuma/problems/ocp.h"
#include "pneuma/problems/tracking_cost.h"

namespace pneuma::testing {

struct LqCase {
  Eigen::MatrixXd A, B, Q, R, Qf;
  Problem problem;
};

inline LqCase MakeLqProblem(int nx, int nu, int N, unsigned seed, double bound = 1e6) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(nx, nx), B(nx, nu), Q(nx, nx), R(nu, nu);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nx; ++j) A(i, j) += 0.1 * U(rng);
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < nu; ++j) B(i, j) = U(rng);
  Eigen::MatrixXd M = Eigen::MatrixXd::NullaryExpr(nx, nx, [&] { return U(rng); });
  Q = M * M.transpose() + Eigen::MatrixXd::Identity(nx, nx);
  Eigen::MatrixXd S = Eigen::MatrixXd::NullaryExpr(nu, nu, [&] { return U(rng); });
  R = S * S.transpose() + 0.5 * Eigen::MatrixXd::Identity(nu, nu);
  Problem p;
  p.name = "lq";
  p.N = N;
  p.dt = 0.01;
  p.dynamics = MakeLinearDynamics(A, B);
  p.cost = MakeQuadraticCost(Q, R, 2.0 * Q, Eigen::VectorXd::Zero(nx));
  p.x0 = Eigen::VectorXd::NullaryExpr(nx, [&] { return 3.0 * U(rng); });
  p.u_min = Eigen::VectorXd::Constant(nu, -bound);
  p.u_max = Eigen::VectorXd::Constant(nu, bound);
  p.Resample();
  return LqCase{A, B, Q, R, 2.0 * Q, p};
}

/// Optimal controls of the LQ problem by the backward Riccati recursion.
inline std::vector<Eigen::VectorXd> RiccatiControls(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                                                    const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                                                    const Eigen::MatrixXd& Qf, const Eigen::VectorXd& x0, int N) {
  std::vector<Eigen::MatrixXd> K(N);
  Eigen::MatrixXd P = Qf;
  for (int k = N - 1; k >= 0; --k) {
    const Eigen::MatrixXd H = R + B.transpose() * P * B;
    K[k] = -H.ldlt().solve(B.transpose() * P * A);
    P = Q + A.transpose() * P * A + A.transpose() * P * B * K[k];
    P = 0.5 * (P + P.transpose()).eval();
  }
  std::vector<Eigen::VectorXd> us(N);
  Eigen::VectorXd x = x0;
  for (int k = 0; k < N; ++k) {
    us[k] = K[k] * x;
    x = A * x + B * us[k];
  }
  return us;
}

}  // namespace pneuma::testing
