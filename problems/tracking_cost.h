#pragma once
// The tracking costs of docs/problem-files.md, "The optimal-control problem". Pressures in MPa, commands in V.
#include <memory>

#include "pneuma/problems/cost.h"

namespace pneuma {

enum class Penalty { kQuadratic, kSmoothAbs };

/// rho(e): e^2 or sqrt(e^2 + eps^2) - eps, with its first two derivatives.
struct Rho {
  Penalty kind = Penalty::kQuadratic;
  double eps = 1e-3;
  double operator()(double e) const;
  double D1(double e) const;
  double D2(double e) const;
};

struct TrackingWeights {
  Penalty penalty = Penalty::kQuadratic;
  double alpha_p = 1.0;    ///< pressure tracking [1/MPa^2] (quadratic)
  double alpha_u = 1e-4;   ///< command effort [1/V^2]
  double alpha_w = 1e-4;   ///< command change u_k - w_k [1/V^2]
  double eps_p = 1e-3;     ///< smooth_abs width for pressure [MPa]
  double eps_u = 1e-2;     ///< smooth_abs width for commands [V]
  double udes = 0.0;       ///< desired command [V]
  // Joint problem only.
  double alpha_th = 10.0;  ///< joint angle tracking [1/rad^2]
  double alpha_cc = 1e-3;  ///< co-contraction (p1 - p_r) + (p2 - p_r) [1/MPa]
};

/// One chamber: x = [p (MPa), w (V)], u = [u (V)], ref = [pdes (MPa)].
std::shared_ptr<const Cost> MakeChamberTrackingCost(const TrackingWeights& w);

/// The joint: x = [th, th_dot, p1, p2, w1, w2], u = [u1, u2], ref = [thdes (rad)];
/// reads p_r of actuator 0 from the stage inputs for the co-contraction term.
std::shared_ptr<const Cost> MakeJointTrackingCost(const TrackingWeights& w);

/// 0.5 (x - xref)^T Q (x - xref) + 0.5 u^T R u, terminal 0.5 (x - xref)^T Qf (x - xref): the LQ test cost.
std::shared_ptr<const Cost> MakeQuadraticCost(Eigen::MatrixXd Q, Eigen::MatrixXd R, Eigen::MatrixXd Qf,
                                              Eigen::VectorXd x_ref);

}  // namespace pneuma
