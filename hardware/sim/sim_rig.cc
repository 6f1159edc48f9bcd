#include "pneuma/hardware/sim/sim_rig.h"

#include <cvodes/cvodes.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_klu.h>
#include <sunmatrix/sunmatrix_sparse.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "pneuma/models/autodiff.h"
#include "pneuma/models/chamber.h"
#include "pneuma/models/rk4.h"
#include "pneuma/models/thin_plate.h"
#include "pneuma/models/valve.h"

namespace pneuma {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kVentCommand = -1.0;   // the safe value: a non-finite command is taken as this
constexpr long kMaxStepsPerSegment = 20000;

// Per-state scales: absolute tolerances are rtol * scale.
constexpr double kPressureScale = 1e5;  // [Pa]
constexpr double kSpoolScale = 1.0;     // [V]
constexpr double kSpoolRateScale = 1e3; // [V/s]
constexpr double kAngleScale = 0.1;     // [rad]
constexpr double kRateScale = 1.0;      // [rad/s]

void SilentErrorHandler(int, const char*, const char*, char*, void*) {}

// KLU keeps its symbolic analysis across CVodeReInit: the sparsity pattern
// never changes, so the (allocating) klu_analyze runs once, and each reinit
// only refactors numerically. Replaces SUNLinSolInitialize_KLU, which would
// force a full analysis at every reinit.
int KluInitializeKeepingSymbolic(SUNLinearSolver S) {
  auto* content = static_cast<SUNLinearSolverContent_KLU>(S->content);
  if (content->symbolic == nullptr || content->numeric == nullptr) content->first_factorize = 1;
  content->last_flag = SUNLS_SUCCESS;
  return SUNLS_SUCCESS;
}

// xoshiro256** seeded by splitmix64: a fixed, platform-independent sequence
// (std::normal_distribution is implementation-defined).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (auto& w : s_) {
      seed += 0x9E3779B97F4A7C15ull;
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
      w = z ^ (z >> 31);
    }
  }
  std::uint64_t Next() {
    const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }  // [0, 1)
  double Normal() {  // Box-Muller, both values used
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - Uniform();  // (0, 1]
    const double u2 = Uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    spare_ = r * std::sin(2.0 * kPi * u2);
    has_spare_ = true;
    return r * std::cos(2.0 * kPi * u2);
  }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

// Independent noise streams, so turning one source off leaves the others' sequences unchanged.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t stream) {
  return seed * 0xD1B54A32D192ED03ull + stream * 0x8CB92BA72F3D8DD7ull;
}

}  // namespace

struct SimRig::Impl {
  explicit Impl(const RigConfig& config);
  ~Impl();

  // ---- model ----
  RigConfig cfg;
  RigMode mode;
  int n = 0;        // actuators
  int nj = 0;       // joints
  int nx = 0;       // states
  bool reservoir = false;
  int ic = -1;      // compressor state index
  ChamberGas chamber;  // flow constants, kappa R_s T, kappa
  double a_seal = 0;
  double v_tube = 0, v_chamber = 0, v_base = 0;  // [m^3]
  double area = 0, r_p = 0, l_mid = 0;
  double wn = 0, zeta = 0, wc = 0;
  double inertia = 0, stiffness = 0, damping = 0, th_max = 0, k_stop = 0, b_stop = 0;
  double k_res = 0;  // R_s T / V_res
  std::int64_t tick_ns = 0, delay_ns = 0;
  double dt = 0;
  double dist_a = 0, dist_b = 0;  // disturbance AR(1): d = a d + b xi

  int JointIndex(int j) const { return 4 * n + 2 * j; }

  // ---- held inputs over one integration segment ----
  std::vector<double> cmd;      // delayed command acting on each spool [V]
  std::vector<double> xi;       // this tick's standard-normal spool noise draws
  std::vector<double> target;   // spool target = cmd + noise [V]
  std::vector<double> dist;     // disturbance torque per joint [N m]
  bool pump = false;

  // ---- command delay line (ring of events: time and n commands) ----
  int ring_cap = 0, ring_head = 0, ring_count = 0;
  std::vector<std::int64_t> ring_t;
  std::vector<double> ring_u;

  // ---- state, clock, counters ----
  std::vector<double> x_backup;
  std::vector<double> applied;
  std::int64_t now_ns = 0, ticks = 0;
  std::uint64_t failures = 0;
  bool healthy = true;
  long last_steps = 0;

  // ---- sensors ----
  RigSensors sensors;
  std::vector<double> lq_prev;  // quantized chamber length at the last refresh [m]
  std::vector<std::int64_t> lq_prev_ns;  // ... and its time [ns]
  std::vector<double> eta;      // pressure noise draws
  std::vector<double> stale_draw;
  double eta_pc = 0;
  Rng rng_spool, rng_sensor, rng_dist, rng_stale;

  // ---- Jacobian pattern (CSR) and slot indices ----
  std::vector<sunindextype> row_ptr, col_idx;
  std::vector<double> jac_val;
  std::vector<int> j_pp, j_ps, j_pc, j_pth, j_pom, j_ssd, j_sds, j_sdsd, j_fp, j_ff, j_cp, j_cs;
  std::vector<int> j_thom, j_omp1, j_omp2, j_omth, j_omom;
  std::vector<int> j_ss, j_thth;  // structural zeros: every row keeps its diagonal
  int j_cc = -1;

  // ---- SUNDIALS ----
  SUNContext ctx = nullptr;
  void* cvode = nullptr;
  N_Vector y = nullptr;
  N_Vector abstol = nullptr;
  SUNMatrix jac = nullptr;
  SUNLinearSolver ls = nullptr;
  double* x = nullptr;  // N_Vector data: the plant state

  // ---- RK4 buffers ----
  std::vector<double> k1, k2, k3, k4, xt;

  // ---- kernels ----
  void Volume(int i, const double* s, double& v, double& v_dot) const {
    if (mode == RigMode::kChamber) {
      v = v_chamber + v_tube;
      v_dot = 0.0;
      return;
    }
    const int ij = JointIndex(i / 2);
    const double sign = (i % 2 == 0) ? 1.0 : -1.0;
    v = v_base + area * (l_mid + sign * r_p * s[ij]);
    v_dot = sign * area * r_p * s[ij + 1];
  }
  template <class T>
  PortFlows<T> Flows(const T& p, const T& spool, const T& ps) const {
    return ChamberPortFlows(chamber.flow, T(SupplyArea(cfg.valve, spool)), T(ExhaustArea(cfg.valve, spool) + a_seal), p,
                            ps, T(cfg.p_room));
  }
  double StopTorque(double th, double om, double* dth, double* dom) const {
    double over = 0.0;
    if (th > th_max) over = th - th_max;
    else if (th < -th_max) over = th + th_max;
    if (over == 0.0) {
      if (dth) *dth = 0.0, *dom = 0.0;
      return 0.0;
    }
    if (dth) *dth = -k_stop, *dom = -b_stop;
    return -k_stop * over - b_stop * om;
  }
  double SupplyPressure(const double* s) const { return reservoir ? s[ic] : cfg.p_nominal; }

  bool Rhs(const double* s, double* f) const;
  void JacobianValues(const double* s, double* val) const;
  void BuildPattern();
  void SetupCvodes();
  bool IntegrateSegment(double len);
  bool Rk4Segment(double len);
  void ReadSensors(bool ok);

  static int CvRhs(realtype, N_Vector yv, N_Vector ydot, void* user) {
    const auto* m = static_cast<const Impl*>(user);
    return m->Rhs(N_VGetArrayPointer(yv), N_VGetArrayPointer(ydot)) ? 0 : 1;  // 1: recoverable
  }
  static int CvJac(realtype, N_Vector yv, N_Vector, SUNMatrix J, void* user, N_Vector, N_Vector, N_Vector) {
    auto* m = static_cast<Impl*>(user);
    // SUNMatZero clears the pattern too: write it back every time.
    sunindextype* rp = SUNSparseMatrix_IndexPointers(J);
    sunindextype* ci = SUNSparseMatrix_IndexValues(J);
    double* data = SUNSparseMatrix_Data(J);
    std::memcpy(rp, m->row_ptr.data(), sizeof(sunindextype) * m->row_ptr.size());
    std::memcpy(ci, m->col_idx.data(), sizeof(sunindextype) * m->col_idx.size());
    m->JacobianValues(N_VGetArrayPointer(yv), data);
    for (std::size_t k = 0; k < m->col_idx.size(); ++k)
      if (!std::isfinite(data[k])) return 1;
    return 0;
  }
};

SimRig::Impl::Impl(const RigConfig& config)
    : cfg(config),
      rng_spool(StreamSeed(config.seed, 1)),
      rng_sensor(StreamSeed(config.seed, 2)),
      rng_dist(StreamSeed(config.seed, 3)),
      rng_stale(StreamSeed(config.seed, 4)) {
  if (auto why = cfg.Explain(); !why.empty()) throw std::invalid_argument("SimRig: " + why);
  mode = cfg.EffectiveMode();
  n = cfg.n_act;
  nj = cfg.Joints();
  reservoir = cfg.compressor == CompressorModel::kReservoir;
  nx = 4 * n + 2 * nj + (reservoir ? 1 : 0);
  ic = reservoir ? 4 * n + 2 * nj : -1;

  chamber = ChamberGas::FromGas(cfg.gas, cfg.delta);
  a_seal = mode == RigMode::kHand ? cfg.muscle_a_seal : cfg.chamber_a_seal;
  v_tube = cfg.TubeVolumeM3();
  v_chamber = cfg.chamber_volume;
  v_base = cfg.joint.v_dead + v_tube;
  area = cfg.joint.area;
  r_p = cfg.joint.r_p;
  l_mid = cfg.joint.l_mid;
  wn = 2.0 * kPi * cfg.spool_frequency_hz;
  zeta = cfg.spool_damping;
  wc = 2.0 * kPi * cfg.pressure_cutoff_hz;
  inertia = cfg.joint.inertia + cfg.load_inertia;
  stiffness = cfg.joint.k_j + cfg.load_stiffness;
  damping = cfg.joint.b_j;
  th_max = cfg.joint.th_max;
  k_stop = cfg.stop_stiffness;
  b_stop = cfg.stop_damping;
  k_res = cfg.gas.SpecificGasConstant() * cfg.gas.T / cfg.reservoir_volume;
  tick_ns = std::max<std::int64_t>(1, std::llround(1e9 / cfg.rate_hz));
  dt = static_cast<double>(tick_ns) * 1e-9;
  delay_ns = std::llround(cfg.TubeDelay() * 1e9);
  dist_a = std::exp(-dt / cfg.disturbance_tau);
  dist_b = cfg.disturbance_std * std::sqrt(std::max(0.0, 1.0 - dist_a * dist_a));

  cmd.assign(n, kVentCommand);
  xi.assign(n, 0.0);
  target.assign(n, kVentCommand);
  dist.assign(nj, 0.0);
  applied.assign(n, kVentCommand);
  eta.assign(n, 0.0);
  stale_draw.assign(n, 1.0);
  lq_prev.assign(n, 0.0);
  lq_prev_ns.assign(n, 0);
  x_backup.assign(nx, 0.0);
  // Events pending at once: at most (delay + tick) / tick + 1.
  ring_cap = static_cast<int>((delay_ns + tick_ns) / tick_ns) + 3;
  ring_t.assign(ring_cap, 0);
  ring_u.assign(static_cast<std::size_t>(ring_cap) * n, 0.0);

  BuildPattern();
  SetupCvodes();

  // Initial state: vented chambers at rest, spools at the vent command.
  for (int i = 0; i < n; ++i) {
    x[4 * i] = cfg.p_room;
    x[4 * i + 1] = kVentCommand;
    x[4 * i + 2] = 0.0;
    x[4 * i + 3] = cfg.p_room;
  }
  for (int j = 0; j < nj; ++j) x[JointIndex(j)] = x[JointIndex(j) + 1] = 0.0;
  if (reservoir) x[ic] = cfg.p_nominal;
  if (cfg.integrator == RigIntegrator::kRk4) {
    k1.assign(nx, 0.0);
    k2.assign(nx, 0.0);
    k3.assign(nx, 0.0);
    k4.assign(nx, 0.0);
    xt.assign(nx, 0.0);
  }

  // Initial readings: exact (no noise drawn yet).
  sensors.n_act = n;
  sensors.t_ns = 0;
  sensors.p_r = cfg.p_room;
  sensors.p_c = SupplyPressure(x);
  for (int i = 0; i < n; ++i) {
    double v, vd;
    Volume(i, x, v, vd);
    const double res = cfg.length_resolution;
    lq_prev[i] = res > 0 ? std::round(l_mid / res) * res : l_mid;
    sensors.p[i] = cfg.p_room;
    sensors.v[i] = mode == RigMode::kHand ? v_base + area * lq_prev[i] : v;
    sensors.v_dot[i] = 0.0;
    sensors.valid[i] = true;
  }
}

SimRig::Impl::~Impl() {
  if (cvode) CVodeFree(&cvode);
  if (ls) SUNLinSolFree(ls);
  if (jac) SUNMatDestroy(jac);
  if (abstol) N_VDestroy(abstol);
  if (y) N_VDestroy(y);
  if (ctx) SUNContext_Free(&ctx);
}

void SimRig::Impl::BuildPattern() {
  struct E {
    int row, col;
    int* slot;
  };
  std::vector<E> entries;
  auto add = [&](int row, int col, int* slot) { entries.push_back({row, col, slot}); };
  j_pp.assign(n, -1), j_ps.assign(n, -1), j_pc.assign(n, -1), j_pth.assign(n, -1), j_pom.assign(n, -1);
  j_ssd.assign(n, -1), j_sds.assign(n, -1), j_sdsd.assign(n, -1), j_fp.assign(n, -1), j_ff.assign(n, -1);
  j_cp.assign(n, -1), j_cs.assign(n, -1), j_ss.assign(n, -1), j_thth.assign(nj, -1);
  j_thom.assign(nj, -1), j_omp1.assign(nj, -1), j_omp2.assign(nj, -1), j_omth.assign(nj, -1), j_omom.assign(nj, -1);
  for (int i = 0; i < n; ++i) {
    const int b = 4 * i;
    add(b, b, &j_pp[i]);
    add(b, b + 1, &j_ps[i]);
    if (reservoir) add(b, ic, &j_pc[i]);
    if (mode == RigMode::kHand) {
      add(b, JointIndex(i / 2), &j_pth[i]);
      add(b, JointIndex(i / 2) + 1, &j_pom[i]);
    }
    // Explicit (zero) diagonals: SUNMatScaleAddI on a CSR matrix without
    // them would rebuild (reallocate) the matrix at every Newton setup.
    add(b + 1, b + 1, &j_ss[i]);
    add(b + 1, b + 2, &j_ssd[i]);
    add(b + 2, b + 1, &j_sds[i]);
    add(b + 2, b + 2, &j_sdsd[i]);
    add(b + 3, b, &j_fp[i]);
    add(b + 3, b + 3, &j_ff[i]);
  }
  for (int j = 0; j < nj; ++j) {
    const int r = JointIndex(j);
    add(r, r, &j_thth[j]);
    add(r, r + 1, &j_thom[j]);
    add(r + 1, 4 * (2 * j), &j_omp1[j]);
    add(r + 1, 4 * (2 * j + 1), &j_omp2[j]);
    add(r + 1, r, &j_omth[j]);
    add(r + 1, r + 1, &j_omom[j]);
  }
  if (reservoir) {
    for (int i = 0; i < n; ++i) {
      add(ic, 4 * i, &j_cp[i]);
      add(ic, 4 * i + 1, &j_cs[i]);
    }
    add(ic, ic, &j_cc);
  }
  std::sort(entries.begin(), entries.end(),
            [](const E& a, const E& b) { return a.row != b.row ? a.row < b.row : a.col < b.col; });
  row_ptr.assign(nx + 1, 0);
  col_idx.resize(entries.size());
  for (std::size_t k = 0; k < entries.size(); ++k) {
    if (k > 0 && entries[k].row == entries[k - 1].row && entries[k].col == entries[k - 1].col)
      throw std::logic_error("SimRig: duplicate Jacobian entry");
    col_idx[k] = entries[k].col;
    *entries[k].slot = static_cast<int>(k);
    ++row_ptr[entries[k].row + 1];
  }
  for (int r = 0; r < nx; ++r) row_ptr[r + 1] += row_ptr[r];
  jac_val.assign(entries.size(), 0.0);
}

void SimRig::Impl::SetupCvodes() {
  auto check = [](bool ok, const char* what) {
    if (!ok) throw std::runtime_error(std::string("SimRig: SUNDIALS ") + what + " failed");
  };
  check(SUNContext_Create(nullptr, &ctx) == 0, "SUNContext_Create");
  y = N_VNew_Serial(nx, ctx);
  check(y != nullptr, "N_VNew_Serial");
  N_VConst(0.0, y);
  x = N_VGetArrayPointer(y);
  if (cfg.integrator != RigIntegrator::kCvodes) return;  // RK4 keeps its state in y too

  abstol = N_VClone(y);
  check(abstol != nullptr, "N_VClone");
  double* at = N_VGetArrayPointer(abstol);
  for (int i = 0; i < n; ++i) {
    at[4 * i] = cfg.rtol * kPressureScale;
    at[4 * i + 1] = cfg.rtol * kSpoolScale;
    at[4 * i + 2] = cfg.rtol * kSpoolRateScale;
    at[4 * i + 3] = cfg.rtol * kPressureScale;
  }
  for (int j = 0; j < nj; ++j) {
    at[JointIndex(j)] = cfg.rtol * kAngleScale;
    at[JointIndex(j) + 1] = cfg.rtol * kRateScale;
  }
  if (reservoir) at[ic] = cfg.rtol * kPressureScale;

  cvode = CVodeCreate(CV_BDF, ctx);
  check(cvode != nullptr, "CVodeCreate");
  check(CVodeSetErrHandlerFn(cvode, SilentErrorHandler, nullptr) == CV_SUCCESS, "CVodeSetErrHandlerFn");
  check(CVodeInit(cvode, &Impl::CvRhs, 0.0, y) == CV_SUCCESS, "CVodeInit");
  check(CVodeSVtolerances(cvode, cfg.rtol, abstol) == CV_SUCCESS, "CVodeSVtolerances");
  check(CVodeSetUserData(cvode, this) == CV_SUCCESS, "CVodeSetUserData");
  check(CVodeSetMaxNumSteps(cvode, kMaxStepsPerSegment) == CV_SUCCESS, "CVodeSetMaxNumSteps");
  jac = SUNSparseMatrix(nx, nx, static_cast<sunindextype>(col_idx.size()), CSR_MAT, ctx);
  check(jac != nullptr, "SUNSparseMatrix");
  ls = SUNLinSol_KLU(y, jac, ctx);
  check(ls != nullptr, "SUNLinSol_KLU");
  ls->ops->initialize = KluInitializeKeepingSymbolic;
  check(CVodeSetLinearSolver(cvode, ls, jac) == CV_SUCCESS, "CVodeSetLinearSolver");
  check(CVodeSetJacFn(cvode, &Impl::CvJac) == CV_SUCCESS, "CVodeSetJacFn");
}

bool SimRig::Impl::Rhs(const double* s, double* f) const {
  const double ps = SupplyPressure(s);
  const double two_zeta_wn = 2.0 * zeta * wn, wn2 = wn * wn;
  double supply_draw = 0.0;
  bool ok = true;
  for (int i = 0; i < n; ++i) {
    const int b = 4 * i;
    const double p = s[b];
    double v, vd;
    Volume(i, s, v, vd);
    if (!(p > 0) || !(v > 0)) return false;
    const PortFlows<double> q = Flows(p, s[b + 1], ps);
    const double qs = q.supply;
    f[b] = ChamberPressureRate(chamber, q.supply - q.exhaust, p, v, vd);
    f[b + 1] = s[b + 2];
    f[b + 2] = wn2 * (target[i] - s[b + 1]) - two_zeta_wn * s[b + 2];
    f[b + 3] = wc * (p - s[b + 3]);
    supply_draw += qs;
    ok = ok && std::isfinite(f[b]);
  }
  for (int j = 0; j < nj; ++j) {
    const int r = JointIndex(j);
    const double th = s[r], om = s[r + 1];
    const double torque = r_p * area * (s[4 * (2 * j)] - s[4 * (2 * j + 1)]) - damping * om - stiffness * th +
                          StopTorque(th, om, nullptr, nullptr) + dist[j];
    f[r] = om;
    f[r + 1] = torque / inertia;
  }
  if (reservoir) {
    f[ic] = k_res * ((pump ? cfg.pump_mass_flow : 0.0) - supply_draw);
    ok = ok && std::isfinite(f[ic]);
  }
  return ok;
}

void SimRig::Impl::JacobianValues(const double* s, double* val) const {
  const double ps = SupplyPressure(s);
  double dc_dc = 0.0;
  for (int i = 0; i < n; ++i) {
    const int b = 4 * i;
    const double p = s[b];
    double v, vd;
    Volume(i, s, v, vd);
    const PortFlows<Dual<3>> q = Flows(SeedDual<3>(p, 0), SeedDual<3>(s[b + 1], 1), SeedDual<3>(ps, 2));
    const Dual<3>& qs = q.supply;
    const Dual<3> rate = ChamberPressureRate(chamber, Dual<3>(q.supply - q.exhaust), SeedDual<3>(p, 0), v, vd);
    const double pdot = rate.value();
    val[j_pp[i]] = rate.derivatives()(0);
    val[j_ps[i]] = rate.derivatives()(1);
    if (reservoir) val[j_pc[i]] = rate.derivatives()(2);
    if (mode == RigMode::kHand) {
      const double sign = (i % 2 == 0) ? 1.0 : -1.0;
      const double dv_dth = sign * area * r_p;  // also d v_dot / d th_dot
      val[j_pth[i]] = (-pdot / v) * dv_dth;
      val[j_pom[i]] = (-chamber.kappa * p / v) * dv_dth;
    }
    val[j_ss[i]] = 0.0;
    val[j_ssd[i]] = 1.0;
    val[j_sds[i]] = -wn * wn;
    val[j_sdsd[i]] = -2.0 * zeta * wn;
    val[j_fp[i]] = wc;
    val[j_ff[i]] = -wc;
    if (reservoir) {
      val[j_cp[i]] = -k_res * qs.derivatives()(0);
      val[j_cs[i]] = -k_res * qs.derivatives()(1);
      dc_dc += -k_res * qs.derivatives()(2);
    }
  }
  for (int j = 0; j < nj; ++j) {
    const int r = JointIndex(j);
    double dth = 0, dom = 0;
    StopTorque(s[r], s[r + 1], &dth, &dom);
    val[j_thth[j]] = 0.0;
    val[j_thom[j]] = 1.0;
    val[j_omp1[j]] = r_p * area / inertia;
    val[j_omp2[j]] = -r_p * area / inertia;
    val[j_omth[j]] = (-stiffness + dth) / inertia;
    val[j_omom[j]] = (-damping + dom) / inertia;
  }
  if (reservoir) val[j_cc] = dc_dc;
}

bool SimRig::Impl::IntegrateSegment(double len) {
  if (cfg.integrator == RigIntegrator::kRk4) return Rk4Segment(len);
  if (CVodeReInit(cvode, 0.0, y) != CV_SUCCESS) return false;
  if (CVodeSetStopTime(cvode, len) != CV_SUCCESS) return false;
  double t = 0.0;
  const int flag = CVode(cvode, len, y, &t, CV_NORMAL);
  long nst = 0;
  if (CVodeGetNumSteps(cvode, &nst) == CV_SUCCESS) last_steps += nst;
  if (flag < 0) return false;
  for (int k = 0; k < nx; ++k)
    if (!std::isfinite(x[k])) return false;
  return true;
}

bool SimRig::Impl::Rk4Segment(double len) {
  const int steps = std::max(1, static_cast<int>(std::ceil(cfg.rk4_substeps * (len / dt) - 1e-9)));
  const double h = len / steps;
  const Rk4Scratch<double> w{k1.data(), k2.data(), k3.data(), k4.data(), xt.data()};
  const auto rate = [this](double, const double* s, double* f) { return Rhs(s, f); };
  for (int step = 0; step < steps; ++step)
    if (!Rk4StepTimed(rate, nx, x, h, w)) return false;
  last_steps += steps;
  return true;
}

void SimRig::Impl::ReadSensors(bool ok) {
  RigSensors& out = sensors;
  out.t_ns = now_ns;
  out.n_act = n;
  out.p_r = cfg.p_room;
  out.p_c = SupplyPressure(x) + cfg.pressure_noise_std * eta_pc;
  out.stale = false;
  const double res = cfg.length_resolution;
  for (int i = 0; i < n; ++i) {
    if (stale_draw[i] < cfg.stale_probability) {  // this reading did not refresh: hold it
      out.stale = true;
      out.valid[i] = ok && out.valid[i];
      continue;
    }
    out.p[i] = x[4 * i + 3] + cfg.pressure_noise_std * eta[i];
    if (mode == RigMode::kHand) {
      const int ij = JointIndex(i / 2);
      const double sign = (i % 2 == 0) ? 1.0 : -1.0;
      const double l = l_mid + sign * r_p * x[ij];
      const double lq = res > 0 ? std::round(l / res) * res : l;
      out.v[i] = v_base + area * lq;
      // Differenced since the last refresh (one tick unless readings went stale).
      out.v_dot[i] = area * (lq - lq_prev[i]) / (static_cast<double>(now_ns - lq_prev_ns[i]) * 1e-9);
      lq_prev[i] = lq;
      lq_prev_ns[i] = now_ns;
    } else {
      out.v[i] = v_chamber + v_tube;
      out.v_dot[i] = 0.0;
    }
    out.valid[i] = ok && std::isfinite(out.p[i]) && std::isfinite(out.v[i]) && std::isfinite(out.v_dot[i]);
  }
}

// ---- SimRig ---------------------------------------------------------------------

SimRig::SimRig(const RigConfig& config) : impl_(std::make_unique<Impl>(config)) {}
SimRig::~SimRig() = default;

const RigSensors& SimRig::Advance(const double* u_commands, double command_offset_s) {
  Impl& m = *impl_;
  const int n = m.n;
  for (int i = 0; i < n; ++i) {
    const double u = u_commands[i];
    m.applied[i] = std::isfinite(u) ? std::clamp(u, m.cfg.u_min, m.cfg.u_max) : kVentCommand;
  }
  std::int64_t offset_ns = 0;
  if (std::isfinite(command_offset_s) && command_offset_s > 0)
    offset_ns = std::min<std::int64_t>(m.tick_ns - 1, std::llround(command_offset_s * 1e9));
  // Queue the command; the ring never overflows (capacity covers the delay),
  // but if it ever did the oldest pending event is applied at once.
  if (m.ring_count == m.ring_cap) {
    std::memcpy(m.cmd.data(), &m.ring_u[static_cast<std::size_t>(m.ring_head) * n], sizeof(double) * n);
    m.ring_head = (m.ring_head + 1) % m.ring_cap;
    --m.ring_count;
  }
  const int tail = (m.ring_head + m.ring_count) % m.ring_cap;
  m.ring_t[tail] = m.now_ns + offset_ns + m.delay_ns;
  std::memcpy(&m.ring_u[static_cast<std::size_t>(tail) * n], m.applied.data(), sizeof(double) * n);
  ++m.ring_count;

  // This tick's random draws, always the same number per stream.
  for (int i = 0; i < n; ++i) m.xi[i] = m.rng_spool.Normal();
  for (int j = 0; j < m.nj; ++j) m.dist[j] = m.dist_a * m.dist[j] + m.dist_b * m.rng_dist.Normal();
  for (int i = 0; i < n; ++i) m.eta[i] = m.rng_sensor.Normal();
  m.eta_pc = m.rng_sensor.Normal();
  for (int i = 0; i < n; ++i) m.stale_draw[i] = m.rng_stale.Uniform();

  std::memcpy(m.x_backup.data(), m.x, sizeof(double) * m.nx);
  m.last_steps = 0;
  const std::int64_t t_end = m.now_ns + m.tick_ns;
  std::int64_t seg = m.now_ns;
  bool ok = true;
  while (seg < t_end) {
    while (m.ring_count > 0 && m.ring_t[m.ring_head] <= seg) {
      std::memcpy(m.cmd.data(), &m.ring_u[static_cast<std::size_t>(m.ring_head) * n], sizeof(double) * n);
      m.ring_head = (m.ring_head + 1) % m.ring_cap;
      --m.ring_count;
    }
    const std::int64_t seg_end =
        (m.ring_count > 0 && m.ring_t[m.ring_head] < t_end) ? m.ring_t[m.ring_head] : t_end;
    for (int i = 0; i < n; ++i) {
      const double w = m.cmd[i] / m.cfg.spool_noise_width;
      m.target[i] = m.cmd[i] + m.cfg.spool_noise_std * std::exp(-w * w) * m.xi[i];
    }
    if (!m.IntegrateSegment(static_cast<double>(seg_end - seg) * 1e-9)) {
      ok = false;
      break;
    }
    seg = seg_end;
  }
  if (!ok) {
    std::memcpy(m.x, m.x_backup.data(), sizeof(double) * m.nx);
    m.healthy = false;
    ++m.failures;
  }
  m.now_ns = t_end;
  ++m.ticks;
  if (m.reservoir) {
    const double ps = m.x[m.ic];
    if (ps < m.cfg.p_on) m.pump = true;
    else if (ps > m.cfg.p_off) m.pump = false;
  }
  m.ReadSensors(ok);
  return m.sensors;
}

const RigConfig& SimRig::config() const { return impl_->cfg; }
RigMode SimRig::mode() const { return impl_->mode; }
int SimRig::n_act() const { return impl_->n; }
int SimRig::n_joints() const { return impl_->nj; }
double SimRig::dt() const { return impl_->dt; }
std::int64_t SimRig::tick_ns() const { return impl_->tick_ns; }
std::int64_t SimRig::ticks() const { return impl_->ticks; }
std::int64_t SimRig::now_ns() const { return impl_->now_ns; }
const RigSensors& SimRig::sensors() const { return impl_->sensors; }
bool SimRig::healthy() const { return impl_->healthy; }
std::uint64_t SimRig::integration_failures() const { return impl_->failures; }
long SimRig::last_internal_steps() const { return impl_->last_steps; }

double SimRig::true_pressure(int i) const { return impl_->x[4 * i]; }
double SimRig::filtered_pressure(int i) const { return impl_->x[4 * i + 3]; }
double SimRig::spool_position(int i) const { return impl_->x[4 * i + 1]; }
double SimRig::applied_command(int i) const { return impl_->applied[i]; }
double SimRig::true_volume(int i) const {
  double v, vd;
  impl_->Volume(i, impl_->x, v, vd);
  return v;
}
double SimRig::true_volume_rate(int i) const {
  double v, vd;
  impl_->Volume(i, impl_->x, v, vd);
  return vd;
}
double SimRig::joint_angle(int j) const { return impl_->x[impl_->JointIndex(j)]; }
double SimRig::joint_rate(int j) const { return impl_->x[impl_->JointIndex(j) + 1]; }
double SimRig::disturbance_torque(int j) const { return impl_->dist[j]; }
double SimRig::supply_pressure() const { return impl_->SupplyPressure(impl_->x); }
bool SimRig::pump_on() const { return impl_->pump; }

int SimRig::state_size() const { return impl_->nx; }
const double* SimRig::state() const { return impl_->x; }
int SimRig::jacobian_nonzeros() const { return static_cast<int>(impl_->col_idx.size()); }

bool SimRig::Rhs(const double* x, double* xdot) const {
  Impl& m = *impl_;
  // The inputs of the next tick's first segment, without noise.
  for (int i = 0; i < m.n; ++i) m.target[i] = m.cmd[i];
  return m.Rhs(x, xdot);
}

void SimRig::JacobianDense(const double* x, double* jac) const {
  Impl& m = *impl_;
  for (int i = 0; i < m.n; ++i) m.target[i] = m.cmd[i];
  m.JacobianValues(x, m.jac_val.data());
  std::fill(jac, jac + static_cast<std::size_t>(m.nx) * m.nx, 0.0);
  for (int r = 0; r < m.nx; ++r)
    for (sunindextype k = m.row_ptr[r]; k < m.row_ptr[r + 1]; ++k)
      jac[static_cast<std::size_t>(r) * m.nx + m.col_idx[k]] = m.jac_val[k];
}

}  // namespace pneuma
