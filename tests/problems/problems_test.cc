// Properties of the problem layer, independent of the YAML loader: every
// shipped problem builds and is well-formed, the stacked hand equals its
// blocks, derivatives match central differences at seeded points, the
// references behave as docs/problem-files.md says, the horizon shifts,
// path constraints and MaxViolation.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/chamber_dynamics.h"
#include "pneuma/problems/ocp.h"
#include "pneuma/problems/path_constraints.h"
#include "pneuma/problems/reference.h"
#include "pneuma/problems/registry.h"
#include "pneuma/problems/tracking_cost.h"

namespace pneuma {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kTwoPi = 6.283185307179586;

Problem Build(const std::string& name) { return BuildProblem(ShippedProblemConfig(name)); }

double Uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

/// A random state and control in the physical range of the problem's model:
/// pressures between p_r and p_c (MPa), commands mostly in the valve's active
/// band, memory and joint angle/rate within their usual ranges.
void RandomPoint(const Problem& p, std::mt19937& rng, VectorXd& x, VectorXd& u) {
  x.resize(p.nx());
  u.resize(p.nu());
  const double u_hi = Uniform(rng, 0, 1) < 0.7 ? 0.6 : 2.0;
  for (int i = 0; i < p.nu(); ++i) u[i] = Uniform(rng, -u_hi, u_hi);
  if (p.nx() == 6 && p.nu() == 2) {  // joint: [th, th_dot, p1, p2, w1, w2]
    x << Uniform(rng, -0.4, 0.4), Uniform(rng, -2, 2), Uniform(rng, 0.11, 0.61), Uniform(rng, 0.11, 0.61),
        Uniform(rng, -1, 1), Uniform(rng, -1, 1);
    return;
  }
  for (int a = 0; a < p.nx() / 2; ++a) {  // chambers: [p, w] per actuator
    x[2 * a] = Uniform(rng, 0.11, 0.61);
    x[2 * a + 1] = Uniform(rng, -1, 1);
  }
}

/// Largest |a - b| / (1 + |a|) over the entries.
double RelErr(const MatrixXd& a, const MatrixXd& b) {
  EXPECT_EQ(a.rows(), b.rows());
  EXPECT_EQ(a.cols(), b.cols());
  double e = 0;
  for (int i = 0; i < a.rows(); ++i)
    for (int j = 0; j < a.cols(); ++j) e = std::max(e, std::abs(a(i, j) - b(i, j)) / (1 + std::abs(a(i, j))));
  return e;
}

/// Central differences of Step over z = [x; u]: an nx x (nx + nu) matrix.
MatrixXd FdStep(const Problem& p, const StageView& s, const VectorXd& x, const VectorXd& u, double h,
                DynamicsData& d) {
  const int nx = p.nx(), nu = p.nu();
  MatrixXd J(nx, nx + nu);
  VectorXd xp(nx), xm(nx);
  for (int j = 0; j < nx + nu; ++j) {
    VectorXd x1 = x, x2 = x, u1 = u, u2 = u;
    if (j < nx) {
      x1[j] += h;
      x2[j] -= h;
    } else {
      u1[j - nx] += h;
      u2[j - nx] -= h;
    }
    p.dynamics->Step(s, x1, u1, xp, d);
    p.dynamics->Step(s, x2, u2, xm, d);
    J.col(j) = (xp - xm) / (2 * h);
  }
  return J;
}

/// [fx fu] from StepDiff.
MatrixXd StepJacobian(const Problem& p, const StageView& s, const VectorXd& x, const VectorXd& u, DynamicsData& d,
                      VectorXd* x_next = nullptr) {
  const int nx = p.nx(), nu = p.nu();
  MatrixXd fx = MatrixXd::Constant(nx, nx, std::nan("")), fu = MatrixXd::Constant(nx, nu, std::nan(""));
  VectorXd xn(nx);
  p.dynamics->StepDiff(s, x, u, xn, fx, fu, d);
  if (x_next) *x_next = xn;
  MatrixXd J(nx, nx + nu);
  J << fx, fu;
  return J;
}

// ---- shipped problems --------------------------------------------------------------

TEST(ShippedProblems, EveryOneBuildsAndIsWellFormed) {
  ASSERT_EQ(ShippedProblems().size(), 7u);
  for (const auto& sp : ShippedProblems()) {
    SCOPED_TRACE(sp.name);
    EXPECT_FALSE(sp.description.empty());
    EXPECT_TRUE(IsShippedProblem(sp.name));
    const ProblemConfig c = ShippedProblemConfig(sp.name);
    EXPECT_EQ(c.name, sp.name);
    EXPECT_EQ(c.Explain(), "");
    Problem p;
    ASSERT_NO_THROW(p = BuildProblem(c));
    EXPECT_EQ(p.Explain(), "");
    EXPECT_EQ(p.name, sp.name);
    EXPECT_EQ(p.N, 100);
    EXPECT_EQ(p.dt, 0.005);
    // The rollout of zero commands stays finite.
    Trajectory traj;
    traj.Resize(p.N, p.nx(), p.nu());
    auto data = p.dynamics->CreateData();
    p.Rollout(traj, *data);
    for (const auto& x : traj.xs) ASSERT_TRUE(x.allFinite());
    EXPECT_TRUE(std::isfinite(p.Evaluate(traj)));
  }
  EXPECT_FALSE(IsShippedProblem("chamber-cosine"));
  EXPECT_THROW(ShippedProblemConfig("chamber-cosine"), std::invalid_argument);
}

TEST(ShippedProblems, DimensionsFollowTheSpec) {
  for (const char* name : {"chamber-sine", "chamber-steps", "chamber-random", "chamber-thinplate", "muscle-moving"}) {
    const Problem p = Build(name);
    EXPECT_EQ(p.nx(), 2) << name;
    EXPECT_EQ(p.nu(), 1) << name;
    EXPECT_FALSE(p.separable()) << name;
    EXPECT_NEAR(p.x0[0], 0.101325, 1e-15) << name;  // x0 = [p_r, 0] in MPa
    EXPECT_EQ(p.x0[1], 0.0) << name;
  }
  const Problem j = Build("joint-1dof");
  EXPECT_EQ(j.nx(), 6);
  EXPECT_EQ(j.nu(), 2);
  EXPECT_FALSE(j.separable());
}

TEST(ShippedProblems, BuildRejectsAnInvalidConfig) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  c.dt = -1;
  EXPECT_THROW(BuildProblem(c), std::invalid_argument);
  c = ShippedProblemConfig("chamber-sine");
  c.u_min = 3;
  EXPECT_THROW(BuildProblem(c), std::invalid_argument);
}

// ---- hand-40: the stacked problem and its blocks ----------------------------------------

TEST(Hand40, HasFortyTwoStateBlocks) {
  const Problem p = Build("hand-40");
  ASSERT_TRUE(p.separable());
  EXPECT_EQ(p.blocks.size(), 40u);
  EXPECT_EQ(p.nx(), 80);
  EXPECT_EQ(p.nu(), 40);
  EXPECT_EQ(p.n_ref(), 40);
  EXPECT_EQ(p.n_exo(), 40);
  std::set<double> volumes;
  for (const Problem& b : p.blocks) {
    EXPECT_EQ(b.nx(), 2);
    EXPECT_EQ(b.nu(), 1);
    EXPECT_EQ(b.N, p.N);
    volumes.insert(b.exo[0].v);
  }
  EXPECT_EQ(volumes.size(), 40u);  // each actuator its own measured volume
}

TEST(Hand40, StackedCostOfARolloutIsTheSumOfBlockCosts) {
  const Problem p = Build("hand-40");
  std::mt19937 rng(7);
  Trajectory traj;
  traj.Resize(p.N, p.nx(), p.nu());
  for (auto& u : traj.us)
    for (int i = 0; i < u.size(); ++i) u[i] = Uniform(rng, -0.5, 0.5);
  auto data = p.dynamics->CreateData();
  p.Rollout(traj, *data);
  const double J = p.Evaluate(traj);
  double sum = 0;
  for (size_t b = 0; b < p.blocks.size(); ++b) {
    const Problem& blk = p.blocks[b];
    Trajectory t;
    t.Resize(blk.N, 2, 1);
    for (int k = 0; k < blk.N; ++k) t.us[k] = traj.us[k].segment(b, 1);
    auto bd = blk.dynamics->CreateData();
    blk.Rollout(t, *bd);
    for (int k = 0; k <= blk.N; ++k)
      ASSERT_NEAR((t.xs[k] - traj.xs[k].segment(2 * b, 2)).norm(), 0, 1e-14) << "block " << b << " node " << k;
    sum += blk.Evaluate(t);
  }
  EXPECT_GT(J, 0);
  EXPECT_NEAR(J, sum, 1e-12 * std::abs(sum));
}

TEST(Hand40, StackedJacobianIsBlockDiagonalWithTheBlockJacobians) {
  const Problem p = Build("hand-40");
  std::mt19937 rng(8);
  VectorXd x, u;
  auto data = p.dynamics->CreateData();
  for (int trial = 0; trial < 5; ++trial) {
    RandomPoint(p, rng, x, u);
    const int k = static_cast<int>(rng() % p.N);
    const MatrixXd J = StepJacobian(p, p.View(k), x, u, *data);
    for (size_t b = 0; b < p.blocks.size(); ++b) {
      const Problem& blk = p.blocks[b];
      auto bd = blk.dynamics->CreateData();
      const MatrixXd Jb = StepJacobian(blk, blk.View(k), x.segment(2 * b, 2), u.segment(b, 1), *bd);
      for (int r = 0; r < 2; ++r) {
        const int row = static_cast<int>(2 * b) + r;
        for (int c = 0; c < p.nx(); ++c) {
          const bool in_block = c / 2 == static_cast<int>(b);
          EXPECT_EQ(J(row, c), in_block ? Jb(r, c % 2) : 0.0) << "row " << row << " col " << c;
        }
        for (int c = 0; c < p.nu(); ++c)
          EXPECT_EQ(J(row, p.nx() + c), c == static_cast<int>(b) ? Jb(r, 2) : 0.0) << "row " << row << " u " << c;
      }
    }
  }
}

// ---- cost derivatives -------------------------------------------------------------------

struct CostCase {
  const char* name;
  bool joint;
  Penalty penalty;
};

TrackingWeights TestWeights(Penalty penalty) {
  TrackingWeights w;
  w.penalty = penalty;
  w.alpha_p = 1.3;
  w.alpha_u = 0.2;
  w.alpha_w = 0.3;
  w.udes = 0.1;
  w.alpha_th = 5.0;
  w.alpha_cc = 0.01;
  return w;  // eps_p, eps_u at their defaults (1e-3 MPa, 1e-2 V)
}

TEST(TrackingCosts, GradientsAndHessiansMatchCentralDifferences) {
  const CostCase cases[] = {{"chamber quadratic", false, Penalty::kQuadratic},
                            {"chamber smooth_abs", false, Penalty::kSmoothAbs},
                            {"joint quadratic", true, Penalty::kQuadratic},
                            {"joint smooth_abs", true, Penalty::kSmoothAbs}};
  std::mt19937 rng(11);
  for (const CostCase& cc : cases) {
    SCOPED_TRACE(cc.name);
    const TrackingWeights w = TestWeights(cc.penalty);
    const auto cost = cc.joint ? MakeJointTrackingCost(w) : MakeChamberTrackingCost(w);
    const int nx = cc.joint ? 6 : 2, nu = cc.joint ? 2 : 1;
    ASSERT_EQ(cost->n_ref(), 1);
    ActuatorInputs exo[2];
    exo[0].p_r = exo[1].p_r = 98e3;
    for (int trial = 0; trial < 40; ++trial) {
      // Errors at the scale of the penalty's width as well as far outside it.
      const double scale = trial % 2 ? 0.3 : 3e-3;
      VectorXd x(nx), u(nu);
      double ref;
      if (cc.joint) {
        x << Uniform(rng, -0.4, 0.4), Uniform(rng, -1, 1), Uniform(rng, 0.11, 0.61), Uniform(rng, 0.11, 0.61),
            Uniform(rng, -1, 1), Uniform(rng, -1, 1);
        ref = x[0] + Uniform(rng, -scale, scale);
        for (int i = 0; i < 2; ++i) u[i] = x[4 + i] + Uniform(rng, -scale, scale) * 10;
      } else {
        x << Uniform(rng, 0.11, 0.61), Uniform(rng, -1, 1);
        ref = x[0] + Uniform(rng, -scale, scale);
        u[0] = x[1] + Uniform(rng, -scale, scale) * 10;
      }
      StageView s;
      s.k = 3;
      s.dt = 0.005;
      s.ref = &ref;
      s.exo = exo;

      const double nan = std::numeric_limits<double>::quiet_NaN();
      VectorXd lx = VectorXd::Constant(nx, nan), lu = VectorXd::Constant(nu, nan);
      MatrixXd lxx = MatrixXd::Constant(nx, nx, nan), lux = MatrixXd::Constant(nu, nx, nan),
               luu = MatrixXd::Constant(nu, nu, nan);
      const double l = cost->StageDiff(s, x, u, lx, lu, lxx, lux, luu);
      ASSERT_TRUE(lx.allFinite() && lu.allFinite() && lxx.allFinite() && lux.allFinite() && luu.allFinite())
          << "StageDiff must overwrite every output";
      EXPECT_NEAR(l, cost->Stage(s, x, u), 1e-15 * (1 + std::abs(l)));

      // Gradient: central differences of Stage.
      const double h = 1e-6;
      VectorXd g(nx + nu), gfd(nx + nu);
      g << lx, lu;
      for (int j = 0; j < nx + nu; ++j) {
        VectorXd x1 = x, x2 = x, u1 = u, u2 = u;
        (j < nx ? x1[j] : u1[j - nx]) += h;
        (j < nx ? x2[j] : u2[j - nx]) -= h;
        gfd[j] = (cost->Stage(s, x1, u1) - cost->Stage(s, x2, u2)) / (2 * h);
      }
      EXPECT_LT(RelErr(g, gfd), 1e-6) << "gradient\n" << g.transpose() << "\n" << gfd.transpose();

      // Hessian: central differences of the StageDiff gradient.
      const double hh = 1e-7;
      MatrixXd H(nx + nu, nx + nu), Hfd(nx + nu, nx + nu);
      H << lxx, lux.transpose(), lux, luu;
      for (int j = 0; j < nx + nu; ++j) {
        VectorXd x1 = x, x2 = x, u1 = u, u2 = u;
        (j < nx ? x1[j] : u1[j - nx]) += hh;
        (j < nx ? x2[j] : u2[j - nx]) -= hh;
        VectorXd a(nx), b(nu), c(nx), d(nu);
        MatrixXd t1(nx, nx), t2(nu, nx), t3(nu, nu);
        cost->StageDiff(s, x1, u1, a, b, t1, t2, t3);
        cost->StageDiff(s, x2, u2, c, d, t1, t2, t3);
        VectorXd gp(nx + nu), gm(nx + nu);
        gp << a, b;
        gm << c, d;
        Hfd.col(j) = (gp - gm) / (2 * hh);
      }
      EXPECT_LT(RelErr(H, Hfd), 1e-6) << "Hessian\n" << H << "\n\n" << Hfd;

      // Terminal cost.
      VectorXd tx = VectorXd::Constant(nx, nan);
      MatrixXd txx = MatrixXd::Constant(nx, nx, nan);
      const double lf = cost->TerminalDiff(s, x, tx, txx);
      ASSERT_TRUE(tx.allFinite() && txx.allFinite()) << "TerminalDiff must overwrite every output";
      EXPECT_NEAR(lf, cost->Terminal(s, x), 1e-15 * (1 + std::abs(lf)));
      VectorXd tfd(nx);
      MatrixXd tHfd(nx, nx);
      for (int j = 0; j < nx; ++j) {
        VectorXd x1 = x, x2 = x;
        x1[j] += h;
        x2[j] -= h;
        tfd[j] = (cost->Terminal(s, x1) - cost->Terminal(s, x2)) / (2 * h);
        x1 = x;
        x2 = x;
        x1[j] += hh;
        x2[j] -= hh;
        VectorXd a(nx), c(nx);
        MatrixXd t(nx, nx);
        cost->TerminalDiff(s, x1, a, t);
        cost->TerminalDiff(s, x2, c, t);
        tHfd.col(j) = (a - c) / (2 * hh);
      }
      EXPECT_LT(RelErr(tx, tfd), 1e-6);
      EXPECT_LT(RelErr(txx, tHfd), 1e-6);
    }
  }
}

TEST(TrackingCosts, ValuesFollowTheSpecFormula) {
  // Spec section 2 with pressures in MPa: l = alpha_p rho(pdes - p) + alpha_u rho(udes - u) + alpha_w rho(u - w).
  const TrackingWeights w = TestWeights(Penalty::kSmoothAbs);
  const auto cost = MakeChamberTrackingCost(w);
  const Rho rp{Penalty::kSmoothAbs, w.eps_p}, ru{Penalty::kSmoothAbs, w.eps_u};
  const double ref = 0.35;
  StageView s;
  s.ref = &ref;
  const VectorXd x = (VectorXd(2) << 0.3, 0.2).finished(), u = (VectorXd(1) << -0.1).finished();
  EXPECT_NEAR(cost->Stage(s, x, u),
              w.alpha_p * (std::sqrt(0.05 * 0.05 + 1e-6) - 1e-3) + w.alpha_u * (std::sqrt(0.2 * 0.2 + 1e-4) - 1e-2) +
                  w.alpha_w * (std::sqrt(0.3 * 0.3 + 1e-4) - 1e-2),
              1e-15);
  EXPECT_NEAR(cost->Terminal(s, x), w.alpha_p * rp(0.05), 1e-15);
  EXPECT_EQ(ru(0.0), 0.0);
  const Rho q{Penalty::kQuadratic, 1e-3};
  EXPECT_EQ(q(0.5), 0.25);
}

// ---- dynamics derivatives ---------------------------------------------------------------

/// The shipped problems plus a CVODES variant of the thin-plate chamber.
std::vector<std::pair<std::string, Problem>> DynamicsCases() {
  std::vector<std::pair<std::string, Problem>> out;
  for (const auto& sp : ShippedProblems()) out.emplace_back(sp.name, Build(sp.name));
  return out;
}

TEST(Dynamics, StepDiffMatchesCentralDifferencesOfStep) {
  std::mt19937 rng(21);
  for (auto& [name, p] : DynamicsCases()) {
    SCOPED_TRACE(name);
    auto data = p.dynamics->CreateData();
    const int trials = p.nx() > 10 ? 4 : 30;
    for (int trial = 0; trial < trials; ++trial) {
      VectorXd x, u;
      RandomPoint(p, rng, x, u);
      const int k = static_cast<int>(rng() % p.N);
      const StageView s = p.View(k);
      VectorXd xn_diff, xn(p.nx());
      const MatrixXd J = StepJacobian(p, s, x, u, *data, &xn_diff);
      p.dynamics->Step(s, x, u, xn, *data);
      EXPECT_EQ((xn - xn_diff).cwiseAbs().maxCoeff(), 0.0) << "StepDiff and Step disagree on x_next";
      const MatrixXd Jfd = FdStep(p, s, x, u, 1e-6, *data);
      EXPECT_LT(RelErr(J, Jfd), 1e-6) << "x " << x.transpose().head(std::min<int>(6, p.nx())) << " u "
                                      << u.transpose().head(std::min<int>(2, p.nu())) << "\n"
                                      << J.topLeftCorner(std::min<int>(6, p.nx()), std::min<int>(8, p.nx() + p.nu()))
                                      << "\n\n"
                                      << Jfd.topLeftCorner(std::min<int>(6, p.nx()), std::min<int>(8, p.nx() + p.nu()));
      // The valve memory: w_next = u exactly.
      for (int a = 0; a < p.nu(); ++a) {
        const int w_idx = p.nx() == 6 ? 4 + a : 2 * a + 1;
        EXPECT_EQ(xn[w_idx], u[a]);
      }
    }
  }
}

// Thin-plate chambers at starting pressures in every flow regime: inside the
// regularized band around p_r and p_c, either side of the choke ratios, and
// reversed flow (p above p_c, below p_r); commands from full vent to full fill.
TEST(Dynamics, ThinPlateDerivativesInEveryFlowRegime) {
  const double pressures[] = {0.0995, 0.1010, 0.101325, 0.1017, 0.15, 0.19, 0.20, 0.32, 0.33,
                              0.50,   0.615,  0.6185,   0.62,   0.6215, 0.64};
  const double commands[] = {-2.0, -0.5, -0.1, 0.0, 0.1, 0.5, 2.0};
  for (const char* name : {"chamber-thinplate", "muscle-moving"}) {
    SCOPED_TRACE(name);
    const Problem p = Build(name);
    auto data = p.dynamics->CreateData();
    int k = 0;
    for (double pr : pressures) {
      for (double uc : commands) {
        const VectorXd x = (VectorXd(2) << pr, 0.3 * uc).finished(), u = (VectorXd(1) << uc).finished();
        const StageView s = p.View(k);
        k = (k + 7) % p.N;
        const MatrixXd J = StepJacobian(p, s, x, u, *data);
        ASSERT_TRUE(J.allFinite()) << "p " << pr << " u " << uc;
        EXPECT_LT(RelErr(J, FdStep(p, s, x, u, 1e-7, *data)), 1e-6) << "p " << pr << " u " << uc;
        const VectorXd lambda = (VectorXd(2) << 0.7, -0.4).finished();
        MatrixXd H(3, 3), Hfd(3, 3);
        p.dynamics->StepHessian(s, x, u, lambda, H, *data);
        const double h = 1e-7;
        for (int j = 0; j < 3; ++j) {
          VectorXd x1 = x, x2 = x, u1 = u, u2 = u;
          (j < 2 ? x1[j] : u1[0]) += h;
          (j < 2 ? x2[j] : u2[0]) -= h;
          Hfd.col(j) = (StepJacobian(p, s, x1, u1, *data) - StepJacobian(p, s, x2, u2, *data)).transpose() * lambda /
                       (2 * h);
        }
        EXPECT_LT(RelErr(H, Hfd), 1e-5) << "p " << pr << " u " << uc << "\n" << H << "\n\n" << Hfd;
      }
    }
  }
}

TEST(Dynamics, CvodesSensitivitiesMatchCentralDifferences) {
  // An adaptive integrator: differences of its steps carry its tolerance, so
  // the step is larger and the agreement looser than for the fixed-step maps.
  ProblemConfig c = ShippedProblemConfig("chamber-thinplate");
  c.integrator.kind = Integrator::kCvodes;
  c.integrator.rtol = 1e-11;
  c.integrator.atol = 1e-6;
  const Problem p = BuildProblem(c);
  auto data = p.dynamics->CreateData();
  std::mt19937 rng(22);
  for (int trial = 0; trial < 15; ++trial) {
    VectorXd x, u;
    RandomPoint(p, rng, x, u);
    const StageView s = p.View(static_cast<int>(rng() % p.N));
    const MatrixXd J = StepJacobian(p, s, x, u, *data);
    const MatrixXd Jfd = FdStep(p, s, x, u, 1e-4, *data);
    EXPECT_LT(RelErr(J, Jfd), 1e-4) << J << "\n\n" << Jfd;
  }
}

TEST(Dynamics, StepHessianMatchesDifferencesOfStepDiff) {
  std::mt19937 rng(31);
  int tested = 0;
  for (auto& [name, p] : DynamicsCases()) {
    if (!p.dynamics->HasStepHessian()) continue;
    SCOPED_TRACE(name);
    ++tested;
    const int nx = p.nx(), nu = p.nu(), nz = nx + nu;
    auto data = p.dynamics->CreateData();
    const int trials = nx > 10 ? 2 : 15;
    for (int trial = 0; trial < trials; ++trial) {
      VectorXd x, u;
      RandomPoint(p, rng, x, u);
      VectorXd lambda(nx);
      for (int i = 0; i < nx; ++i) lambda[i] = Uniform(rng, -1, 1);
      const StageView s = p.View(static_cast<int>(rng() % p.N));
      MatrixXd H = MatrixXd::Constant(nz, nz, std::nan(""));
      p.dynamics->StepHessian(s, x, u, lambda, H, *data);
      ASSERT_TRUE(H.allFinite());
      EXPECT_LT(RelErr(H, H.transpose()), 1e-12) << "not symmetric";
      // Column j: d/dz_j of lambda^T [fx fu].
      const double h = 1e-6;
      MatrixXd Hfd(nz, nz);
      for (int j = 0; j < nz; ++j) {
        VectorXd x1 = x, x2 = x, u1 = u, u2 = u;
        (j < nx ? x1[j] : u1[j - nx]) += h;
        (j < nx ? x2[j] : u2[j - nx]) -= h;
        const MatrixXd Jp = StepJacobian(p, s, x1, u1, *data), Jm = StepJacobian(p, s, x2, u2, *data);
        Hfd.col(j) = (Jp - Jm).transpose() * lambda / (2 * h);
      }
      EXPECT_LT(RelErr(H, Hfd), 1e-5) << H.topLeftCorner(std::min(nz, 8), std::min(nz, 8)) << "\n\n"
                                      << Hfd.topLeftCorner(std::min(nz, 8), std::min(nz, 8));
    }
  }
  EXPECT_GE(tested, 5);  // parametric and RK4 chambers, the joint, the stacked hand
}

// ---- references ---------------------------------------------------------------------------

TEST(References, SineFollowsItsFormula) {
  const auto r = MakeSine(350, 150, 2.0, 0.3);
  for (double t : {0.0, 0.01, 0.125, 0.3, 1.7, 123.456})
    EXPECT_NEAR(r->At(t), 350 + 150 * std::sin(kTwoPi * 2.0 * t + 0.3), 1e-10) << t;
  EXPECT_NEAR(r->At(0.125), 350 + 150 * std::sin(kTwoPi * 0.25 + 0.3), 1e-10);
}

TEST(References, StepsAreConstantWithinAHoldAndWithinTheirRange) {
  const double low = 150, high = 550, hold = 0.25;
  const auto r = MakeSteps(low, high, hold, 1);
  std::set<double> levels;
  double sum = 0;
  const int n = 400;
  for (int i = 0; i < n; ++i) {
    const double level = r->At(i * hold);
    for (int j = 1; j < 10; ++j) ASSERT_EQ(r->At(i * hold + j * hold / 10), level) << "segment " << i;
    ASSERT_EQ(r->At((i + 1) * hold - 1e-9), level);
    ASSERT_GE(level, low);
    ASSERT_LE(level, high);
    levels.insert(level);
    sum += level;
  }
  EXPECT_GT(levels.size(), 350u);                   // a new level each hold
  EXPECT_NEAR(sum / n, 0.5 * (low + high), 30.0);  // uniform in [low, high]: mean 350, sd of the mean ~6
  EXPECT_THROW(MakeSteps(low, high, 0.0, 1), std::invalid_argument);
}

TEST(References, StepsAreReproducibleAndSeeded) {
  const auto a = MakeSteps(150, 550, 0.25, 1), b = MakeSteps(150, 550, 0.25, 1), c = MakeSteps(150, 550, 0.25, 2);
  int differ = 0;
  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(a->At(i * 0.25 + 0.1), b->At(i * 0.25 + 0.1));
    differ += a->At(i * 0.25 + 0.1) != c->At(i * 0.25 + 0.1);
  }
  EXPECT_GT(differ, 45);
}

TEST(References, RandomIsContinuousWithinRangeAndSeeded) {
  const double low = 150, high = 550, hold = 0.25, cutoff = 3.0;
  const auto r = MakeRandom(low, high, hold, cutoff, 1);
  const auto same = MakeRandom(low, high, hold, cutoff, 1);
  const auto other = MakeRandom(low, high, hold, cutoff, 2);
  const auto steps = MakeSteps(low, high, hold, 1);
  // The critically damped filter's rate is at most wn * (high - low).
  const double dt = 1e-4, max_step = kTwoPi * cutoff * (high - low) * dt * 1.001;
  double prev = r->At(0), biggest = 0, lo = prev, hi = prev, steps_biggest = 0;
  int differ = 0;
  for (int i = 1; i <= 200000; ++i) {  // 20 s across 80 segment boundaries
    const double t = i * dt, v = r->At(t);
    biggest = std::max(biggest, std::abs(v - prev));
    steps_biggest = std::max(steps_biggest, std::abs(steps->At(t) - steps->At(t - dt)));
    lo = std::min(lo, v);
    hi = std::max(hi, v);
    prev = v;
    if (i % 1000 == 0) {
      ASSERT_EQ(v, same->At(t));
      differ += std::abs(v - other->At(t)) > 1e-6;
    }
  }
  EXPECT_LE(biggest, max_step);
  EXPECT_GT(steps_biggest, 100 * biggest);  // the unfiltered steps do jump
  EXPECT_GE(lo, low);
  EXPECT_LE(hi, high);
  EXPECT_GT(hi - lo, 0.5 * (high - low));  // and it does move over the range
  EXPECT_GT(differ, 190);
  EXPECT_EQ(r->At(0), steps->At(0));  // starts at rest on the first level
}

TEST(References, LevelsHoldFromEachBreakpoint) {
  const auto r = MakeLevels({0.0, 0.5, 1.2}, {200, 400, 300});
  EXPECT_EQ(r->At(0.0), 200);
  EXPECT_EQ(r->At(0.4999), 200);
  EXPECT_EQ(r->At(0.5), 400);
  EXPECT_EQ(r->At(1.1999), 400);
  EXPECT_EQ(r->At(1.2), 300);
  EXPECT_EQ(r->At(100.0), 300);
  EXPECT_EQ(r->At(-1.0), 200);
  EXPECT_THROW(MakeLevels({0.0, 1.0}, {1.0}), std::invalid_argument);
  EXPECT_THROW(MakeLevels({0.1, 1.0}, {1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(MakeLevels({0.0, 1.0, 1.0}, {1.0, 2.0, 3.0}), std::invalid_argument);
}

TEST(References, JumpChangesAtInstantsAndIsSmoothBetween) {
  const double low = 150, high = 550, amp = 50, freq = 2.0, mean_interval = 0.5;
  const auto r = MakeJump(low, high, amp, freq, mean_interval, 3);
  const auto same = MakeJump(low, high, amp, freq, mean_interval, 3);
  const auto other = MakeJump(low, high, amp, freq, mean_interval, 4);
  const double dt = 1e-4, smooth_step = amp * kTwoPi * freq * dt * 1.001;
  int jumps = 0, differ = 0;
  double prev = r->At(0);
  for (int i = 1; i <= 400000; ++i) {  // 40 s: about 80 jumps
    const double t = i * dt, v = r->At(t);
    ASSERT_GE(v, low);
    ASSERT_LE(v, high);
    const double d = std::abs(v - prev);
    if (d > smooth_step) {
      ++jumps;
      // The change is instantaneous: just before the sample the old plan still holds.
      double a = t - dt, b = t;
      for (int it = 0; it < 60; ++it) {
        const double m = 0.5 * (a + b);
        (std::abs(r->At(m) - prev) <= smooth_step ? a : b) = m;
      }
      EXPECT_GT(std::abs(r->At(b) - r->At(a)), 0.5 * d) << "jump near t = " << t;
    }
    prev = v;
    if (i % 1000 == 0) {
      ASSERT_EQ(v, same->At(t));
      differ += v != other->At(t);
    }
  }
  EXPECT_GT(jumps, 40);
  EXPECT_LT(jumps, 140);
  EXPECT_GT(differ, 390);
}

TEST(References, SeededUniformIsACounterBasedDraw) {
  EXPECT_EQ(SeededUniform(5, 17), SeededUniform(5, 17));
  EXPECT_NE(SeededUniform(5, 17), SeededUniform(5, 18));
  EXPECT_NE(SeededUniform(5, 17), SeededUniform(6, 17));
  for (uint64_t i = 0; i < 1000; ++i) {
    const double v = SeededUniform(42, i);
    ASSERT_GE(v, 0.0);
    ASSERT_LT(v, 1.0);
  }
}

// ---- the receding horizon ---------------------------------------------------------------

TEST(Horizon, SetStartTimeShiftsTheSamplesByOneNode) {
  for (const auto& sp : ShippedProblems()) {
    SCOPED_TRACE(sp.name);
    Problem p = Build(sp.name);
    const std::vector<double> ref = p.ref;
    const std::vector<ActuatorInputs> exo = p.exo;
    const int nr = p.n_ref(), ne = p.n_exo();
    p.SetStartTime(p.t0 + p.dt);
    EXPECT_DOUBLE_EQ(p.t0, p.dt);
    EXPECT_EQ(p.View(0).t, p.dt);
    for (int k = 0; k < p.N; ++k) {
      for (int j = 0; j < nr; ++j)
        ASSERT_NEAR(p.ref[k * nr + j], ref[(k + 1) * nr + j], 1e-9) << "node " << k << " channel " << j;
      for (int a = 0; a < ne; ++a) {
        ASSERT_NEAR(p.exo[k * ne + a].v, exo[(k + 1) * ne + a].v, 1e-18);
        ASSERT_NEAR(p.exo[k * ne + a].v_dot, exo[(k + 1) * ne + a].v_dot, 1e-15);
        ASSERT_EQ(p.exo[k * ne + a].p_c, exo[(k + 1) * ne + a].p_c);
        ASSERT_EQ(p.exo[k * ne + a].p_r, exo[(k + 1) * ne + a].p_r);
      }
    }
    for (const Problem& b : p.blocks) EXPECT_EQ(b.t0, p.t0);
    // A reference that moves at all over the horizon (so the test above is not vacuous).
    EXPECT_NE(*std::min_element(ref.begin(), ref.end()), *std::max_element(ref.begin(), ref.end()));
  }
}

// The receding-horizon shortcut gives what a full resample gives: shifts of
// 1, 2 and N steps (reused samples), 0.5 and N + 1 steps (full resample),
// sampled and held inputs, stacked blocks included.
TEST(Horizon, AdvanceStartTimeEqualsAFullResample) {
  for (const auto& sp : ShippedProblems()) {
    SCOPED_TRACE(sp.name);
    Problem fast = Build(sp.name), full = Build(sp.name);
    std::vector<ActuatorInputs> held(static_cast<size_t>(fast.n_exo()));
    for (size_t a = 0; a < held.size(); ++a) held[a] = ActuatorInputs{(4 + a) * 1e-6, 1e-7 * a, 6e5, 1e5};
    const double shifts[] = {1, 1, 2, 0.5, 1, static_cast<double>(fast.N), 1, static_cast<double>(fast.N + 1), 3};
    int step = 0;
    for (const double m : shifts) {
      for (const bool hold : {false, true}) {
        SCOPED_TRACE(testing::Message() << "shift " << m << (hold ? " held" : " sampled") << ", step " << ++step);
        const double t = fast.t0 + m * fast.dt;
        fast.AdvanceStartTime(t, hold ? held.data() : nullptr);
        full.SetStartTime(t, hold ? held.data() : nullptr);
        ASSERT_EQ(fast.t0, full.t0);
        ASSERT_EQ(fast.ref.size(), full.ref.size());
        for (size_t i = 0; i < full.ref.size(); ++i) ASSERT_NEAR(fast.ref[i], full.ref[i], 1e-12) << "ref " << i;
        for (size_t i = 0; i < full.exo.size(); ++i) {
          ASSERT_NEAR(fast.exo[i].v, full.exo[i].v, 1e-18) << "exo " << i;
          ASSERT_NEAR(fast.exo[i].v_dot, full.exo[i].v_dot, 1e-15) << "exo " << i;
          ASSERT_EQ(fast.exo[i].p_c, full.exo[i].p_c) << "exo " << i;
        }
        for (size_t b = 0; b < full.blocks.size(); ++b)
          for (size_t i = 0; i < full.blocks[b].ref.size(); ++i)
            ASSERT_NEAR(fast.blocks[b].ref[i], full.blocks[b].ref[i], 1e-12) << "block " << b << " ref " << i;
      }
    }
  }
}

TEST(Horizon, ResampleFollowsANewHorizonLength) {
  Problem p = Build("chamber-sine");
  p.N = 10;
  EXPECT_NE(p.Explain(), "");  // samples no longer match N
  p.Resample();
  EXPECT_EQ(p.Explain(), "");
  EXPECT_EQ(p.ref.size(), 11u);
}

// ---- path constraints --------------------------------------------------------------------

void ExpectConstraintJacobiansMatch(const PathConstraint& c, int nx, int nu, std::mt19937& rng) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), h = 1e-6;
  StageView s;
  for (int trial = 0; trial < 10; ++trial) {
    VectorXd x(nx), u(nu);
    for (int i = 0; i < nx; ++i) x[i] = Uniform(rng, -1, 1);
    for (int i = 0; i < nu; ++i) u[i] = Uniform(rng, -1, 1);
    const int m = c.n_stage();
    VectorXd g = VectorXd::Constant(m, nan), g0(m);
    MatrixXd gx = MatrixXd::Constant(m, nx, nan), gu = MatrixXd::Constant(m, nu, nan);
    c.StageDiff(s, x, u, g, gx, gu);
    c.Stage(s, x, u, g0);
    ASSERT_TRUE(g.allFinite() && gx.allFinite() && gu.allFinite()) << c.name();
    EXPECT_EQ((g - g0).norm(), 0.0);
    MatrixXd fx(m, nx), fu(m, nu);
    VectorXd gp(m), gm(m);
    for (int j = 0; j < nx; ++j) {
      VectorXd x1 = x, x2 = x;
      x1[j] += h;
      x2[j] -= h;
      c.Stage(s, x1, u, gp);
      c.Stage(s, x2, u, gm);
      fx.col(j) = (gp - gm) / (2 * h);
    }
    for (int j = 0; j < nu; ++j) {
      VectorXd u1 = u, u2 = u;
      u1[j] += h;
      u2[j] -= h;
      c.Stage(s, x, u1, gp);
      c.Stage(s, x, u2, gm);
      fu.col(j) = (gp - gm) / (2 * h);
    }
    EXPECT_LT(RelErr(gx, fx), 1e-8) << c.name();
    EXPECT_LT(RelErr(gu, fu), 1e-8) << c.name();
    const int mt = c.n_terminal();
    if (mt > 0) {
      VectorXd t = VectorXd::Constant(mt, nan);
      MatrixXd tx = MatrixXd::Constant(mt, nx, nan), tfd(mt, nx);
      c.TerminalDiff(s, x, t, tx);
      ASSERT_TRUE(t.allFinite() && tx.allFinite());
      VectorXd tp(mt), tm(mt);
      for (int j = 0; j < nx; ++j) {
        VectorXd x1 = x, x2 = x;
        x1[j] += h;
        x2[j] -= h;
        c.Terminal(s, x1, tp);
        c.Terminal(s, x2, tm);
        tfd.col(j) = (tp - tm) / (2 * h);
      }
      EXPECT_LT(RelErr(tx, tfd), 1e-8) << c.name();
    }
  }
}

TEST(PathConstraints, JacobiansMatchCentralDifferences) {
  std::mt19937 rng(41);
  const auto ceiling = MakePressureCeiling({2, 3}, 0.5);
  EXPECT_EQ(ceiling->n_stage(), 2);
  EXPECT_EQ(ceiling->n_terminal(), 2);
  ExpectConstraintJacobiansMatch(*ceiling, 6, 2, rng);
  const auto rate = MakeRateLimit({0, 1}, {4, 5}, 0.3);
  EXPECT_EQ(rate->n_stage(), 4);
  EXPECT_EQ(rate->n_terminal(), 0);
  ExpectConstraintJacobiansMatch(*rate, 6, 2, rng);
}

TEST(PathConstraints, ValuesAreTheSignedViolations) {
  const auto ceiling = MakePressureCeiling({0}, 0.5);
  const auto rate = MakeRateLimit({0}, {1}, 0.3);
  StageView s;
  const VectorXd x = (VectorXd(2) << 0.62, 0.1).finished(), u = (VectorXd(1) << 0.5).finished();
  VectorXd g(1), r(2);
  ceiling->Stage(s, x, u, g);
  EXPECT_NEAR(g[0], 0.12, 1e-15);
  rate->Stage(s, x, u, r);
  EXPECT_NEAR(r[0], (0.5 - 0.1) - 0.3, 1e-15);
  EXPECT_NEAR(r[1], -(0.5 - 0.1) - 0.3, 1e-15);
}

TEST(PathConstraints, StackedHandSlicesEachBlocksConstraints) {
  ProblemConfig c = ShippedProblemConfig("hand-40");
  c.hand_config.n_act = 3;
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 500;
  c.constraints.has_du_max = true;
  c.constraints.du_max = 0.4;
  const Problem p = BuildProblem(c);
  ASSERT_EQ(p.constraints.size(), 6u);  // two per block
  std::mt19937 rng(42);
  for (const auto& con : p.constraints) ExpectConstraintJacobiansMatch(*con, p.nx(), p.nu(), rng);
  // The ceiling of block 1 reads exactly that block's pressure.
  const PathConstraint& ceiling1 = *p.constraints[2];
  ASSERT_EQ(ceiling1.n_stage(), 1);
  VectorXd x = VectorXd::Zero(6), u = VectorXd::Zero(3), g(1);
  x[2] = 0.7;
  ceiling1.Stage(p.View(0), x, u, g);
  EXPECT_NEAR(g[0], 0.2, 1e-15);
}

// ---- violations and validation -----------------------------------------------------------

TEST(Problem, MaxViolationCatchesBoundAndPathViolations) {
  ProblemConfig c = ShippedProblemConfig("chamber-sine");
  Problem p = BuildProblem(c);
  Trajectory traj;
  traj.Resize(p.N, p.nx(), p.nu());
  auto data = p.dynamics->CreateData();
  p.Rollout(traj, *data);
  EXPECT_EQ(p.MaxViolation(traj), 0.0);
  traj.us[5][0] = p.u_max[0] + 0.3;
  EXPECT_NEAR(p.MaxViolation(traj), 0.3, 1e-15);
  traj.us[7][0] = p.u_min[0] - 0.5;
  EXPECT_NEAR(p.MaxViolation(traj), 0.5, 1e-15);

  // Full supply command drives the pressure above a 400 kPa ceiling.
  c.constraints.has_p_max = true;
  c.constraints.p_max_kPa = 400;
  c.constraints.has_du_max = true;
  c.constraints.du_max = 5.0;  // inactive here
  p = BuildProblem(c);
  for (auto& u : traj.us) u[0] = 2.0;
  p.Rollout(traj, *data);
  double p_peak = 0;
  for (const auto& x : traj.xs) p_peak = std::max(p_peak, x[0]);
  ASSERT_GT(p_peak, 0.45);
  EXPECT_NEAR(p.MaxViolation(traj), p_peak - 0.4, 1e-15);
  EXPECT_EQ(p.ConstraintRows(), p.N * 1 + 1 + p.N * 2);
}

TEST(Problem, ExplainCatchesMalformedProblems) {
  Problem p = Build("chamber-sine");
  EXPECT_EQ(p.Explain(), "");
  Problem bad = p;
  bad.x0 = VectorXd::Zero(3);
  EXPECT_NE(bad.Explain(), "");
  bad = p;
  bad.u_min[0] = bad.u_max[0];
  EXPECT_NE(bad.Explain(), "");
  bad = p;
  bad.dt = 0;
  EXPECT_NE(bad.Explain(), "");
  bad = p;
  bad.references.clear();
  EXPECT_NE(bad.Explain(), "");
}

// ---- regressions: bugs found by these tests and fixed in the problem layer ------

TEST(Regression, HandWithJointKindIsRejected) {
  ProblemConfig c = ShippedProblemConfig("hand-40");
  c.model = ModelKind::kJoint;
  EXPECT_NE(c.Explain(), "");
  EXPECT_THROW(BuildProblem(c), std::invalid_argument);
}

TEST(Regression, MovingVolumeWithJointOrHandIsExplained) {
  ProblemConfig c = ShippedProblemConfig("joint-1dof");
  c.volume.moving = true;
  EXPECT_NE(c.Explain(), "");
  ProblemConfig h = ShippedProblemConfig("hand-40");
  h.volume.moving = true;
  EXPECT_NE(h.Explain(), "");
}

TEST(Regression, JointStepReferenceIsInRadians) {
  const ProblemConfig c = ShippedProblemConfig("joint-1dof");
  EXPECT_LE(std::abs(c.reference.low), c.joint.th_max);
  EXPECT_LE(std::abs(c.reference.high), c.joint.th_max);
}

TEST(Regression, RepeatedShiftsKeepStepBoundariesConsistent) {
  Problem p = Build("chamber-steps");
  int mismatches = 0;
  for (int m = 0; m < 2000; ++m) {
    const std::vector<double> before = p.ref;
    p.SetStartTime(p.t0 + p.dt);
    for (int k = 0; k < p.N; ++k) mismatches += std::abs(p.ref[k] - before[k + 1]) > 1e-9;
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(Regression, MaxViolationOfANonFiniteTrajectoryIsNotZero) {
  const Problem p = Build("chamber-sine");
  Trajectory traj;
  traj.Resize(p.N, p.nx(), p.nu());
  auto data = p.dynamics->CreateData();
  p.Rollout(traj, *data);
  traj.us[3][0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(p.MaxViolation(traj) == 0.0);
}

}  // namespace
}  // namespace pneuma
