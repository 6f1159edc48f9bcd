#include "pneuma/runners/control/deploy_config.h"

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <stdexcept>

#include "pneuma/problems/problem_file.h"

namespace pneuma {
namespace {

// "5" -> 5, "true" -> true, "1e-06" -> 1e-06; anything else stays text.
nlohmann::json TypedScalar(const std::string& text) {
  nlohmann::json parsed = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (!parsed.is_discarded() && (parsed.is_number() || parsed.is_boolean())) return parsed;
  return text;
}

nlohmann::json YamlToJson(const YAML::Node& n) {
  if (n.IsMap()) {
    nlohmann::json o = nlohmann::json::object();
    for (const auto& kv : n) o[kv.first.Scalar()] = YamlToJson(kv.second);
    return o;
  }
  if (n.IsSequence()) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& item : n) a.push_back(YamlToJson(item));
    return a;
  }
  if (n.IsNull()) return nullptr;
  return TypedScalar(n.Scalar());
}

[[noreturn]] void Refuse(const std::string& path, const std::string& why) {
  throw std::invalid_argument(fmt::format("{}: cannot deploy this winner: {}", path, why));
}

std::string Names(const nlohmann::json& winners) {
  std::string have;
  for (const auto& [k, v] : winners.items()) have += (have.empty() ? "" : ", ") + k;
  return have.empty() ? "none" : have;
}

}  // namespace

nlohmann::json ProblemConfigJson(const ProblemConfig& config) {
  return YamlToJson(YAML::Load(ProblemConfigToYaml(config)));
}

ProblemConfig ProblemConfigFromJson(const nlohmann::json& j, const std::string& origin) {
  return ParseProblemYaml(j.dump(), origin);  // JSON is YAML
}

nlohmann::json TypedSettings(const std::map<std::string, std::string>& settings) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& [k, v] : settings) j[k] = TypedScalar(v);
  return j;
}

ProblemConfig ApplyProblemOverrides(const ProblemConfig& base,
                                    const std::vector<std::pair<std::string, std::string>>& keys,
                                    const std::string& origin) {
  if (keys.empty()) return base;
  YAML::Node root = YAML::Load(ProblemConfigToYaml(base));
  for (const auto& [key, value] : keys) {
    std::vector<std::string> parts;
    size_t start = 0;
    for (size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1)
      parts.push_back(key.substr(start, dot - start));
    parts.push_back(key.substr(start));
    std::vector<YAML::Node> chain = {root};
    for (size_t i = 0; i + 1 < parts.size(); ++i) chain.push_back(chain.back()[parts[i]]);
    chain.back()[parts.back()] = YAML::Load(value);
  }
  YAML::Emitter out;
  out << root;
  return ParseProblemYaml(out.c_str(), origin);
}

void PlannerSettingsFromSolver(const SolverSettings& solver, MpcSettings& ms) {
  ms.iterations = solver.max_iterations < 200 ? solver.max_iterations : MpcSettings{}.iterations;
  // A tolerance the study sets is the planner's; the solvers' offline default is replaced by the MPC's.
  ms.tolerance = solver.tolerance != SolverSettings{}.tolerance ? solver.tolerance : MpcSettings{}.tolerance;
}

DeployConfig ResolveWinnerFile(const std::string& path, const std::optional<ProblemConfig>& given, double tick_s) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(fmt::format("{}: cannot read the winner file", path));
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!j.is_object() || !j.contains("winners") || !j["winners"].is_object())
    throw std::invalid_argument(fmt::format("{}: expected {{rule, winners: {{problem: {{solver, settings}}}}}}", path));
  const nlohmann::json& winners = j["winners"];
  std::string name;
  if (given) {
    name = given->name;
    if (!winners.contains(name))
      Refuse(path, fmt::format("no winner for problem '{}' (winners for: {})", name, Names(winners)));
  } else {
    if (winners.size() != 1)
      Refuse(path, fmt::format("it holds winners for {} problems ({}); name one with --problem", winners.size(),
                               Names(winners)));
    name = winners.begin().key();
  }
  const nlohmann::json& w = winners[name];
  if (!w.is_object() || !w.contains("solver") || !w["solver"].is_string())
    Refuse(path, fmt::format("winners.{}: expected an object with solver and settings", name));
  const std::string mode = w.value("mode", "open_loop");
  if (mode == "closed_loop" && w.value("plant", "") == "planning_model")
    Refuse(path, fmt::format("winners.{} won a closed loop run on the planning model only (closed_loop.plant: "
                             "model), which says nothing of how it tracks a real plant; rerun the sweep with plant: rig",
                             name));
  DeployConfig d;
  d.solver = w["solver"].get<std::string>();
  if (given) {
    // The grid point's keys on the problem given (solver.KEY axes are in the settings).
    std::vector<std::pair<std::string, std::string>> keys;
    const nlohmann::json grid = w.value("grid", nlohmann::json::object());
    for (const auto& [k, v] : grid.items())
      if (k.rfind("solver.", 0) != 0) keys.emplace_back(k, v.dump());
    d.problem = ApplyProblemOverrides(*given, keys, fmt::format("{} (winners.{}.grid)", path, name));
  } else {
    if (!w.contains("problem_config") || !w["problem_config"].is_object())
      Refuse(path, fmt::format("winners.{} has no problem_config (a winner file of an older pneuma); pass --problem "
                               "to deploy its solver and settings on that problem",
                               name));
    d.problem = ProblemConfigFromJson(w["problem_config"], fmt::format("{} (winners.{}.problem_config)", path, name));
  }
  if (std::abs(d.problem.dt - tick_s) > 1e-9 * tick_s)
    Refuse(path, fmt::format("winners.{} plans with dt {:g} s but this run ticks every {:g} s (--rate {:g}); pass "
                             "--rate {:g}",
                             name, d.problem.dt, tick_s, 1.0 / tick_s, 1.0 / d.problem.dt));
  SolverSettings solver_settings;
  const nlohmann::json settings = w.value("settings", nlohmann::json::object());
  for (const auto& [k, v] : settings.items()) {
    const std::string text = v.is_string() ? v.get<std::string>() : v.dump();
    if (k == "max_iterations") solver_settings.max_iterations = v.is_number() ? v.get<int>() : std::stoi(text);
    else if (k == "tolerance") solver_settings.tolerance = v.is_number() ? v.get<double>() : std::stod(text);
    else d.settings.emplace_back(k, text);
  }
  MpcSettings ms;
  if (mode == "closed_loop") PlannerSettingsFromSolver(solver_settings, ms);
  d.iterations = ms.iterations;
  d.tolerance = ms.tolerance;
  d.source = {{"winner_file", path},       {"problem", name},
              {"rule", j.value("rule", "")}, {"study", j.value("study", nlohmann::json::object())},
              {"mode", mode},              {"grid", w.value("grid", nlohmann::json::object())},
              {"plant", w.value("plant", "")}, {"metrics", w.value("metrics", nlohmann::json::object())}};
  return d;
}

nlohmann::json DeployConfigJson(const ProblemConfig& problem, const std::string& solver,
                                const nlohmann::json& settings, const MpcSettings& ms, const nlohmann::json& source) {
  const nlohmann::json pc = ProblemConfigJson(problem);
  return {{"solver", solver},
          {"settings", settings},
          {"planner",
           {{"iterations", ms.iterations},
            {"tolerance", ms.tolerance},
            {"feedback", ms.feedback},
            {"plan_ahead", ms.plan_ahead},
            {"disturbance_gain", ms.disturbance_gain}}},
          {"problem", problem.name},
          {"N", problem.N},
          {"dt", problem.dt},
          {"cost", pc.value("cost", nlohmann::json())},
          {"model", pc.value("model", nlohmann::json())},
          {"problem_config", pc},
          {"source", source}};
}

}  // namespace pneuma
