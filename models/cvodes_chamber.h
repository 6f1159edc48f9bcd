#pragma once
// Thin-plate chamber steps integrated by SUNDIALS CVODES (BDF) with forward
// sensitivities: the stiff-case reference integrator.
//
// CVODES objects are created once in the constructor and re-initialized per
// step (CVodeReInit / CVodeSensReInit), never rebuilt in a loop. With more than
// one chamber the Newton systems use the sparse KLU solver on the
// (block-diagonal) Jacobian.
#include <memory>

#include "pneuma/models/actuator_inputs.h"
#include "pneuma/models/chamber.h"

namespace pneuma {

class CvodesChamberStepper {
 public:
  /// n_act independent chambers of the same model; rtol relative, atol [Pa].
  CvodesChamberStepper(const ThinPlateChamber& model, int n_act, double rtol = 1e-8, double atol = 1e-2);
  ~CvodesChamberStepper();
  CvodesChamberStepper(const CvodesChamberStepper&) = delete;
  CvodesChamberStepper& operator=(const CvodesChamberStepper&) = delete;

  int n_act() const;

  /// Integrates every chamber over dt [s] with its command u [V] and inputs
  /// `in` held. p, p_next in Pa (n_act entries). When dpdp and dpdu are not
  /// null they receive d p_next_i / d p_i and d p_next_i / d u_i (n_act each:
  /// the chambers are independent). Returns false when CVODES fails; the
  /// outputs are then unspecified.
  bool Step(const double* p, const double* u, const ActuatorInputs* in, double dt, double* p_next, double* dpdp,
            double* dpdu);

  /// Statistics of the last Step: internal steps taken.
  long last_internal_steps() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace pneuma
