#include "pneuma/problems/ocp.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "pneuma/problems/stacked.h"

namespace pneuma {

void CostDerivatives::Resize(int nx, int nu) {
  lx.setZero(nx);
  lu.setZero(nu);
  lxx.setZero(nx, nx);
  lux.setZero(nu, nx);
  luu.setZero(nu, nu);
}

void Dynamics::StepHessian(const StageView&, ConstVec, ConstVec, ConstVec, Mat, DynamicsData&) const {
  throw std::logic_error("this dynamics model has no second derivatives");
}
void Dynamics::Rate(const StageView&, ConstVec, ConstVec, Vec) const {
  throw std::logic_error("this dynamics model has no continuous form");
}
void Dynamics::RateDiff(const StageView&, ConstVec, ConstVec, Vec, Mat, Mat) const {
  throw std::logic_error("this dynamics model has no continuous form");
}
void Dynamics::RateHessian(const StageView&, ConstVec, ConstVec, ConstVec, Mat) const {
  throw std::logic_error("this dynamics model has no continuous form");
}

void Trajectory::Resize(int N, int nx, int nu) {
  xs.assign(N + 1, Eigen::VectorXd::Zero(nx));
  us.assign(N, Eigen::VectorXd::Zero(nu));
}

StageView Problem::View(int k) const {
  StageView s;
  s.k = k;
  s.t = t0 + k * dt;
  s.dt = dt;
  const int ne = n_exo(), nr = n_ref();
  s.exo = ne > 0 ? exo.data() + static_cast<size_t>(k) * ne : nullptr;
  s.ref = nr > 0 ? ref.data() + static_cast<size_t>(k) * nr : nullptr;
  return s;
}

void Problem::Resample() {
  exo.resize(static_cast<size_t>(N + 1) * n_exo());
  ref.resize(static_cast<size_t>(N + 1) * n_ref());
  SetStartTime(t0);
}

void Problem::SetStartTime(double start) { SetStartTime(start, nullptr); }

void Problem::SetStartTime(double start, const ActuatorInputs* held) { MoveStart(start, held, false); }

void Problem::AdvanceStartTime(double start, const ActuatorInputs* held) { MoveStart(start, held, true); }

void Problem::MoveStart(double start, const ActuatorInputs* held, bool reuse) {
  // Reusable when 1..N whole steps forward (a driver's clock in integer ns
  // gives |steps - m| ~ 1e-13): those nodes' reference samples move forward.
  int shift = 0;
  if (reuse) {
    const double steps = (start - t0) / dt;
    const long m = std::lround(steps);
    if (m >= 1 && m <= N && std::abs(steps - static_cast<double>(m)) < 1e-9) shift = static_cast<int>(m);
  }
  t0 = start;
  if (separable()) {
    for (size_t b = 0; b < blocks.size(); ++b)
      blocks[b].MoveStart(start, held ? held + block_layout.exo[b] : nullptr, reuse);
    GatherBlockSamples();
    return;
  }
  const size_t nr = n_ref();
  if (shift > 0) std::copy(ref.begin() + static_cast<size_t>(shift) * nr, ref.end(), ref.begin());
  SampleNodes(shift > 0 ? N + 1 - shift : 0, held);
}

// Inputs at every node (held, or sampled: exo may hold the last call's held
// values, not samples), references from node first_ref on.
void Problem::SampleNodes(int first_ref, const ActuatorInputs* held) {
  const int ne = n_exo(), nr = n_ref();
  for (int k = 0; k <= N; ++k) {
    const double t = t0 + k * dt;
    ActuatorInputs* node_exo = exo.data() + static_cast<size_t>(k) * ne;
    if (ne > 0 && held) std::copy(held, held + ne, node_exo);
    else if (ne > 0 && exogenous) exogenous->At(t, node_exo);
    if (k >= first_ref)
      for (int j = 0; j < nr; ++j) ref[static_cast<size_t>(k) * nr + j] = references[j]->At(t);
  }
}

// The stacked arrays keep the blocks' samples in node-major order.
void Problem::GatherBlockSamples() {
  const int ne = n_exo(), nr = n_ref();
  for (size_t bi = 0; bi < blocks.size(); ++bi) {
    const Problem& b = blocks[bi];
    const int bne = b.n_exo(), bnr = b.n_ref(), eo = block_layout.exo[bi], ro = block_layout.ref[bi];
    for (int k = 0; k <= N; ++k) {
      for (int a = 0; a < bne; ++a) exo[static_cast<size_t>(k) * ne + eo + a] = b.exo[static_cast<size_t>(k) * bne + a];
      for (int j = 0; j < bnr; ++j) ref[static_cast<size_t>(k) * nr + ro + j] = b.ref[static_cast<size_t>(k) * bnr + j];
    }
  }
}

void Problem::SetInitialState(ConstVec x) {
  x0 = x;
  for (size_t b = 0; b < blocks.size(); ++b) blocks[b].SetInitialState(x.segment(block_layout.x[b], blocks[b].nx()));
}

void Problem::HoldInputs(const ActuatorInputs* inputs) {
  const int ne = n_exo();
  for (int k = 0; k <= N; ++k)
    for (int a = 0; a < ne; ++a) exo[static_cast<size_t>(k) * ne + a] = inputs[a];
  for (size_t b = 0; b < blocks.size(); ++b) blocks[b].HoldInputs(inputs + block_layout.exo[b]);
}

std::string Problem::Explain() const {
  if (!dynamics) return "problem has no dynamics";
  if (!cost) return "problem has no cost";
  if (N < 1) return fmt::format("horizon N must be >= 1 (got {})", N);
  if (!(std::isfinite(dt) && dt > 0)) return fmt::format("dt must be > 0 s (got {})", dt);
  if (x0.size() != nx()) return fmt::format("x0 has {} entries, the model has {} states", x0.size(), nx());
  if (!x0.allFinite()) return "x0 must be finite";
  if (u_min.size() != nu() || u_max.size() != nu()) return fmt::format("bounds need {} entries", nu());
  for (int i = 0; i < nu(); ++i)
    if (!(u_min[i] < u_max[i])) return fmt::format("u_min must be < u_max (got {} >= {})", u_min[i], u_max[i]);
  if (!separable()) {
    if (static_cast<int>(references.size()) != n_ref())
      return fmt::format("cost reads {} reference channels, problem has {}", n_ref(), references.size());
    if (n_exo() > 0 && (!exogenous || exogenous->n_act() != n_exo()))
      return fmt::format("dynamics read inputs of {} actuators; the input schedule does not match", n_exo());
  }
  if (exo.size() != static_cast<size_t>(N + 1) * n_exo() || ref.size() != static_cast<size_t>(N + 1) * n_ref())
    return "problem data not sampled for this horizon (call Resample)";
  for (const auto& b : blocks)
    if (auto why = b.Explain(); !why.empty()) return "block " + b.name + ": " + why;
  return {};
}

double Problem::Evaluate(const Trajectory& traj) const {
  double J = 0;
  for (int k = 0; k < N; ++k) J += cost->Stage(View(k), traj.xs[k], traj.us[k]);
  return J + cost->Terminal(View(N), traj.xs[N]);
}

void Problem::Rollout(Trajectory& traj, DynamicsData& data) const {
  traj.xs[0] = x0;
  for (int k = 0; k < N; ++k) dynamics->Step(View(k), traj.xs[k], traj.us[k], traj.xs[k + 1], data);
}

int Problem::ConstraintRows() const {
  int rows = 0;
  for (const auto& c : constraints) rows += N * c->n_stage() + c->n_terminal();
  return rows;
}

double Problem::MaxViolation(const Trajectory& traj) const {
  // std::max drops NaN: a non-finite command or constraint value is an infinite violation.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  double worst = 0;
  for (int k = 0; k < N; ++k)
    for (int i = 0; i < nu(); ++i) {
      if (!std::isfinite(traj.us[k][i])) return kInf;
      worst = std::max({worst, u_min[i] - traj.us[k][i], traj.us[k][i] - u_max[i]});
    }
  for (const auto& c : constraints) {
    Eigen::VectorXd g(std::max(c->n_stage(), c->n_terminal()));
    for (int k = 0; k < N; ++k) {
      auto gs = g.head(c->n_stage());
      c->Stage(View(k), traj.xs[k], traj.us[k], gs);
      if (!gs.allFinite()) return kInf;
      if (gs.size() > 0) worst = std::max(worst, gs.maxCoeff());
    }
    if (c->n_terminal() > 0) {
      auto gt = g.head(c->n_terminal());
      c->Terminal(View(N), traj.xs[N], gt);
      if (!gt.allFinite()) return kInf;
      worst = std::max(worst, gt.maxCoeff());
    }
  }
  return worst;
}

Problem StackBlocks(std::string name, std::vector<Problem> blocks) {
  if (blocks.empty()) throw std::invalid_argument("StackBlocks needs at least one block");
  BlockLayout L;
  L.x = L.u = L.exo = L.ref = {0};
  std::vector<std::shared_ptr<const Dynamics>> dyn;
  std::vector<std::shared_ptr<const Cost>> costs;
  for (const Problem& b : blocks) {
    if (b.N != blocks[0].N || b.dt != blocks[0].dt)
      throw std::invalid_argument("stacked blocks must share N and dt");
    L.x.push_back(L.x.back() + b.nx());
    L.u.push_back(L.u.back() + b.nu());
    L.exo.push_back(L.exo.back() + b.n_exo());
    L.ref.push_back(L.ref.back() + b.n_ref());
    dyn.push_back(b.dynamics);
    costs.push_back(b.cost);
  }
  Problem p;
  p.name = std::move(name);
  p.N = blocks[0].N;
  p.dt = blocks[0].dt;
  p.t0 = blocks[0].t0;
  p.x0.resize(L.x.back());
  p.u_min.resize(L.u.back());
  p.u_max.resize(L.u.back());
  for (size_t b = 0; b < blocks.size(); ++b) {
    p.x0.segment(L.x[b], blocks[b].nx()) = blocks[b].x0;
    p.u_min.segment(L.u[b], blocks[b].nu()) = blocks[b].u_min;
    p.u_max.segment(L.u[b], blocks[b].nu()) = blocks[b].u_max;
    for (const auto& c : blocks[b].constraints) p.constraints.push_back(SliceConstraint(c, static_cast<int>(b), L));
    for (size_t i = 0; i < blocks[b].pressure_index.size(); ++i) {
      p.pressure_index.push_back(L.x[b] + blocks[b].pressure_index[i]);
      const int r = blocks[b].pressure_ref_index[i];
      p.pressure_ref_index.push_back(r < 0 ? -1 : L.ref[b] + r);
    }
  }
  p.dynamics = StackDynamics(std::move(dyn), L);
  p.cost = StackCosts(std::move(costs), L);
  p.blocks = std::move(blocks);
  p.block_layout = L;
  p.Resample();
  return p;
}

}  // namespace pneuma
