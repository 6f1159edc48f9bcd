// The Ipopt transcriptions' derivatives against central differences at
// seeded random points: objective gradient, constraint Jacobian and the
// Hessian of the Lagrangian (obj_factor * f + lambda^T c), for multiple
// shooting and both collocation schemes, on the chamber and joint models.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/ipopt/collocation.h"
#include "pneuma/solvers/ipopt/multiple_shooting.h"

namespace pneuma::ipopt {
namespace {

struct Case {
  std::string name;
  std::unique_ptr<Transcription> nlp;
};

Problem Build(const std::string& name, Penalty penalty, bool constraints) {
  ProblemConfig c = ShippedProblemConfig(name);
  c.cost.penalty = penalty;
  c.N = 6;
  if (constraints) {
    c.constraints.has_p_max = true;
    c.constraints.p_max_kPa = 480;
    c.constraints.has_du_max = true;
    c.constraints.du_max = 0.05;
  }
  return BuildProblem(c);
}

std::unique_ptr<Transcription> Make(const std::string& kind, const Problem& p) {
  if (kind == "ms") return std::make_unique<ShootingTranscription>();
  std::vector<int> role;
  EXPECT_EQ(ClassifyStates(p, &role), "");
  return std::make_unique<CollocationTranscription>(
      kind == "hs" ? CollocationScheme::kHermiteSimpson : CollocationScheme::kTrapezoidal, role);
}

// Dense matrix from triplets (Hessian: lower triangle mirrored).
Eigen::MatrixXd Dense(const TripletSink& s, const std::vector<double>& v, int rows, int cols, bool symmetric) {
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(rows, cols);
  for (int e = 0; e < s.nnz(); ++e) {
    M(s.rows()[e], s.cols()[e]) += v[e];
    if (symmetric && s.rows()[e] != s.cols()[e]) M(s.cols()[e], s.rows()[e]) += v[e];
  }
  return M;
}

void CheckDerivatives(const Problem& p, const std::string& kind, unsigned seed) {
  SCOPED_TRACE(p.name + " " + kind + " seed " + std::to_string(seed));
  auto nlp = Make(kind, p);
  nlp->Bind(p, true);
  const int n = nlp->n(), m = nlp->m();
  std::vector<double> z(n), lambda(m);
  nlp->InitialPoint(nullptr, z.data());
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (double& v : z) v += 0.02 * U(rng);  // perturbed rollout: inside every model's range
  for (double& l : lambda) l = U(rng);
  const double sigma = 0.7;

  std::vector<double> grad(n), c(m), cp(m), cm(m), gp(n), gm(n), jac(nlp->jacobian().nnz()),
      hess(nlp->hessian().nnz());
  ASSERT_TRUE(nlp->Gradient(z.data(), grad.data()));
  ASSERT_TRUE(nlp->Jacobian(z.data(), jac.data()));
  ASSERT_TRUE(nlp->Hessian(z.data(), sigma, lambda.data(), hess.data()));
  const Eigen::MatrixXd J = Dense(nlp->jacobian(), jac, m, n, false);
  const Eigen::MatrixXd H = Dense(nlp->hessian(), hess, n, n, true);
  for (int e = 0; e < nlp->hessian().nnz(); ++e) ASSERT_GE(nlp->hessian().rows()[e], nlp->hessian().cols()[e]);

  Eigen::MatrixXd Jfd(m, n), Hfd(n, n);
  Eigen::VectorXd gfd(n);
  auto lagrangian_gradient = [&](std::vector<double>& zz, std::vector<double>& out) {
    // grad(sigma f + lambda^T c) = sigma grad f + J^T lambda
    std::vector<double> gj(n), vj(nlp->jacobian().nnz());
    ASSERT_TRUE(nlp->Gradient(zz.data(), gj.data()));
    ASSERT_TRUE(nlp->Jacobian(zz.data(), vj.data()));
    const Eigen::MatrixXd Jz = Dense(nlp->jacobian(), vj, m, n, false);
    const Eigen::VectorXd g = sigma * Eigen::Map<Eigen::VectorXd>(gj.data(), n) +
                              Jz.transpose() * Eigen::Map<Eigen::VectorXd>(lambda.data(), m);
    for (int i = 0; i < n; ++i) out[i] = g[i];
  };
  for (int i = 0; i < n; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(z[i]));
    std::vector<double> zp = z, zm = z;
    zp[i] += h;
    zm[i] -= h;
    double fp, fm;
    ASSERT_TRUE(nlp->Objective(zp.data(), fp));
    ASSERT_TRUE(nlp->Objective(zm.data(), fm));
    gfd[i] = (fp - fm) / (2 * h);
    ASSERT_TRUE(nlp->Constraints(zp.data(), cp.data()));
    ASSERT_TRUE(nlp->Constraints(zm.data(), cm.data()));
    for (int r = 0; r < m; ++r) Jfd(r, i) = (cp[r] - cm[r]) / (2 * h);
    lagrangian_gradient(zp, gp);
    lagrangian_gradient(zm, gm);
    for (int r = 0; r < n; ++r) Hfd(r, i) = (gp[r] - gm[r]) / (2 * h);
  }
  const Eigen::VectorXd g = Eigen::Map<Eigen::VectorXd>(grad.data(), n);
  auto rel = [](const auto& a, const auto& b) { return (a - b).template lpNorm<Eigen::Infinity>() / std::max(1.0, b.template lpNorm<Eigen::Infinity>()); };
  EXPECT_LT(rel(g, gfd), 1e-6);
  EXPECT_LT(rel(J, Jfd), 1e-6);
  EXPECT_LT(rel(H, Hfd), 1e-5) << "H\n" << H << "\nHfd\n" << Hfd;
}

TEST(IpoptTranscription, DerivativesMatchCentralDifferences) {
  for (const char* problem : {"chamber-sine", "chamber-thinplate", "joint-1dof"})
    for (Penalty pen : {Penalty::kQuadratic, Penalty::kSmoothAbs})
      for (bool constraints : {false, true}) {
        const Problem p = Build(problem, pen, constraints);
        for (const char* kind : {"ms", "hs", "trap"}) CheckDerivatives(p, kind, 7);
      }
}

}  // namespace
}  // namespace pneuma::ipopt
