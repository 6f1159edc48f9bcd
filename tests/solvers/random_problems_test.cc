// Seeded property test of every solver (issue 8, robustness of the solvers):
// a few hundred random valid problems (each shipped problem as a template,
// its parameters drawn across their valid ranges, random references,
// horizons, bounds, initial states and constraints), each written as a
// problem file and read back through the strict loader, then solved by every
// registered solver that supports it. Properties:
//   - Solve returns a status (never throws, never crashes);
//   - a result marked success (converged/acceptable) has a finite J, finite
//     states and commands, commands inside the bounds, states that are the
//     rollout of its commands through F (and J their cost), and path
//     constraints met, within the tolerance stated per solver below.
// The seed is printed; PNEUMA_RANDOM_PROBLEMS_SEED changes it,
// PNEUMA_RANDOM_PROBLEMS_COUNT the number of problems, and
// PNEUMA_RANDOM_PROBLEMS_ONLY=I runs only problem I (to reproduce a failure,
// whose message also carries the problem file), PNEUMA_RANDOM_PROBLEMS_DUMP=DIR
// writes every problem file into DIR (for `pneuma solve DIR/random-I.yaml`).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/problems/registry.h"
#include "pneuma/solvers/registry.h"

namespace pneuma {
namespace {

constexpr double kPi = 3.14159265358979323846;

uint64_t EnvU64(const char* name, uint64_t fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtoull(v, nullptr, 10) : fallback;
}

class Rng {
 public:
  explicit Rng(uint64_t seed) : g_(seed) {}
  double U(double a, double b) { return std::uniform_real_distribution<double>(a, b)(g_); }
  double LogU(double a, double b) { return std::exp(U(std::log(a), std::log(b))); }
  int I(int a, int b) { return std::uniform_int_distribution<int>(a, b)(g_); }
  bool P(double p) { return U(0, 1) < p; }
  uint64_t Seed() { return g_() % 100000; }

 private:
  std::mt19937_64 g_;
};

void DrawChamberReference(Rng& r, ReferenceConfig& ref) {
  switch (r.I(0, 4)) {
    case 0:
      ref.kind = ReferenceKind::kSine;
      ref.offset = r.U(150, 600);
      ref.amplitude = r.U(0, 250);
      ref.freq_hz = r.U(0, 5);
      ref.phase_rad = r.U(-kPi, kPi);
      break;
    case 1:
    case 2:
      ref.kind = r.P(0.5) ? ReferenceKind::kSteps : ReferenceKind::kRandom;
      ref.low = r.U(110, 400);
      ref.high = ref.low + r.U(20, 400);
      ref.hold_s = r.U(0.02, 0.5);
      ref.cutoff_hz = r.LogU(0.5, 10);
      ref.seed = r.Seed();
      break;
    case 3:
      ref.kind = ReferenceKind::kJump;
      ref.low = r.U(110, 400);
      ref.high = ref.low + r.U(40, 400);
      ref.amplitude = r.U(0, 0.45) * (ref.high - ref.low);
      ref.freq_hz = r.U(0, 5);
      ref.mean_interval_s = r.U(0.05, 1.0);
      ref.seed = r.Seed();
      break;
    default: {
      ref.kind = ReferenceKind::kLevels;
      const int m = r.I(1, 5);
      ref.times_s = {0.0};
      ref.levels = {r.U(110, 650)};
      for (int i = 1; i < m; ++i) {
        ref.times_s.push_back(ref.times_s.back() + r.U(0.01, 0.2));
        ref.levels.push_back(r.U(110, 650));
      }
    }
  }
}

void DrawJointReference(Rng& r, double th_max, ReferenceConfig& ref) {
  const double lim = 0.8 * th_max;  // the joint's reference must stay within +-th_max
  switch (r.I(0, 2)) {
    case 0:
      ref.kind = ReferenceKind::kSine;
      ref.offset = r.U(-0.3, 0.3) * lim;
      ref.amplitude = r.U(0, lim - std::abs(ref.offset));
      ref.freq_hz = r.U(0, 3);
      ref.phase_rad = r.U(-kPi, kPi);
      break;
    case 1:
      ref.kind = r.P(0.5) ? ReferenceKind::kSteps : ReferenceKind::kRandom;
      ref.low = r.U(-lim, 0.2 * lim);
      ref.high = r.U(ref.low + 0.1 * lim, lim);
      ref.hold_s = r.U(0.05, 0.5);
      ref.cutoff_hz = r.LogU(0.5, 5);
      ref.seed = r.Seed();
      break;
    default:
      ref.kind = ReferenceKind::kLevels;
      ref.times_s = {0.0, r.U(0.02, 0.2)};
      ref.levels = {r.U(-lim, lim), r.U(-lim, lim)};
  }
}

void DrawParametric(Rng& r, ParametricParams& c) {
  c.c2 = r.U(-0.1, 0.1);
  c.c3 *= r.U(0.5, 2.0);
  c.c4 *= r.LogU(0.5, 2.0);
  // Wide enough that some draws break r(u) > 0 over the bounds (redrawn).
  c.c7 *= r.LogU(0.3, 3.0);
  c.c8 = r.U(-0.95, 0.95);
  c.c9 *= r.LogU(0.2, 3.0);
  c.cg *= r.U(0.5, 2.0);
  c.c5 = r.P(0.3) ? r.U(-0.05, 0.05) : 0.0;
  c.c6 = r.P(0.3) ? r.U(0.0, 0.1) : 0.0;
}

void DrawThinPlate(Rng& r, ProblemConfig& c) {
  ValveParams& v = c.thinplate.valve;
  v.a_max *= r.LogU(0.5, 2.0);
  v.a_leak = r.LogU(1e-11, 1e-9);
  v.k *= r.U(0.6, 1.6);
  v.u0 += r.U(-0.2, 0.2);
  c.thinplate.delta = r.LogU(1e-3, 2e-2);
  c.thinplate.gas.T = r.U(273, 313);
  if (r.P(0.3)) c.thinplate.a_seal = r.LogU(1e-9, 3e-8);
  c.integrator.substeps = r.I(5, 15);
  // CVODES is the slow integrator (and ipopt-ms falls back to L-BFGS on it): rarely.
  if (r.P(0.1)) c.integrator.kind = Integrator::kCvodes;
}

/// One random problem from template `name`. May be invalid (cross-field rules
/// such as r(u) > 0 over the bounds): the caller redraws then.
ProblemConfig DrawProblem(Rng& r, const std::string& name) {
  ProblemConfig c = ShippedProblemConfig(name);
  const bool joint = c.model == ModelKind::kJoint;
  c.N = r.I(10, 40);
  c.dt = r.LogU(0.002, 0.02);
  c.t0 = r.P(0.5) ? r.U(0, 2) : 0.0;
  c.pr_kPa = r.U(95, 105);
  c.pc_kPa = r.U(400, 800);
  c.u_min = r.U(-5, 0.5);
  c.u_max = std::min(5.0, c.u_min + r.U(0.2, 8.0));
  if (r.P(0.5)) c.x0_p_kPa = r.U(c.pr_kPa, c.pc_kPa);
  else c.x0_p_kPa = c.pr_kPa;
  c.x0_w = r.P(0.5) ? r.U(-2, 2) : 0.0;
  TrackingWeights& w = c.cost;
  w.penalty = r.P(0.5) ? Penalty::kQuadratic : Penalty::kSmoothAbs;
  w.alpha_p = r.LogU(0.1, 10);
  w.alpha_u = r.LogU(1e-6, 1e-2);
  w.alpha_w = r.LogU(1e-6, 1e-2);
  w.eps_p = r.LogU(1e-4, 1e-2);
  w.eps_u = r.LogU(1e-3, 1e-1);
  w.udes = r.P(0.3) ? r.U(c.u_min, c.u_max) : 0.0;
  if (c.model == ModelKind::kParametric || joint) DrawParametric(r, c.parametric);
  if (c.model == ModelKind::kThinPlate) DrawThinPlate(r, c);
  if (!c.hand && !joint) {
    c.volume.volume_cm3 = r.LogU(1, 20);
    DrawChamberReference(r, c.reference);
  }
  if (c.volume.moving) {
    c.volume.base_cm3 = r.U(1, 5);
    c.volume.area_m2 *= r.U(0.5, 2);
    c.volume.l_mid_mm = r.U(10, 30);
    c.volume.l_amp_mm = r.U(0, c.volume.l_mid_mm);
    c.volume.freq_hz = r.U(0, 2);
  }
  if (joint) {
    JointParams& j = c.joint;
    j.area *= r.U(0.7, 1.4);
    j.inertia *= r.LogU(0.5, 2);
    j.b_j *= r.U(0.5, 2);
    j.k_j *= r.U(0, 2);
    j.th_max = std::min(r.U(0.3, 0.8), 0.9 * j.l_mid / j.r_p);
    c.joint_substeps = r.I(2, 6);
    c.x0_th = r.U(-0.5, 0.5) * j.th_max;
    c.x0_th_dot = r.U(-1, 1);
    w.alpha_th = r.LogU(1, 100);
    w.alpha_cc = r.LogU(1e-4, 1e-2);
    DrawJointReference(r, j.th_max, c.reference);
  }
  if (c.hand) {
    c.hand_config.n_act = r.I(1, 4);
    c.hand_config.seed = r.Seed();
  }
  if (r.P(0.3)) {
    c.constraints.has_p_max = true;
    c.constraints.p_max_kPa = r.U(250, 700);
  }
  if (r.P(0.3)) {
    c.constraints.has_du_max = true;
    c.constraints.du_max = r.LogU(0.05, 1.0);
  }
  return c;
}

// Solve-time budget: plain DDP is cheap; Ipopt (serialized process-wide, ~10x
// slower) sees every kIpoptStride-th problem with its iterations capped.
constexpr int kDdpIterations = 100;
constexpr int kIpoptIterations = 60;
constexpr int kIpoptStride = 3;

struct Tolerances {
  double bounds;       ///< commands outside [u_min, u_max] [V]
  double constraints;  ///< path constraint g <= tol on the rollout through F (g in MPa or V)
};

// Per solver, for successes. DDP: bounds are clamped/projected exactly;
// alddp stops at max violation <= 1e-6 (violation_tolerance). Ipopt: final
// iterates honour the original bounds; constraints to its tolerances. Direct
// collocation meets p_max at its collocation nodes on the continuous
// dynamics, not on the rollout through F that J and this check use: the
// difference is the discretization error (measured up to 1.5 kPa over three
// seeds; 5 kPa allowed).
Tolerances TolerancesFor(const std::string& solver) {
  if (solver == "ilqg" || solver == "boxddp") return {1e-12, 0.0};
  if (solver == "alddp") return {1e-12, 1e-5};
  if (solver == "ipopt-ms") return {1e-8, 1e-5};
  if (solver == "ipopt-dircol") return {1e-8, 5e-3};
  return {1e-8, 1e-5};
}

struct SolverStats {
  int ran = 0, success = 0, unsupported = 0;
  int infeasible_but_feasible = 0;  ///< said infeasible where another solver found a feasible success
  std::map<std::string, int> statuses;
  double worst_bound = 0, worst_constraint = 0;
  double seconds = 0;
};

bool AllFinite(const std::vector<Eigen::VectorXd>& v) {
  for (const auto& x : v)
    if (!x.allFinite()) return false;
  return true;
}

/// Largest g over every path constraint on traj (0 when none).
double MaxConstraint(const Problem& p, const Trajectory& traj) {
  double worst = 0;
  for (const auto& c : p.constraints) {
    Eigen::VectorXd g(std::max(c->n_stage(), c->n_terminal()));
    for (int k = 0; k < p.N; ++k) {
      auto gs = g.head(c->n_stage());
      c->Stage(p.View(k), traj.xs[k], traj.us[k], gs);
      if (gs.size()) worst = gs.allFinite() ? std::max(worst, gs.maxCoeff()) : INFINITY;
    }
    if (c->n_terminal() > 0) {
      auto gt = g.head(c->n_terminal());
      c->Terminal(p.View(p.N), traj.xs[p.N], gt);
      worst = gt.allFinite() ? std::max(worst, gt.maxCoeff()) : INFINITY;
    }
  }
  return worst;
}

// Blocks recurse: a separable problem's constraints live on its blocks.
double MaxConstraintAll(const Problem& p, const Trajectory& traj) {
  if (!p.separable()) return MaxConstraint(p, traj);
  double worst = 0;
  int xo = 0, uo = 0;
  for (const Problem& b : p.blocks) {
    Trajectory t;
    t.Resize(p.N, b.nx(), b.nu());
    for (int k = 0; k <= p.N; ++k) t.xs[k] = traj.xs[k].segment(xo, b.nx());
    for (int k = 0; k < p.N; ++k) t.us[k] = traj.us[k].segment(uo, b.nu());
    worst = std::max(worst, MaxConstraint(b, t));
    xo += b.nx();
    uo += b.nu();
  }
  return std::max(worst, MaxConstraint(p, traj));
}

TEST(RandomProblems, EverySolverReturnsAStatusAndEverySuccessIsFeasible) {
  const uint64_t seed = EnvU64("PNEUMA_RANDOM_PROBLEMS_SEED", 20240808);
  const int count = static_cast<int>(EnvU64("PNEUMA_RANDOM_PROBLEMS_COUNT", 300));
  const long only = std::getenv("PNEUMA_RANDOM_PROBLEMS_ONLY") ? std::atol(std::getenv("PNEUMA_RANDOM_PROBLEMS_ONLY")) : -1;
  std::printf("random problems: seed %llu (PNEUMA_RANDOM_PROBLEMS_SEED), %d problems (PNEUMA_RANDOM_PROBLEMS_COUNT)\n",
              static_cast<unsigned long long>(seed), count);
  // Templates weighted towards the cheap parametric chambers.
  const std::vector<std::string> templates = {"chamber-sine",      "chamber-steps", "chamber-random", "chamber-sine",
                                              "chamber-thinplate", "muscle-moving", "joint-1dof",     "hand-40"};
  std::map<std::string, SolverStats> stats;
  std::map<std::string, int> per_template;
  int redraws = 0, failures = 0;
  const auto t_start = std::chrono::steady_clock::now();
  for (int i = 0; i < count; ++i) {
    if (only >= 0 && i != only) continue;
    Rng r(seed * 1000003ULL + static_cast<uint64_t>(i));  // problem i alone reproduces it
    const std::string& tmpl = templates[static_cast<size_t>(r.I(0, static_cast<int>(templates.size()) - 1))];
    ProblemConfig drawn = DrawProblem(r, tmpl);
    for (int attempt = 0; !drawn.Explain().empty() && attempt < 50; ++attempt, ++redraws) drawn = DrawProblem(r, tmpl);
    ASSERT_EQ(drawn.Explain(), "") << "problem " << i << " (" << tmpl << "): no valid draw in 50 attempts";
    drawn.name = "random-" + std::to_string(i);
    // Through the problem-file path: the strict loader must read back what the writer wrote.
    const std::string yaml = ProblemConfigToYaml(drawn);
    if (const char* dump = std::getenv("PNEUMA_RANDOM_PROBLEMS_DUMP"))  // DIR: write each problem file there
      std::ofstream(std::string(dump) + "/random-" + std::to_string(i) + ".yaml") << yaml;
    const std::string where = "seed " + std::to_string(seed) + ", problem " + std::to_string(i) + " (" + tmpl +
                              "); problem file:\n" + yaml;
    ProblemConfig config;
    try {
      config = ParseProblemYaml(yaml, "random-" + std::to_string(i) + ".yaml");
    } catch (const std::exception& e) {
      ADD_FAILURE() << "the problem file does not load: " << e.what() << "\n" << where;
      continue;
    }
    Problem p;
    try {
      p = BuildProblem(config);
    } catch (const std::exception& e) {
      ADD_FAILURE() << "BuildProblem threw: " << e.what() << "\n" << where;
      continue;
    }
    ++per_template[tmpl];
    std::vector<std::string> said_infeasible;  // cross-check against solvers that found a feasible solution
    bool feasible_found = false;
    for (const auto& name : SolverNames()) {
      const bool ipopt = name.rfind("ipopt", 0) == 0;
      if (ipopt && i % kIpoptStride != 0 && only < 0) continue;
      SolverStats& st = stats[name];
      auto s = MakeSolver(name);
      s->Set("max_iterations", std::to_string(ipopt ? kIpoptIterations : kDdpIterations));
      if (!s->ExplainUnsupported(p).empty()) {
        ++st.unsupported;
        EXPECT_THROW(s->Setup(p), std::invalid_argument) << name << "; " << where;
        continue;
      }
      const auto t0 = std::chrono::steady_clock::now();
      const SolveResult* rp = nullptr;
      try {
        s->Setup(p);
        rp = &s->Solve(p);
      } catch (const std::exception& e) {
        ADD_FAILURE() << name << " threw instead of returning a status: " << e.what() << "\n" << where;
        ++failures;
        continue;
      }
      st.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const SolveResult& res = *rp;
      ++st.ran;
      ++st.statuses[StatusName(res.status)];
      if (res.status == SolveStatus::kInfeasible) said_infeasible.push_back(name);
      const std::string ctx = name + " -> " + StatusName(res.status) + " (" + res.message + "); " + where;
      ASSERT_EQ(static_cast<int>(res.traj.us.size()), p.N) << ctx;
      ASSERT_EQ(static_cast<int>(res.traj.xs.size()), p.N + 1) << ctx;
      if (!IsSuccess(res.status)) continue;
      ++st.success;
      bool ok = true;
      auto check = [&](bool cond, const std::string& what) {
        EXPECT_TRUE(cond) << what << ": " << ctx;
        ok = ok && cond;
      };
      check(std::isfinite(res.cost), "non-finite J in a success");
      check(AllFinite(res.traj.us), "NaN/inf command in a success");
      check(AllFinite(res.traj.xs), "NaN/inf state in a success");
      const Tolerances tol = TolerancesFor(name);
      double bound = 0;
      for (const auto& u : res.traj.us)
        for (int j = 0; j < p.nu(); ++j) bound = std::max({bound, p.u_min[j] - u[j], u[j] - p.u_max[j]});
      st.worst_bound = std::max(st.worst_bound, bound);
      check(bound <= tol.bounds, "commands outside the bounds by " + fmt::format("{:.3g} V", bound));
      // The states are the rollout of the commands through F, and J is their cost.
      Trajectory roll = res.traj;
      auto data = p.dynamics->CreateData();
      p.Rollout(roll, *data);
      double dx = 0;
      for (int k = 0; k <= p.N; ++k) dx = std::max(dx, (roll.xs[k] - res.traj.xs[k]).cwiseAbs().maxCoeff());
      check(dx <= 1e-9, fmt::format("states differ from the rollout of the commands by {:.3g}", dx));
      const double J = p.Evaluate(roll);
      check(std::abs(J - res.cost) <= 1e-9 * std::max(1.0, std::abs(J)), "J is not the cost of the rollout");
      const double g = MaxConstraintAll(p, roll);
      st.worst_constraint = std::max(st.worst_constraint, g);
      check(g <= tol.constraints, fmt::format("path constraints violated by {:.3g}", g));
      if (!ok) ++failures;
      feasible_found = feasible_found || ok;
    }
    if (feasible_found)
      for (const auto& n : said_infeasible) {
        ++stats[n].infeasible_but_feasible;
        if (stats[n].infeasible_but_feasible <= 3)
          std::printf("  note: %s reported infeasible on problem %d (%s), which another solver solved feasibly\n",
                      n.c_str(), i, tmpl.c_str());
      }
    if (failures > 20) {
      ADD_FAILURE() << "stopping after 20 failing solves";
      break;
    }
  }
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  std::string tmpl_text;
  for (const auto& [t, n] : per_template) tmpl_text += " " + t + " " + std::to_string(n);
  std::printf("random problems: %d drawn (%d invalid draws redrawn), per template:%s; %.1f s\n", count, redraws,
              tmpl_text.c_str(), total);
  std::printf("  max iterations: DDP %d, Ipopt %d (Ipopt on every %d-th problem)\n", kDdpIterations, kIpoptIterations,
              kIpoptStride);
  for (const auto& [name, st] : stats) {
    std::string hist;
    for (const auto& [k, n] : st.statuses) hist += " " + k + " " + std::to_string(n);
    std::printf("  %-13s ran %3d, success %3d, unsupported %3d, %.1f s; statuses:%s; worst success: bound excess "
                "%.2g V, constraint %.2g; infeasible where another solver succeeded: %d\n",
                name.c_str(), st.ran, st.success, st.unsupported, st.seconds, hist.c_str(), st.worst_bound,
                st.worst_constraint, st.infeasible_but_feasible);
    if (only < 0) {
      EXPECT_GT(st.ran, 0) << name << " never ran: the draw covers nothing it supports";
    }
  }
}

}  // namespace
}  // namespace pneuma
