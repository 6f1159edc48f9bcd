#pragma once
// `pneuma bench`: the performance figures of issue #7, each measured in one
// run beside its reference so ratios hold on a noisy shared machine. One
// table of figures (name -> function); --filter picks by regex.
#include <functional>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pneuma::bench {

struct BenchOptions {
  bool quick = false;              ///< fewer repeats (tests, smoke runs)
  double realtime_seconds = 30;    ///< per rate of the real-time headroom figure
  std::vector<double> realtime_rates_hz = {200, 500, 1000};
  std::string pneuma_exe;          ///< this binary, for the two-process figure
  std::ostream* progress = nullptr;
};

struct BenchFigure {
  std::string name;
  std::string description;
  std::function<nlohmann::json(const BenchOptions&)> run;
};

const std::vector<BenchFigure>& BenchFigures();

/// Runs the figures whose name matches filter (ECMAScript regex, searched);
/// returns {"date", "machine", "figures": {name: ...}, "headline": {...}, "targets": {...}}.
/// Throws std::invalid_argument on a bad regex or when nothing matches.
nlohmann::json RunBench(const std::string& filter, const BenchOptions& options);

/// The headline ratios from the figures present (missing figures: absent keys).
nlohmann::json Headline(const nlohmann::json& figures);

/// A headline's target: met when value op bound ('<': below, '<=' when the
/// text says so; '>': at least).
struct HeadlineTarget {
  const char* key;
  char op;
  double bound;
  const char* text;
};
const std::vector<HeadlineTarget>& HeadlineTargetTable();
/// {key: {target, met}} for the headline keys that have a target.
nlohmann::json HeadlineTargets(const nlohmann::json& headline);

/// Plain-text table of every figure and the headline (also valid Markdown).
std::string BenchTable(const nlohmann::json& results);

// The figures (one file each).
nlohmann::json BenchHand40Update(const BenchOptions& o);
nlohmann::json BenchThreads(const BenchOptions& o);
nlohmann::json BenchHand40ThinPlate(const BenchOptions& o);
nlohmann::json BenchNearLimit(const BenchOptions& o);
nlohmann::json BenchVsIpopt(const BenchOptions& o);
nlohmann::json BenchScaling(const BenchOptions& o);
nlohmann::json BenchStiffModel(const BenchOptions& o);
nlohmann::json BenchRealtime(const BenchOptions& o);

}  // namespace pneuma::bench
