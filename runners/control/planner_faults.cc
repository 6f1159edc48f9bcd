#include "pneuma/runners/control/planner_faults.h"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <thread>

#include "pneuma/common/clock.h"

namespace pneuma {
namespace {

uint64_t SteadyNs() { return static_cast<uint64_t>(MonoNs()); }

double Number(std::string_view text, std::string_view flag, std::string_view item, const char* what) {
  const std::string s(text);
  char* end = nullptr;
  const double v = s.empty() ? NAN : std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v))
    throw std::invalid_argument(fmt::format("{}: '{}': {} must be a number of seconds, got '{}'", flag, item, what, s));
  return v;
}

const char* KindName(MpcController::Fault f) {
  switch (f) {
    case MpcController::Fault::kThrow: return "throw";
    case MpcController::Fault::kNan: return "nan";
    case MpcController::Fault::kNone: return "none";
  }
  return "unknown";
}

}  // namespace

std::vector<PlannerFaultWindow> ParsePlannerFaults(std::string_view spec, std::string_view flag) {
  std::vector<PlannerFaultWindow> out;
  if (spec.empty()) return out;
  size_t pos = 0;
  while (pos <= spec.size()) {
    const size_t comma = spec.find(',', pos);
    const std::string_view item = spec.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos);
    const size_t at = item.find('@'), plus = item.find('+', at == std::string_view::npos ? 0 : at);
    if (at == std::string_view::npos || plus == std::string_view::npos)
      throw std::invalid_argument(
          fmt::format("{}: '{}': expected KIND@START+LENGTH (KIND throw or nan, seconds), e.g. throw@10+1.5", flag, item));
    PlannerFaultWindow w;
    const std::string_view kind = item.substr(0, at);
    if (kind == "throw") w.kind = MpcController::Fault::kThrow;
    else if (kind == "nan") w.kind = MpcController::Fault::kNan;
    else throw std::invalid_argument(fmt::format("{}: '{}': KIND must be throw or nan, got '{}'", flag, item, kind));
    w.start_s = Number(item.substr(at + 1, plus - at - 1), flag, item, "START");
    w.length_s = Number(item.substr(plus + 1), flag, item, "LENGTH");
    if (w.start_s < 0) throw std::invalid_argument(fmt::format("{}: '{}': START must be >= 0", flag, item));
    if (w.length_s <= 0) throw std::invalid_argument(fmt::format("{}: '{}': LENGTH must be > 0", flag, item));
    if (!out.empty() && w.start_s < out.back().start_s + out.back().length_s)
      throw std::invalid_argument(fmt::format(
          "{}: '{}' starts before the previous window ends: windows must be in order, not overlapping", flag, item));
    out.push_back(w);
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
  }
  return out;
}

void PlayPlannerFaults(MpcController& mpc, std::vector<PlannerFaultWindow>& windows, const std::atomic<bool>& stop) {
  const uint64_t t0 = SteadyNs();
  auto wait_until = [&](double s) {
    const uint64_t target = t0 + static_cast<uint64_t>(s * 1e9);
    while (!stop.load()) {
      const uint64_t now = SteadyNs();
      if (now >= target) return true;
      std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<uint64_t>(target - now, 10000000)));
    }
    return false;
  };
  for (PlannerFaultWindow& w : windows) {
    if (!wait_until(w.start_s)) break;
    mpc.InjectPlannerFault(w.kind);
    w.began_ns = SteadyNs();
    const bool done = wait_until(w.start_s + w.length_s);
    mpc.InjectPlannerFault(MpcController::Fault::kNone);
    w.ended_ns = SteadyNs();
    if (!done) break;
  }
  mpc.InjectPlannerFault(MpcController::Fault::kNone);
}

nlohmann::json PlannerFaultsJson(const std::vector<PlannerFaultWindow>& windows) {
  nlohmann::json j = nlohmann::json::array();
  for (const PlannerFaultWindow& w : windows)
    j.push_back({{"kind", KindName(w.kind)},
                 {"start_s", w.start_s},
                 {"length_s", w.length_s},
                 {"began_mono_ns", w.began_ns},
                 {"ended_mono_ns", w.ended_ns}});
  return j;
}

}  // namespace pneuma
