#pragma once
// Per-actuator planning dynamics: the models of models/ wrapped as the
// discrete map F over x = [p (MPa), w (V)] (valve memory w_{k+1} = u_k).
#include <memory>

#include "pneuma/models/chamber.h"
#include "pneuma/models/joint.h"
#include "pneuma/models/parametric.h"
#include "pneuma/problems/dynamics.h"

namespace pneuma {

/// Parametric chamber, exact zero-order-hold step. nx = 2, nu = 1, one actuator input.
std::shared_ptr<const Dynamics> MakeParametricChamberDynamics(const ParametricParams& params);

/// The constants the dynamics of MakeParametricChamberDynamics read, for a
/// planner that swaps them between its updates (online adaptation,
/// docs/adaptation.md); nullptr for any other model. The dynamics stay const
/// to the solvers: only the thread that solves with d may write them, and
/// only between solves (a plain copy of nine doubles, no allocation).
ParametricParams* SwappableParametricParams(const Dynamics& d);

enum class Integrator { kRk4, kCvodes };

/// model.substeps: auto. The problem build resolves it to the fewest RK4
/// substeps inside RK4's stability region for the chamber's smallest volume
/// (ProblemConfig::ThinPlateSubsteps); the dynamics only take a count >= 1.
inline constexpr int kSubstepsAuto = 0;

struct IntegratorSettings {
  Integrator kind = Integrator::kRk4;
  int substeps = kSubstepsAuto;  ///< RK4 substeps per step (>= 1, or kSubstepsAuto before the build)
  double rtol = 1e-8;    ///< CVODES relative tolerance
  double atol = 1e-2;    ///< CVODES absolute tolerance [Pa]
};

/// Thin-plate chamber integrated by RK4 substeps or CVODES (BDF, forward
/// sensitivities). nx = 2, nu = 1, one actuator input.
std::shared_ptr<const Dynamics> MakeThinPlateChamberDynamics(const ThinPlateParams& params,
                                                             const IntegratorSettings& integrator);

/// Antagonistic joint, x = [th, th_dot, p1, p2, w1, w2], u = [u1, u2]; RK4
/// with `substeps` over the coupled ODE. Reads p_c, p_r of two actuator inputs.
std::shared_ptr<const Dynamics> MakeJointDynamics(const JointParams& joint, const ParametricParams& params,
                                                  int substeps = 4);

/// x_{k+1} = A x_k + B u_k: the LQ test dynamics.
std::shared_ptr<const Dynamics> MakeLinearDynamics(Eigen::MatrixXd A, Eigen::MatrixXd B);

}  // namespace pneuma
