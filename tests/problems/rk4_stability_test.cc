// Explicit RK4 on the stiff thin-plate chamber: a substep beyond RK4's
// stability limit is refused when the problem is validated, naming the keys
// and the limit (it used to "converge" at dt = 100 s to -204 MPa).
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>

#include "pneuma/models/chamber.h"
#include "pneuma/models/rk4.h"
#include "pneuma/problems/build_problem.h"
#include "pneuma/problems/problem_file.h"
#include "pneuma/problems/registry.h"

namespace pneuma {
namespace {

std::string FileError(const std::string& text) {
  try {
    ParseProblemYaml(text, "p.yaml");
  } catch (const ProblemFileError& e) {
    return e.what();
  }
  return "";
}

TEST(Rk4Stability, TheDt100sThinPlateRepoIsRefusedNamingKeysAndLimit) {
  // With a fixed count; the shipped default (auto) resolves dt 100 s to 42120 stable substeps.
  const std::string e = FileError("problem: chamber-thinplate\nhorizon: {dt: 100}\nmodel: {substeps: 10}\n");
  EXPECT_NE(e.find("p.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("horizon.dt / model.substeps: the RK4 substep 10 s (horizon.dt 100 s / model.substeps 10) exceeds "
                   "the stability limit"),
            std::string::npos)
      << e;
  EXPECT_NE(e.find("model.integrator: cvodes"), std::string::npos) << e;
  ProblemConfig c = ShippedProblemConfig("chamber-thinplate");
  c.dt = 100;
  EXPECT_EQ(c.Explain(), "");
  EXPECT_EQ(c.ThinPlateSubsteps(), 42120);
  c.integrator.substeps = 10;
  EXPECT_THROW(BuildProblem(c), std::invalid_argument);
}

TEST(Rk4Stability, TheLimitIsRk4sRealAxisBoundOverTheStiffestRate) {
  const ProblemConfig c = ShippedProblemConfig("chamber-thinplate");
  const double v = c.volume.volume_cm3 * 1e-6;
  const double h_max = ThinPlateRk4StableSubstep(c.thinplate, v);
  const ChamberGas g = ChamberGas::FromGas(c.thinplate.gas, c.thinplate.delta);
  const double lambda =
      ChamberStiffestRate(g, c.thinplate.valve.a_max + c.thinplate.valve.a_leak + c.thinplate.a_seal, v);
  EXPECT_DOUBLE_EQ(h_max * lambda, kRk4RealStabilityLimit);
  // The shipped problem's substep sits inside it; the limit is the boundary of acceptance.
  EXPECT_LE(c.dt / c.ThinPlateSubsteps(), h_max);
  EXPECT_EQ(c.Explain(), "");
  ProblemConfig at = c;
  at.integrator.substeps = 1;
  at.dt = 0.999 * h_max;
  EXPECT_EQ(at.Explain(), "");
  at.dt = 1.001 * h_max;
  EXPECT_NE(at.Explain().find("model.substeps >= 2"), std::string::npos) << at.Explain();
  // CVODES is implicit: no limit.
  ProblemConfig cv = c;
  cv.dt = 100;
  cv.integrator.kind = Integrator::kCvodes;
  EXPECT_EQ(cv.Explain(), "");
}

// model.substeps: auto is the fewest substeps inside the limit: one fewer
// would be refused. The shipped thin-plate problems use it.
TEST(Rk4Stability, AutoSubstepsAreTheFewestInsideTheLimit) {
  for (const char* name : {"chamber-thinplate", "muscle-moving"}) {
    const ProblemConfig c = ShippedProblemConfig(name);
    ASSERT_EQ(c.integrator.substeps, kSubstepsAuto) << name;
    const int n = c.ThinPlateSubsteps();
    ProblemConfig fixed = c;
    fixed.integrator.substeps = n;
    EXPECT_EQ(fixed.ExplainRk4Stability(), "") << name << " " << n;
    fixed.integrator.substeps = n - 1;
    if (n > 1) { EXPECT_NE(fixed.ExplainRk4Stability(), "") << name << " " << n - 1; }
  }
  ProblemConfig c = ShippedProblemConfig("chamber-thinplate");
  EXPECT_EQ(c.ThinPlateSubsteps(), 3);  // 5 ms over a 2.37 ms limit (5 cm^3)
  c.dt = 1e-3;
  EXPECT_EQ(c.ThinPlateSubsteps(), 1);
  c.dt = 1e4;  // more than the most substeps a problem may take
  EXPECT_NE(c.Explain().find("model.substeps: auto needs"), std::string::npos) << c.Explain();
}

// On hand-40 each block resolves auto from its own volume: the smaller
// chambers are the stiffer ones and take more substeps.
TEST(Rk4Stability, AHandOfThinPlateBlocksResolvesAutoPerBlock) {
  ProblemConfig h = ShippedProblemConfig("hand-40");
  h.model = ModelKind::kThinPlate;
  h.integrator.substeps = kSubstepsAuto;
  EXPECT_NO_THROW(BuildProblem(h));
  ProblemConfig small = h, large = h;
  small.hand = large.hand = false;
  small.volume.volume_cm3 = 3.0;
  large.volume.volume_cm3 = 5.55;
  EXPECT_GT(small.ThinPlateSubsteps(), large.ThinPlateSubsteps());
}

TEST(Rk4Stability, TheSmallestVolumeOfAMovingChamberSetsTheLimit) {
  ProblemConfig m = ShippedProblemConfig("muscle-moving");
  ASSERT_TRUE(m.volume.moving);
  EXPECT_EQ(m.Explain(), "");
  const double v_min = (m.volume.base_cm3 + m.volume.area_m2 * (m.volume.l_mid_mm - m.volume.l_amp_mm) * 1e3) * 1e-6;
  m.integrator.substeps = 1;
  m.dt = 1.01 * ThinPlateRk4StableSubstep(m.thinplate, v_min);
  EXPECT_NE(m.Explain().find("stability limit"), std::string::npos);
}

TEST(Rk4Stability, AHandOfThinPlateBlocksChecksEachBlock) {
  ProblemConfig h = ShippedProblemConfig("hand-40");
  h.model = ModelKind::kThinPlate;
  h.integrator.kind = Integrator::kRk4;
  h.integrator.substeps = 1;
  h.dt = 0.05;
  ASSERT_EQ(h.Explain(), "");  // the blocks' volumes are set when the hand is built
  try {
    BuildProblem(h);
    ADD_FAILURE() << "built";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("/a00: horizon.dt / model.substeps"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace pneuma
