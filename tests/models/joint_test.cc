// Antagonistic joint (docs/physics.md: "Antagonistic joint"): JointRate Jacobians
// against central differences, and the geometry and balance it encodes.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "pneuma/models/joint.h"

namespace pneuma {
namespace {

constexpr double kPc = 0.62, kPr = 0.101325;  // MPa
constexpr int kX = kJointContinuousStates, kU = 2;

template <class F>
long double CentralDiff(const F& f, long double x, long double h) {
  auto d = [&](long double hh) { return (f(x + hh) - f(x - hh)) / (2.0L * hh); };
  return (4.0L * d(0.5L * h) - d(h)) / 3.0L;
}

TEST(JointDerivatives, JacobianMatchesCentralDifferences) {
  const JointParams j;
  ParametricParams moving;
  moving.c5 = 0.01;
  moving.c6 = 0.05;
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> th_d(-0.45, 0.45), thd_d(-5.0, 5.0), p_d(0.1, 0.62), u_d(-1.0, 1.0);
  for (const ParametricParams& c : {ParametricParams{}, moving}) {
    for (int k = 0; k < 100; ++k) {
      const double z[kX + kU] = {th_d(rng), thd_d(rng), p_d(rng), p_d(rng), u_d(rng), u_d(rng)};
      Dual<kX + kU> xd[kX], ud[kU], fd_ad[kX];
      for (int i = 0; i < kX; ++i) xd[i] = SeedDual<kX + kU>(z[i], i);
      for (int i = 0; i < kU; ++i) ud[i] = SeedDual<kX + kU>(z[kX + i], kX + i);
      JointRate(j, c, xd, ud, kPc, kPr, fd_ad);
      double f0[kX];
      JointRate(j, c, z, z + kX, kPc, kPr, f0);
      for (int r = 0; r < kX; ++r) {
        EXPECT_DOUBLE_EQ(fd_ad[r].value(), f0[r]);
        for (int col = 0; col < kX + kU; ++col) {
          const double h = 1e-6 * std::max(1.0, std::abs(z[col]));
          const double fd = static_cast<double>(CentralDiff(
              [&](long double v) {
                long double zz[kX + kU], out[kX];
                for (int i = 0; i < kX + kU; ++i) zz[i] = z[i];
                zz[col] = v;
                JointRate<long double>(j, c, zz, zz + kX, kPc, kPr, out);
                return out[r];
              },
              z[col], h));
          EXPECT_NEAR(fd_ad[r].derivatives()(col), fd, 1e-8 * std::abs(fd) + 1e-10)
              << "d xdot[" << r << "] / d z[" << col << "]";
        }
      }
    }
  }
}

TEST(JointModel, VolumesAreAntagonisticAndTorqueBalances) {
  const JointParams j;
  const ParametricParams c;
  for (double th : {-0.4, 0.0, 0.3}) {
    double v1, v1d, v2, v2d;
    JointChamberVolume(j, 0, th, 0.7, v1, v1d);
    JointChamberVolume(j, 1, th, 0.7, v2, v2d);
    EXPECT_NEAR(v1 + v2, 2 * (j.v_dead + j.area * j.l_mid), 1e-18);
    EXPECT_DOUBLE_EQ(v1d, -v2d);
    EXPECT_DOUBLE_EQ(v1d, j.area * j.r_p * 0.7);
  }
  // Equal pressures at rest: no acceleration; p1 > p2 turns the joint positive.
  const double x_eq[kX] = {0.0, 0.0, 0.3, 0.3}, x_push[kX] = {0.0, 0.0, 0.4, 0.3}, u[kU] = {0.0, 0.0};
  double f[kX];
  JointRate(j, c, x_eq, u, kPc, kPr, f);
  EXPECT_EQ(f[0], 0.0);
  EXPECT_EQ(f[1], 0.0);
  JointRate(j, c, x_push, u, kPc, kPr, f);
  EXPECT_NEAR(f[1], j.r_p * j.area * 0.1e6 / j.inertia, 1e-9);
}

}  // namespace
}  // namespace pneuma
