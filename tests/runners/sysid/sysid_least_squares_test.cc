// The Ipopt least-squares core and the nominal parameter uncertainty.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <random>

#include "pneuma/runners/sysid/least_squares.h"
#include "pneuma/runners/sysid/validation.h"

namespace pneuma::sysid {
namespace {

/// y = a exp(-b t) + c, seeded noise.
struct DecayData {
  std::vector<double> t, y;
};
DecayData MakeDecay(double a, double b, double c, double noise, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, noise);
  DecayData d;
  for (int i = 0; i < 400; ++i) {
    d.t.push_back(i * 0.01);
    d.y.push_back(a * std::exp(-b * d.t.back()) + c + n(rng));
  }
  return d;
}

LeastSquaresProblem DecayProblem(const DecayData& d) {
  LeastSquaresProblem p;
  p.num_params = 3;
  p.num_residuals = static_cast<int>(d.t.size());
  p.lower = Eigen::Vector3d(0, 0, -10);
  p.upper = Eigen::Vector3d(100, 100, 10);
  p.scale = Eigen::Vector3d(10, 1, 1);
  p.names = {"a", "b", "c"};
  p.residuals = [&d](const Eigen::VectorXd& th, Eigen::VectorXd& r, Eigen::MatrixXd* J) {
    const auto m = static_cast<Eigen::Index>(d.t.size());
    r.resize(m);
    if (J) J->resize(m, 3);
    for (Eigen::Index i = 0; i < m; ++i) {
      const double e = std::exp(-th[1] * d.t[static_cast<std::size_t>(i)]);
      r[i] = th[0] * e + th[2] - d.y[static_cast<std::size_t>(i)];
      if (J) {
        (*J)(i, 0) = e;
        (*J)(i, 1) = -th[0] * d.t[static_cast<std::size_t>(i)] * e;
        (*J)(i, 2) = 1.0;
      }
    }
  };
  return p;
}

TEST(SysidLeastSquares, RecoversAnExponentialDecayWithinItsUncertainty) {
  const DecayData d = MakeDecay(12.0, 1.7, 0.5, 0.05, 3);
  const LeastSquaresProblem p = DecayProblem(d);
  const LeastSquaresResult r = SolveLeastSquares(p, Eigen::Vector3d(1.0, 5.0, 0.0));
  ASSERT_TRUE(r.converged) << r.status;
  const ParameterUncertainty u = EstimateUncertainty(r.jacobian, r.residuals);
  EXPECT_NEAR(u.sigma, 0.05, 0.006);
  EXPECT_NEAR(r.theta[0], 12.0, 4 * u.std_error[0]);
  EXPECT_NEAR(r.theta[1], 1.7, 4 * u.std_error[1]);
  EXPECT_NEAR(r.theta[2], 0.5, 4 * u.std_error[2]);
  EXPECT_LT(u.std_error[1], 0.02);
  EXPECT_LT(r.cost, r.initial_cost);
  // The gradient vanishes at the optimum.
  EXPECT_LT((r.jacobian.transpose() * r.residuals).norm(), 1e-5 * r.jacobian.norm() * r.residuals.norm());
}

TEST(SysidLeastSquares, UncertaintyOfALinearFitIsTheTextbookOne) {
  // y = X beta + noise: cov = sigma^2 (X^T X)^-1 exactly.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0.0, 0.1);
  Eigen::MatrixXd X(50, 2);
  Eigen::VectorXd y(50);
  for (int i = 0; i < 50; ++i) {
    X(i, 0) = 1.0;
    X(i, 1) = i * 0.1;
    y[i] = 2.0 + 0.5 * X(i, 1) + n(rng);
  }
  const Eigen::VectorXd beta = X.colPivHouseholderQr().solve(y);
  const Eigen::VectorXd r = X * beta - y;
  const ParameterUncertainty u = EstimateUncertainty(X, r);
  const double s2 = r.squaredNorm() / 48.0;
  const Eigen::MatrixXd cov = s2 * (X.transpose() * X).inverse();
  EXPECT_NEAR(u.covariance(0, 0), cov(0, 0), 1e-12);
  EXPECT_NEAR(u.covariance(0, 1), cov(0, 1), 1e-12);
  EXPECT_NEAR(u.std_error[1], std::sqrt(cov(1, 1)), 1e-12);
}

TEST(SysidLeastSquares, UndeterminedDirectionGetsAHugeVariance) {
  Eigen::MatrixXd J(10, 2);
  J.col(0).setOnes();
  J.col(1).setOnes();  // only the sum of the two parameters matters
  Eigen::VectorXd r = Eigen::VectorXd::Constant(10, 0.1);
  r[0] = -0.1;
  const ParameterUncertainty u = EstimateUncertainty(J, r);
  EXPECT_GT(u.std_error[0], 1e3);
}

TEST(SysidLeastSquares, ActiveBoundIsReported) {
  const DecayData d = MakeDecay(12.0, 1.7, 0.5, 0.05, 3);
  LeastSquaresProblem p = DecayProblem(d);
  p.upper[1] = 1.0;  // below the truth
  const LeastSquaresResult r = SolveLeastSquares(p, Eigen::Vector3d(1.0, 0.5, 0.0));
  EXPECT_NEAR(r.theta[1], 1.0, 1e-6);
  EXPECT_TRUE(r.at_bound[1]);
  EXPECT_FALSE(r.at_bound[0]);
}

TEST(SysidLeastSquares, BadInputThrows) {
  const DecayData d = MakeDecay(12.0, 1.7, 0.5, 0.05, 3);
  LeastSquaresProblem p = DecayProblem(d);
  EXPECT_THROW(SolveLeastSquares(p, Eigen::Vector3d(1.0, 500.0, 0.0)), std::invalid_argument);  // outside bounds
  EXPECT_THROW(SolveLeastSquares(p, Eigen::Vector2d(1.0, 1.0)), std::invalid_argument);
  p.num_residuals = 2;
  EXPECT_THROW(SolveLeastSquares(p, Eigen::Vector3d(1.0, 1.0, 0.0)), std::invalid_argument);
}

}  // namespace
}  // namespace pneuma::sysid
