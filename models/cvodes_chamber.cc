#include "pneuma/models/cvodes_chamber.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_dense.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include "fmt/format.h"
#include "pneuma/models/autodiff.h"

namespace pneuma {

namespace {

// Scales that turn the state tolerance atol [Pa] into absolute tolerances of
// the two sensitivities: d p / d p0 is dimensionless (pressures ~1e5 Pa), and
// d p / d u is in Pa/V (commands ~1 V).
constexpr double kPressureScale = 1e5;  // [Pa]
constexpr double kCommandScale = 1.0;   // [V]
constexpr long kMaxSteps = 5000;
constexpr int kNumSens = 2;             // s1: all initial pressures, s2: all commands

void SilentErrorHandler(int, const char*, const char*, char*, void*) {}

}  // namespace

struct CvodesChamberStepper::Impl {
  Impl(const ThinPlateChamber& m, int n_act) : model(m), n(n_act), u(n_act, 0.0), in(n_act) {}
  ~Impl() {
    if (cvode_mem) CVodeFree(&cvode_mem);
    if (ls) SUNLinSolFree(ls);
    if (jac) SUNMatDestroy(jac);
    if (ys) N_VDestroyVectorArray(ys, kNumSens);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }

  // Value, d/dp and d/du of the pressure rate of chamber i at pressure p.
  void Rate(int i, double p, double& f, double& dfdp, double& dfdu) const {
    const Dual<2> pd = SeedDual<2>(p, 0), ud = SeedDual<2>(u[i], 1);
    const Dual<2> r = model.PressureRate(pd, ud, in[i]);
    f = r.value();
    dfdp = r.derivatives()(0);
    dfdu = r.derivatives()(1);
  }

  static int Rhs(realtype, N_Vector y, N_Vector ydot, void* user_data) {
    const auto* self = static_cast<const Impl*>(user_data);
    const double* py = N_VGetArrayPointer(y);
    double* pf = N_VGetArrayPointer(ydot);
    for (int i = 0; i < self->n; ++i) {
      pf[i] = self->model.PressureRate(py[i], self->u[i], self->in[i]);
      if (!std::isfinite(pf[i])) return 1;  // recoverable: CVODES retries with a smaller step
    }
    return 0;
  }

  static int Jac(realtype, N_Vector y, N_Vector, SUNMatrix J, void* user_data, N_Vector, N_Vector, N_Vector) {
    const auto* self = static_cast<const Impl*>(user_data);
    const double* py = N_VGetArrayPointer(y);
    double f, dfdp, dfdu;
    if (self->n == 1) {
      self->Rate(0, py[0], f, dfdp, dfdu);
      if (!std::isfinite(dfdp)) return 1;
      SM_ELEMENT_D(J, 0, 0) = dfdp;
      return 0;
    }
    // Diagonal CSC pattern; CVODES zeroes the matrix (pattern included) before each call.
    sunindextype* colptrs = SUNSparseMatrix_IndexPointers(J);
    sunindextype* rowvals = SUNSparseMatrix_IndexValues(J);
    double* data = SUNSparseMatrix_Data(J);
    for (int i = 0; i < self->n; ++i) {
      self->Rate(i, py[i], f, dfdp, dfdu);
      if (!std::isfinite(dfdp)) return 1;
      colptrs[i] = i;
      rowvals[i] = i;
      data[i] = dfdp;
    }
    colptrs[self->n] = self->n;
    return 0;
  }

  // s1' = df/dp s1;  s2' = df/dp s2 + df/du (per chamber: no coupling).
  static int SensRhs(int, realtype, N_Vector y, N_Vector, N_Vector* ys, N_Vector* ysdot, void* user_data, N_Vector,
                     N_Vector) {
    const auto* self = static_cast<const Impl*>(user_data);
    const double* py = N_VGetArrayPointer(y);
    const double* s1 = N_VGetArrayPointer(ys[0]);
    const double* s2 = N_VGetArrayPointer(ys[1]);
    double* s1dot = N_VGetArrayPointer(ysdot[0]);
    double* s2dot = N_VGetArrayPointer(ysdot[1]);
    double f, dfdp, dfdu;
    for (int i = 0; i < self->n; ++i) {
      self->Rate(i, py[i], f, dfdp, dfdu);
      s1dot[i] = dfdp * s1[i];
      s2dot[i] = dfdp * s2[i] + dfdu;
      if (!std::isfinite(s1dot[i]) || !std::isfinite(s2dot[i])) return 1;
    }
    return 0;
  }

  ThinPlateChamber model;
  int n;
  std::vector<double> u;           // commands held over the current step [V]
  std::vector<ActuatorInputs> in;  // inputs held over the current step
  SUNContext ctx = nullptr;
  void* cvode_mem = nullptr;
  N_Vector y = nullptr;
  N_Vector* ys = nullptr;
  SUNMatrix jac = nullptr;
  SUNLinearSolver ls = nullptr;
  long last_steps = 0;
};

CvodesChamberStepper::CvodesChamberStepper(const ThinPlateChamber& model, int n_act, double rtol, double atol) {
  if (n_act < 1) throw std::invalid_argument(fmt::format("CvodesChamberStepper: n_act must be >= 1 (got {})", n_act));
  if (!(rtol > 0 && std::isfinite(rtol)) || !(atol > 0 && std::isfinite(atol)))
    throw std::invalid_argument(fmt::format("CvodesChamberStepper: rtol and atol must be > 0 (got {}, {})", rtol, atol));
  impl_ = std::make_unique<Impl>(model, n_act);
  Impl& m = *impl_;
  auto check = [](bool ok, const char* what) {
    if (!ok) throw std::runtime_error(fmt::format("CvodesChamberStepper: {} failed", what));
  };
  // Impl's destructor frees whatever was created if a later call throws.
  check(SUNContext_Create(nullptr, &m.ctx) == 0, "SUNContext_Create");
  m.y = N_VNew_Serial(n_act, m.ctx);
  check(m.y != nullptr, "N_VNew_Serial");
  N_VConst(m.in[0].p_r, m.y);
  m.ys = N_VCloneVectorArray(kNumSens, m.y);
  check(m.ys != nullptr, "N_VCloneVectorArray");
  N_VConst(1.0, m.ys[0]);
  N_VConst(0.0, m.ys[1]);

  m.cvode_mem = CVodeCreate(CV_BDF, m.ctx);
  check(m.cvode_mem != nullptr, "CVodeCreate");
  check(CVodeSetErrHandlerFn(m.cvode_mem, SilentErrorHandler, nullptr) == CV_SUCCESS, "CVodeSetErrHandlerFn");
  check(CVodeInit(m.cvode_mem, &Impl::Rhs, 0.0, m.y) == CV_SUCCESS, "CVodeInit");
  check(CVodeSStolerances(m.cvode_mem, rtol, atol) == CV_SUCCESS, "CVodeSStolerances");
  check(CVodeSetUserData(m.cvode_mem, &m) == CV_SUCCESS, "CVodeSetUserData");
  check(CVodeSetMaxNumSteps(m.cvode_mem, kMaxSteps) == CV_SUCCESS, "CVodeSetMaxNumSteps");

  if (n_act == 1) {
    m.jac = SUNDenseMatrix(1, 1, m.ctx);
    check(m.jac != nullptr, "SUNDenseMatrix");
    m.ls = SUNLinSol_Dense(m.y, m.jac, m.ctx);
    check(m.ls != nullptr, "SUNLinSol_Dense");
  } else {
    m.jac = SUNSparseMatrix(n_act, n_act, n_act, CSC_MAT, m.ctx);
    check(m.jac != nullptr, "SUNSparseMatrix");
    m.ls = SUNLinSol_KLU(m.y, m.jac, m.ctx);
    check(m.ls != nullptr, "SUNLinSol_KLU");
  }
  check(CVodeSetLinearSolver(m.cvode_mem, m.ls, m.jac) == CV_SUCCESS, "CVodeSetLinearSolver");
  check(CVodeSetJacFn(m.cvode_mem, &Impl::Jac) == CV_SUCCESS, "CVodeSetJacFn");

  check(CVodeSensInit(m.cvode_mem, kNumSens, CV_STAGGERED, &Impl::SensRhs, m.ys) == CV_SUCCESS, "CVodeSensInit");
  const double atol_s[kNumSens] = {atol / kPressureScale, atol / kCommandScale};
  check(CVodeSensSStolerances(m.cvode_mem, rtol, const_cast<double*>(atol_s)) == CV_SUCCESS,
        "CVodeSensSStolerances");
  check(CVodeSetSensErrCon(m.cvode_mem, SUNTRUE) == CV_SUCCESS, "CVodeSetSensErrCon");
}

CvodesChamberStepper::~CvodesChamberStepper() = default;

int CvodesChamberStepper::n_act() const { return impl_->n; }

long CvodesChamberStepper::last_internal_steps() const { return impl_->last_steps; }

bool CvodesChamberStepper::Step(const double* p, const double* u, const ActuatorInputs* in, double dt,
                                double* p_next, double* dpdp, double* dpdu) {
  Impl& m = *impl_;
  m.last_steps = 0;
  if (!(dt > 0 && std::isfinite(dt))) return false;
  double* y = N_VGetArrayPointer(m.y);
  for (int i = 0; i < m.n; ++i) {
    const ActuatorInputs& a = in[i];
    if (!(std::isfinite(p[i]) && std::isfinite(u[i]) && std::isfinite(a.v) && a.v > 0 && std::isfinite(a.v_dot) &&
          std::isfinite(a.p_c) && a.p_c > 0 && std::isfinite(a.p_r) && a.p_r > 0))
      return false;
    m.u[i] = u[i];
    m.in[i] = a;
    y[i] = p[i];
  }
  const bool sens = dpdp != nullptr || dpdu != nullptr;

  if (CVodeReInit(m.cvode_mem, 0.0, m.y) < 0) return false;
  if (sens) {
    N_VConst(1.0, m.ys[0]);
    N_VConst(0.0, m.ys[1]);
    if (CVodeSensReInit(m.cvode_mem, CV_STAGGERED, m.ys) < 0) return false;
  } else if (CVodeSensToggleOff(m.cvode_mem) < 0) {
    return false;
  }
  if (CVodeSetStopTime(m.cvode_mem, dt) < 0) return false;

  double t = 0.0;
  const int flag = CVode(m.cvode_mem, dt, m.y, &t, CV_NORMAL);
  long nst = 0;
  if (CVodeGetNumSteps(m.cvode_mem, &nst) == CV_SUCCESS) m.last_steps = nst;
  if (flag < 0) return false;

  for (int i = 0; i < m.n; ++i) {
    if (!std::isfinite(y[i])) return false;
    p_next[i] = y[i];
  }
  if (sens) {
    if (CVodeGetSens(m.cvode_mem, &t, m.ys) < 0) return false;
    const double* s1 = N_VGetArrayPointer(m.ys[0]);
    const double* s2 = N_VGetArrayPointer(m.ys[1]);
    for (int i = 0; i < m.n; ++i) {
      if (!std::isfinite(s1[i]) || !std::isfinite(s2[i])) return false;
      if (dpdp) dpdp[i] = s1[i];
      if (dpdu) dpdu[i] = s2[i];
    }
  }
  return true;
}

}  // namespace pneuma
