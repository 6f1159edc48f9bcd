// Figure 6: the stiff thin-plate chamber step (dt = 5 ms) by CVODES (BDF,
// default tolerances) against RK4 with 1..64 substeps (those beyond RK4's
// stability limit listed as refused): time per step (with Jacobians, as DDP
// calls it) and the error against a tight reference (CVODES at rtol 1e-12),
// over fill, vent and near-zero commands.
#include <fmt/format.h>

#include <cmath>
#include <ostream>

#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/registry.h"
#include "pneuma/runners/bench/bench_suite.h"
#include "pneuma/runners/bench/bench_timing.h"

namespace pneuma::bench {
namespace {

struct Point {
  double p_MPa, u;
};

const std::vector<Point>& Points() {
  static const std::vector<Point> pts = {{0.15, 1.5}, {0.35, 0.3}, {0.35, 0.02}, {0.35, -0.02},
                                         {0.55, -0.3}, {0.55, -1.5}, {0.2, 0.0},  {0.6, 0.0}};
  return pts;
}

Problem WithIntegrator(const IntegratorSettings& s) {
  ProblemConfig c = ShippedProblemConfig("chamber-thinplate");
  c.integrator = s;
  return BuildProblem(c);
}

}  // namespace

nlohmann::json BenchStiffModel(const BenchOptions& o) {
  IntegratorSettings tight;
  tight.kind = Integrator::kCvodes;
  tight.rtol = 1e-12;
  tight.atol = 1e-6;
  const Problem ref = WithIntegrator(tight);
  auto ref_data = ref.dynamics->CreateData();
  std::vector<double> truth;
  Eigen::VectorXd x(2), u(1), xn(2);
  Eigen::MatrixXd fx(2, 2), fu(2, 1);
  for (const Point& pt : Points()) {
    x << pt.p_MPa, pt.u;
    u << pt.u;
    ref.dynamics->Step(ref.View(0), x, u, xn, *ref_data);
    truth.push_back(xn[0]);
  }
  std::vector<std::pair<std::string, IntegratorSettings>> variants;
  {
    IntegratorSettings cv;
    cv.kind = Integrator::kCvodes;
    variants.push_back({"cvodes (rtol 1e-8)", cv});
  }
  for (int sub : {1, 2, 4, 8, 16, 32, 64}) {
    IntegratorSettings rk;
    rk.kind = Integrator::kRk4;
    rk.substeps = sub;
    variants.push_back({fmt::format("rk4 x{}", sub), rk});
  }
  nlohmann::json rows = nlohmann::json::array(), refused = nlohmann::json::array();
  const int reps = o.quick ? 3 : 30;
  for (const auto& [label, settings] : variants) {
    ProblemConfig config = ShippedProblemConfig("chamber-thinplate");
    config.integrator = settings;
    // Substeps beyond RK4's stability limit are refused by the problem check: reported, not timed.
    if (auto why = config.Explain(); !why.empty()) {
      refused.push_back({{"integrator", label}, {"why", why}});
      continue;
    }
    const Problem p = WithIntegrator(settings);
    auto data = p.dynamics->CreateData();
    double worst = 0;
    bool finite = true;
    for (size_t i = 0; i < Points().size(); ++i) {
      x << Points()[i].p_MPa, Points()[i].u;
      u << Points()[i].u;
      p.dynamics->Step(p.View(0), x, u, xn, *data);
      finite = finite && std::isfinite(xn[0]);
      worst = std::max(worst, std::abs(xn[0] - truth[i]));
    }
    auto samples = Repeat(
        [&] {
          for (const Point& pt : Points()) {
            x << pt.p_MPa, pt.u;
            u << pt.u;
            p.dynamics->StepDiff(p.View(0), x, u, xn, fx, fu, *data);
          }
        },
        reps, 0);
    const double us = 1e6 * WallStats(samples).median_s / static_cast<double>(Points().size());
    rows.push_back({{"integrator", label}, {"us_per_step_with_jacobian", us}, {"max_error_kPa", finite ? 1e3 * worst : -1.0},
                    {"finite", finite}});
    if (o.progress)
      *o.progress << fmt::format("  thin-plate step {:<20} {:8.2f} us  error {:.2e} kPa\n", label, us, 1e3 * worst);
  }
  return {{"problem", "chamber-thinplate one step (dt = 5 ms), 8 states across fill/vent/near zero"},
          {"reference", "CVODES rtol 1e-12, atol 1e-6 Pa"},
          {"rows", rows},
          {"refused", refused}};
}

}  // namespace pneuma::bench
