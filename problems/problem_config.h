#pragma once
// Plain data that fully describes a problem (docs/problem-files.md): the
// YAML file maps onto it key by key, the shipped problems are instances of it,
// and BuildProblem() turns it into a solvable Problem.
#include <cstdint>
#include <string>
#include <vector>

#include "pneuma/models/chamber.h"
#include "pneuma/models/joint.h"
#include "pneuma/models/parametric.h"
#include "pneuma/problems/chamber_dynamics.h"
#include "pneuma/problems/tracking_cost.h"

namespace pneuma {

enum class ModelKind { kParametric, kThinPlate, kJoint };
enum class ReferenceKind { kSine, kSteps, kRandom, kLevels, kJump };

/// reference: {...}. Pressures in kPa, angles (joint) in rad.
struct ReferenceConfig {
  ReferenceKind kind = ReferenceKind::kSine;
  double offset = 350;      ///< sine/jump: offset_kPa (joint: offset_rad)
  double amplitude = 150;   ///< sine/jump: amplitude_kPa (joint: amplitude_rad)
  double freq_hz = 2.0;     ///< sine/jump
  double phase_rad = 0.0;   ///< sine
  double low = 150;         ///< steps/random/jump: low_kPa
  double high = 550;        ///< steps/random/jump: high_kPa
  double hold_s = 0.25;     ///< steps/random
  double cutoff_hz = 3.0;   ///< random
  double mean_interval_s = 1.0;  ///< jump
  uint64_t seed = 1;        ///< steps/random/jump
  std::vector<double> times_s;   ///< levels
  std::vector<double> levels;    ///< levels (levels_kPa)
};

/// Chamber volume schedule: a fixed volume, or the moving muscle of `muscle-moving`.
struct VolumeConfig {
  double volume_cm3 = 5.0;        ///< fixed volume (model.volume_cm3)
  bool moving = false;            ///< model.motion present
  double base_cm3 = 3.0;          ///< v = base + area * l
  double area_m2 = 6.8e-5;
  double l_mid_mm = 18.75;
  double l_amp_mm = 15.0;
  double freq_hz = 0.5;
};

struct ConstraintConfig {
  bool has_p_max = false;
  double p_max_kPa = 0;           ///< constraints.p_max_kPa: pressure ceiling
  bool has_du_max = false;
  double du_max = 0;              ///< constraints.du_max: |u_k - w_k| <= du_max [V]
};

/// hand-40 style problems: n_act independent actuators with their own references.
struct HandConfig {
  int n_act = 40;
  uint64_t seed = 40;
};

/// The most RK4 substeps per step a problem may ask for (model.substeps, or what auto resolves to).
inline constexpr int kMaxRk4Substeps = 100000;

struct ProblemConfig {
  std::string name;                 ///< the shipped problem this derives from (or the file's stem)
  std::string description;
  ModelKind model = ModelKind::kParametric;
  ParametricParams parametric;
  ThinPlateParams thinplate;
  JointParams joint;
  IntegratorSettings integrator;    ///< thin-plate only
  int joint_substeps = 4;
  VolumeConfig volume;
  double pc_kPa = 620.0;
  double pr_kPa = 101.325;
  int N = 100;
  double dt = 0.005;
  double t0 = 0.0;
  double x0_p_kPa = 101.325;        ///< chambers; joint: both pressures
  double x0_w = 0.0;
  double x0_th = 0.0;               ///< joint
  double x0_th_dot = 0.0;           ///< joint
  ReferenceConfig reference;
  TrackingWeights cost;
  double u_min = -2.0, u_max = 2.0;
  ConstraintConfig constraints;
  bool hand = false;                ///< true: n_act parametric blocks (hand-40)
  HandConfig hand_config;

  /// Empty when every value is in range, else "key: expected ..., got ...".
  std::string Explain() const;
  /// Thin-plate with RK4 only: empty when the substep horizon.dt / model.substeps
  /// stays inside RK4's stability region at the chamber's smallest volume
  /// (models/chamber.h ThinPlateRk4StableSubstep), else what to change.
  /// Explain() applies it to single chambers; the hand build to each block.
  std::string ExplainRk4Stability() const;
  /// The RK4 substeps a thin-plate build uses: integrator.substeps, or for
  /// kSubstepsAuto ceil(dt / h_max), the fewest inside RK4's stability region
  /// at the smallest volume (the chamber's stiffness, not a fixed count).
  int ThinPlateSubsteps() const;
  /// The smallest chamber volume over the motion (or the fixed volume) [cm^3].
  double SmallestVolumeCm3() const;
};

}  // namespace pneuma
