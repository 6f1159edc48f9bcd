#include "pneuma/runners/studies/winner.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>
#include <stdexcept>


namespace pneuma {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double Number(const nlohmann::json& j, const char* key) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : kNaN;
}

double Median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// What the rule ranks, or why it does not rank this candidate.
std::string WhyNotRanked(const Candidate& c, const RankRule& rule, double feasibility_tolerance) {
  if (rule.closed_loop()) {
    if (c.mode != "closed_loop") return fmt::format("an open-loop solve (rule {} ranks closed-loop runs)", rule.text);
    if (c.status != "converged") return fmt::format("status {}", c.status);
    if (!std::isfinite(c.rmse)) return "no tracking error recorded";
    if (!c.commands_in_bounds) return "a command outside [u_min, u_max]";
    if (rule.kind == RankRule::Kind::kTracking && c.deadline_misses > 0)
      return fmt::format("{} deadline misses", c.deadline_misses);
    if (rule.kind == RankRule::Kind::kTrackingWithin && !(c.compute_p99_ms <= rule.budget_ms))
      return fmt::format("compute p99 {:.3g} ms > budget {:g} ms", c.compute_p99_ms, rule.budget_ms);
    return {};
  }
  if (c.mode != "open_loop") return fmt::format("a closed-loop run (rule {} ranks open-loop solves)", rule.text);
  if (c.status != "converged") return fmt::format("status {} ({})", c.status, c.status_detail);
  if (!std::isfinite(c.cost)) return "no finite cost";
  if (!std::isfinite(c.max_violation)) return "constraint violation not reported";
  if (c.max_violation > feasibility_tolerance)
    return fmt::format("constraint violation {:.3g} > feasibility_tolerance {:g}", c.max_violation,
                       feasibility_tolerance);
  if (rule.kind == RankRule::Kind::kRealtime && !(c.median_ms <= rule.budget_ms))
    return fmt::format("median solve {:.3g} ms > budget {:g} ms", c.median_ms, rule.budget_ms);
  return {};
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json Brief(const Candidate& c) {
  nlohmann::json j = {{"solver", c.solver}, {"mode", c.mode}, {"grid", c.grid}, {"settings", c.settings}};
  if (c.mode == "closed_loop") {
    j[c.rmse_key.empty() ? "rmse" : c.rmse_key] = Num(c.rmse);
    j["compute_ms_p99"] = Num(c.compute_p99_ms);
    j["deadline_misses"] = c.deadline_misses;
  } else {
    j["cost"] = Num(c.cost);
    j["median_ms"] = Num(c.median_ms);
    j["max_violation"] = Num(c.max_violation);
  }
  return j;
}

}  // namespace


std::string Candidate::Label() const {
  std::string s = solver;
  for (const auto& [k, v] : grid.items()) s += fmt::format(" {}={}", k, v.is_string() ? v.get<std::string>() : v.dump());
  if (mode == "closed_loop") s += " (closed loop)";
  return s;
}

std::vector<Candidate> GroupCandidates(const std::vector<nlohmann::json>& lines) {
  std::vector<Candidate> out;
  std::map<std::string, std::vector<const nlohmann::json*>> groups;
  std::vector<std::string> order;
  std::set<std::string> keys;
  for (const auto& l : lines) {
    if (l.contains("key") && l["key"].is_string() && !keys.insert(l["key"].get<std::string>()).second) continue;
    const nlohmann::json grid = l.value("grid", nlohmann::json::object());
    const std::string id = l.value("problem", std::string("?")) + "|" + l.value("solver", std::string("?")) + "|" +
                           l.value("mode", std::string("open_loop")) + "|" + grid.dump() + "|" +
                           l.value("settings", nlohmann::json::object()).dump();
    if (!groups.count(id)) order.push_back(id);
    groups[id].push_back(&l);
  }
  for (const auto& id : order) {
    const auto& g = groups[id];
    const nlohmann::json& first = *g.front();
    Candidate c;
    c.problem = first.value("problem", std::string("?"));
    c.solver = first.value("solver", std::string("?"));
    c.mode = first.value("mode", std::string("open_loop"));
    c.status = first.value("status", std::string("error"));
    c.status_detail = first.value("status_detail", c.status);
    c.description = first.value("description", std::string());
    c.plant = first.value("plant", std::string());
    c.grid = first.value("grid", nlohmann::json::object());
    c.settings = first.value("settings", nlohmann::json::object());
    c.problem_config = first.value("problem_config", nlohmann::json());
    c.closed_loop = first.value("closed_loop", nlohmann::json());
    c.metrics = first.value("metrics", nlohmann::json::object());
    c.cost = Number(first, "cost");
    c.max_violation = Number(first, "max_constraint_violation");
    c.iterations = first.value("iterations", 0);
    c.repeats = static_cast<int>(g.size());
    std::vector<double> ms, rmse, p99;
    for (const auto* l : g) {
      ms.push_back(1e3 * l->value("solve_time_s", kNaN));
      const nlohmann::json m = l->value("metrics", nlohmann::json::object());
      if (m.is_object()) {
        const char* key = m.contains("angle_rmse_rad") ? "angle_rmse_rad" : "rmse_kPa";
        if (m.contains(key)) c.rmse_key = key;
        rmse.push_back(Number(m, key));
        p99.push_back(Number(m, "compute_ms_p99"));
        c.deadline_misses = std::max(c.deadline_misses, m.value("deadline_misses", 0));
        if (m.contains("commands_in_bounds") && !m.value("commands_in_bounds", true)) c.commands_in_bounds = false;
      }
      // A repeat that did not finish makes the configuration's status its own.
      if (l->value("status", std::string("error")) != "converged") c.status = l->value("status", std::string("error"));
    }
    c.median_ms = Median(ms);
    c.rmse = Median(rmse);
    c.compute_p99_ms = Median(p99);
    out.push_back(std::move(c));
  }
  return out;
}

void ChooseWinners(std::vector<Candidate>& cands, const RankRule& rule, double feasibility_tolerance) {
  const bool closed = rule.closed_loop();
  const double tie = closed ? kTrackingTieFraction : kCostTieFraction;
  auto score = [&](const Candidate& c) { return closed ? c.rmse : c.cost; };
  auto expense = [&](const Candidate& c) { return closed ? c.compute_p99_ms : c.median_ms; };
  std::map<std::string, double> best;
  for (auto& c : cands) {
    c.winner = false;
    c.excluded = WhyNotRanked(c, rule, feasibility_tolerance);
    if (!c.excluded.empty()) continue;
    auto it = best.find(c.problem);
    if (it == best.end() || score(c) < it->second) best[c.problem] = score(c);
  }
  // Among the ties of the best score, the cheaper configuration; then the first listed.
  std::map<std::string, Candidate*> winner;
  for (auto& c : cands) {
    if (!c.excluded.empty()) continue;
    const double b = best[c.problem];
    if (score(c) > b + tie * std::abs(b)) continue;
    auto it = winner.find(c.problem);
    if (it == winner.end() || expense(c) < expense(*it->second)) winner[c.problem] = &c;
  }
  for (auto& [p, c] : winner) c->winner = true;
}

std::vector<const Candidate*> ParetoSet(const std::vector<Candidate>& cands, const std::string& problem) {
  std::vector<const Candidate*> pool;
  for (const auto& c : cands)
    if (c.problem == problem && c.mode == "closed_loop" && c.status == "converged" && std::isfinite(c.rmse) &&
        std::isfinite(c.compute_p99_ms))
      pool.push_back(&c);
  std::vector<const Candidate*> front;
  for (const auto* a : pool) {
    const bool dominated = std::any_of(pool.begin(), pool.end(), [&](const Candidate* b) {
      return b->rmse <= a->rmse && b->compute_p99_ms <= a->compute_p99_ms &&
             (b->rmse < a->rmse || b->compute_p99_ms < a->compute_p99_ms);
    });
    if (!dominated) front.push_back(a);
  }
  std::sort(front.begin(), front.end(), [](const Candidate* a, const Candidate* b) { return a->rmse < b->rmse; });
  return front;
}

nlohmann::json WinnerFileJson(const std::vector<Candidate>& cands, const RankRule& rule, double feasibility_tolerance,
                              const nlohmann::json& study) {
  nlohmann::json winners = nlohmann::json::object(), excluded = nlohmann::json::object(),
                 pareto = nlohmann::json::object();
  std::vector<std::string> problems;
  for (const auto& c : cands)
    if (std::find(problems.begin(), problems.end(), c.problem) == problems.end()) problems.push_back(c.problem);
  for (const auto& p : problems) {
    excluded[p] = nlohmann::json::array();
    for (const auto& c : cands) {
      if (c.problem != p) continue;
      if (!c.excluded.empty()) {
        nlohmann::json e = Brief(c);
        e["reason"] = c.excluded;
        excluded[p].push_back(e);
      }
      if (!c.winner) continue;
      nlohmann::json w = Brief(c);
      w["problem_config"] = c.problem_config;
      w["description"] = c.description;
      w["status_detail"] = c.status_detail;
      w["repeats"] = c.repeats;
      w["study_hash"] = study.value("hash", "");
      if (c.mode == "closed_loop") {
        w["metrics"] = c.metrics;
        w["plant"] = c.plant;
        w["closed_loop"] = c.closed_loop;
      } else {
        w["metrics"] = {{"cost", Num(c.cost)},
                        {"max_violation", Num(c.max_violation)},
                        {"median_ms", Num(c.median_ms)},
                        {"iterations", c.iterations}};
      }
      winners[p] = w;
    }
    if (rule.closed_loop()) {
      pareto[p] = nlohmann::json::array();
      for (const auto* c : ParetoSet(cands, p)) pareto[p].push_back(Brief(*c));
    }
  }
  nlohmann::json j = {{"rule", rule.text},
                      {"feasibility_tolerance", feasibility_tolerance},
                      {"tie_fraction", rule.closed_loop() ? kTrackingTieFraction : kCostTieFraction},
                      {"study", study},
                      {"winners", winners},
                      {"excluded", excluded}};
  if (rule.closed_loop()) j["pareto"] = pareto;
  return j;
}

std::string WinnerPathFor(const std::string& out) {
  const std::filesystem::path p(out);
  return (p.parent_path() / (p.stem().string() + ".winner.json")).string();
}

void CompleteRecord(nlohmann::json& line, const ProblemConfig& config) {
  line["problem_config"] = ProblemConfigJson(config);
  line["description"] = config.description;
  if (line.contains("settings") && line["settings"].is_object()) {
    std::map<std::string, std::string> text;
    for (const auto& [k, v] : line["settings"].items()) text[k] = v.is_string() ? v.get<std::string>() : v.dump();
    line["settings"] = TypedSettings(text);
  }
}

}  // namespace pneuma
