// Winner rules on synthetic result lines: each rule's ranking, exclusions with
// their reasons, ties to the cheaper configuration, the Pareto listing, and
// the winner file's complete configuration read back by a deployment.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "pneuma/problems/problem_file.h"
#include "pneuma/runners/control/deploy_config.h"
#include "pneuma/runners/studies/winner.h"

namespace pneuma {
namespace {

nlohmann::json OpenLine(const std::string& solver, double cost, double violation, double seconds,
                        const std::string& detail = "converged") {
  return {{"problem", "p"},        {"solver", solver},   {"status", "converged"}, {"status_detail", detail},
          {"cost", cost},          {"max_constraint_violation", violation},       {"solve_time_s", seconds},
          {"iterations", 5},       {"mode", "open_loop"}};
}

nlohmann::json ClosedLine(int n, double rmse, double p99, int misses, bool in_bounds = true) {
  return {{"problem", "p"},
          {"solver", "boxddp"},
          {"status", "converged"},
          {"mode", "closed_loop"},
          {"plant", "simulated_rig"},
          {"grid", {{"horizon.N", n}}},
          {"metrics",
           {{"rmse_kPa", rmse}, {"compute_ms_p99", p99}, {"deadline_misses", misses}, {"commands_in_bounds", in_bounds}}}};
}

const Candidate* Winner(const std::vector<Candidate>& c) {
  for (const auto& x : c)
    if (x.winner) return &x;
  return nullptr;
}

TEST(WinnerRules, ParseNamesEveryRuleAndRefusesOthers) {
  EXPECT_EQ(RankRule::Parse("best-cost").kind, RankRule::Kind::kBestCost);
  EXPECT_EQ(RankRule::Parse("realtime:2.5").budget_ms, 2.5);
  EXPECT_EQ(RankRule::Parse("tracking").kind, RankRule::Kind::kTracking);
  const RankRule w = RankRule::Parse("tracking-within:1.5");
  EXPECT_EQ(w.kind, RankRule::Kind::kTrackingWithin);
  EXPECT_TRUE(w.closed_loop());
  for (const char* bad : {"fastest", "realtime:", "realtime:-1", "tracking-within:x", "tracking:3"})
    EXPECT_THROW(RankRule::Parse(bad), std::invalid_argument) << bad;
}

TEST(WinnerRules, BestCostRanksOnlyFeasibleSolvesAndSaysWhy) {
  // alddp reaches a lower J by violating the constraint by 5.4e-6: not ranked.
  auto c = GroupCandidates({OpenLine("alddp", 9.0, 5.4e-6, 0.001, "acceptable"), OpenLine("ipopt-ms", 10.0, 1e-9, 0.01),
                            OpenLine("boxddp", 8.0, 0.0, 0.001, "max_iterations")});
  c[2].status = "max_iterations";
  ChooseWinners(c, RankRule::Parse("best-cost"), kDefaultFeasibilityTolerance);
  ASSERT_NE(Winner(c), nullptr);
  EXPECT_EQ(Winner(c)->solver, "ipopt-ms");
  EXPECT_NE(c[0].excluded.find("violation 5.4e-06 > feasibility_tolerance 1e-06"), std::string::npos) << c[0].excluded;
  EXPECT_NE(c[2].excluded.find("max_iterations"), std::string::npos) << c[2].excluded;
  // A looser study tolerance lets it in.
  ChooseWinners(c, RankRule::Parse("best-cost"), 1e-5);
  EXPECT_EQ(Winner(c)->solver, "alddp");
}

TEST(WinnerRules, TiesGoToTheCheaperConfiguration) {
  auto c = GroupCandidates({OpenLine("slow", 10.0, 0, 0.010), OpenLine("fast", 10.0 * (1 + 0.5 * kCostTieFraction), 0, 0.001)});
  ChooseWinners(c, RankRule::Parse("best-cost"), kDefaultFeasibilityTolerance);
  EXPECT_EQ(Winner(c)->solver, "fast");
  // Outside the tolerance the lower J wins however slow it is.
  c = GroupCandidates({OpenLine("slow", 10.0, 0, 0.010), OpenLine("fast", 10.0 * (1 + 3 * kCostTieFraction), 0, 0.001)});
  ChooseWinners(c, RankRule::Parse("best-cost"), kDefaultFeasibilityTolerance);
  EXPECT_EQ(Winner(c)->solver, "slow");
  // Closed loop: RMSE within 0.1 % is a tie, the lower compute p99 wins.
  c = GroupCandidates({ClosedLine(50, 10.0, 2.0, 0), ClosedLine(25, 10.0 * (1 + 0.5 * kTrackingTieFraction), 1.0, 0)});
  ChooseWinners(c, RankRule::Parse("tracking"), kDefaultFeasibilityTolerance);
  EXPECT_EQ(Winner(c)->grid["horizon.N"], 25);
}

TEST(WinnerRules, RealtimeExcludesSlowSolves) {
  auto c = GroupCandidates({OpenLine("slow", 9.0, 0, 0.010), OpenLine("fast", 10.0, 0, 0.001)});
  ChooseWinners(c, RankRule::Parse("realtime:5"), kDefaultFeasibilityTolerance);
  EXPECT_EQ(Winner(c)->solver, "fast");
  EXPECT_NE(c[0].excluded.find("median solve 10 ms > budget 5 ms"), std::string::npos) << c[0].excluded;
}

TEST(WinnerRules, TrackingExcludesDeadlineMissesAndCommandsOutOfBounds) {
  auto c = GroupCandidates({ClosedLine(100, 5.0, 6.0, 3), ClosedLine(75, 6.0, 3.0, 0, false), ClosedLine(50, 8.0, 2.0, 0),
                            OpenLine("boxddp", 1.0, 0, 0.001)});
  ChooseWinners(c, RankRule::Parse("tracking"), kDefaultFeasibilityTolerance);
  ASSERT_NE(Winner(c), nullptr);
  EXPECT_EQ(Winner(c)->grid["horizon.N"], 50);
  EXPECT_EQ(c[0].excluded, "3 deadline misses");
  EXPECT_EQ(c[1].excluded, "a command outside [u_min, u_max]");
  EXPECT_NE(c[3].excluded.find("open-loop"), std::string::npos);
  // An open-loop rule does not rank closed-loop runs.
  ChooseWinners(c, RankRule::Parse("best-cost"), kDefaultFeasibilityTolerance);
  EXPECT_EQ(Winner(c)->mode, "open_loop");
}

TEST(WinnerRules, TrackingWithinRanksByRmseUnderTheComputeBudget) {
  auto c = GroupCandidates({ClosedLine(100, 5.0, 6.0, 3), ClosedLine(50, 8.0, 2.0, 0), ClosedLine(25, 12.0, 1.0, 0)});
  ChooseWinners(c, RankRule::Parse("tracking-within:10"), kDefaultFeasibilityTolerance);
  EXPECT_EQ(Winner(c)->grid["horizon.N"], 100) << "deadline misses do not matter to tracking-within";
  ChooseWinners(c, RankRule::Parse("tracking-within:1.5"), kDefaultFeasibilityTolerance);
  EXPECT_EQ(Winner(c)->grid["horizon.N"], 25);
  EXPECT_EQ(c[1].excluded, "compute p99 2 ms > budget 1.5 ms");
}

TEST(WinnerRules, ParetoListsTheNonDominatedConfigurations) {
  // N=60 is dominated by N=50 (worse RMSE, slower).
  auto c = GroupCandidates({ClosedLine(100, 5.0, 6.0, 0), ClosedLine(60, 9.0, 2.5, 0), ClosedLine(50, 8.0, 2.0, 0),
                            ClosedLine(25, 12.0, 1.0, 0)});
  ChooseWinners(c, RankRule::Parse("tracking"), kDefaultFeasibilityTolerance);
  const auto front = ParetoSet(c, "p");
  ASSERT_EQ(front.size(), 3u);
  EXPECT_EQ(front[0]->grid["horizon.N"], 100);
  EXPECT_EQ(front[1]->grid["horizon.N"], 50);
  EXPECT_EQ(front[2]->grid["horizon.N"], 25);
  const nlohmann::json file = WinnerFileJson(c, RankRule::Parse("tracking"), kDefaultFeasibilityTolerance,
                                             {{"name", "s"}, {"hash", "h"}});
  EXPECT_EQ(file["pareto"]["p"].size(), 3u);
  EXPECT_EQ(file["winners"]["p"]["study_hash"], "h");
  EXPECT_EQ(file["winners"]["p"]["solver"], "boxddp") << "older winner: readers keep solver/settings";
  EXPECT_TRUE(file["winners"]["p"]["settings"].is_object());
  EXPECT_EQ(file["excluded"]["p"].size(), 0u);
}

TEST(WinnerRules, RepeatsAggregateAndDuplicateKeysCountOnce) {
  nlohmann::json a = ClosedLine(50, 8.0, 2.0, 0), b = ClosedLine(50, 10.0, 4.0, 0), dup = b;
  a["key"] = "k1";
  b["key"] = "k2";
  dup["key"] = "k2";
  const auto c = GroupCandidates({a, b, dup});
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].repeats, 2);
  EXPECT_DOUBLE_EQ(c[0].rmse, 9.0);
  EXPECT_DOUBLE_EQ(c[0].compute_p99_ms, 3.0);
}

TEST(WinnerRules, WinnerPathIsNamedAfterTheStudy) {
  EXPECT_EQ(WinnerPathFor("out/a.jsonl"), "out/a.winner.json");
  EXPECT_EQ(WinnerPathFor("b.jsonl"), "b.winner.json");
}

TEST(Records, ProblemConfigRoundTripsThroughJson) {
  for (const char* name : {"chamber-sine", "joint-1dof", "hand-40", "chamber-thinplate"}) {
    const ProblemConfig c = ResolveProblem(name);
    const nlohmann::json j = ProblemConfigJson(c);
    ASSERT_TRUE(j.is_object()) << name;
    EXPECT_TRUE(j["horizon"]["N"].is_number()) << name << ": typed values";
    EXPECT_EQ(ProblemConfigToYaml(ProblemConfigFromJson(j, name)), ProblemConfigToYaml(c)) << name;
  }
  const nlohmann::json s = TypedSettings({{"max_iterations", "50"}, {"tolerance", "1e-06"}, {"separable", "blocks"}});
  EXPECT_EQ(s["max_iterations"], 50);
  EXPECT_EQ(s["tolerance"], 1e-6);
  EXPECT_EQ(s["separable"], "blocks");
}

// A closed-loop winner deployed: the problem it resolves to equals the sweep
// entry's own resolved problem, with or without --problem; each refusal.
class Deploy : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("pneuma_deploy_" + std::to_string(getpid()));
    std::filesystem::create_directories(dir_);
    base_ = ResolveProblem("chamber-sine");
    entry_ = ApplyProblemOverrides(base_, {{"horizon.N", "40"}, {"cost.alpha_u", "0.001"}}, "sweep point");
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(const nlohmann::json& winner, const std::string& name = "w.winner.json") {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << nlohmann::json{{"rule", "tracking"}, {"study", {{"hash", "h"}}},
                                          {"winners", {{"chamber-sine", winner}}}}
                               .dump();
    return path;
  }
  nlohmann::json Winner() const {
    return {{"solver", "boxddp"},
            {"settings", {{"max_iterations", 7}, {"tolerance", 1e-9}, {"separable", "blocks"}}},
            {"mode", "closed_loop"},
            {"plant", "simulated_rig"},
            {"grid", {{"horizon.N", 40}, {"cost.alpha_u", 0.001}, {"solver.max_iterations", 7}}},
            {"problem_config", ProblemConfigJson(entry_)}};
  }
  std::filesystem::path dir_;
  ProblemConfig base_, entry_;
};

TEST_F(Deploy, ResolvedProblemEqualsTheSweepEntrys) {
  const std::string path = Write(Winner());
  const DeployConfig own = ResolveWinnerFile(path, std::nullopt, 0.005);
  EXPECT_EQ(ProblemConfigToYaml(own.problem), ProblemConfigToYaml(entry_));
  EXPECT_EQ(own.problem.N, 40);
  const DeployConfig given = ResolveWinnerFile(path, base_, 0.005);
  EXPECT_EQ(ProblemConfigToYaml(given.problem), ProblemConfigToYaml(entry_));
  EXPECT_EQ(own.solver, "boxddp");
  EXPECT_EQ(own.iterations, 7) << "the closed-loop sweep planned with max_iterations 7 per update";
  for (const auto& [k, v] : own.settings) EXPECT_TRUE(k != "max_iterations" && k != "tolerance") << k;
}

TEST_F(Deploy, RefusesWhatCannotApply) {
  const std::string path = Write(Winner());
  auto message = [&](const std::string& p, const std::optional<ProblemConfig>& given, double tick) {
    try {
      ResolveWinnerFile(p, given, tick);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no refusal)");
  };
  EXPECT_NE(message(path, ResolveProblem("chamber-steps"), 0.005).find("no winner for problem 'chamber-steps'"),
            std::string::npos);
  EXPECT_NE(message(path, std::nullopt, 0.01).find("dt 0.005 s but this run ticks every 0.01 s"), std::string::npos);
  nlohmann::json model = Winner();
  model["plant"] = "planning_model";
  EXPECT_NE(message(Write(model, "m.json"), std::nullopt, 0.005).find("planning model only"), std::string::npos);
  nlohmann::json old = Winner();
  old.erase("problem_config");
  EXPECT_NE(message(Write(old, "o.json"), std::nullopt, 0.005).find("no problem_config"), std::string::npos);
  EXPECT_EQ(ResolveWinnerFile(Write(old, "o.json"), base_, 0.005).problem.N, 40) << "an older file with --problem";
  EXPECT_NE(message((dir_ / "missing.json").string(), std::nullopt, 0.005).find("cannot read"), std::string::npos);
}

}  // namespace
}  // namespace pneuma
