#include "pneuma/runners/bench/bench_suite.h"

#include <fmt/format.h>

#include <ostream>
#include <regex>
#include <stdexcept>

#include "pneuma/runners/bench/bench_timing.h"
#include "pneuma/runners/studies/machine_info.h"

namespace pneuma::bench {

const std::vector<BenchFigure>& BenchFigures() {
  static const std::vector<BenchFigure> figures = {
      {"hand40_update", "hand-40 MPC update: block path vs stacked dense path", BenchHand40Update},
      {"near_limit", "one DDP iteration vs one rollout with derivatives (chamber-sine, hand-40)", BenchNearLimit},
      {"vs_ipopt", "time to converge: boxddp vs ipopt-ms and ipopt-dircol (chamber-sine, joint-1dof)", BenchVsIpopt},
      {"scaling", "time per iteration vs N and vs actuators; fitted exponents", BenchScaling},
      {"threads", "hand-40 block update on 1 vs 2 threads, bit for bit", BenchThreads},
      {"hand40_thinplate", "hand-40 MPC update planned with the thin-plate model, 2 threads", BenchHand40ThinPlate},
      {"stiff_model", "thin-plate step: CVODES vs RK4 substeps, time and error", BenchStiffModel},
      {"realtime", "pneuma rig + pneuma mpc, 40 actuators, at 200 Hz and faster", BenchRealtime},
  };
  return figures;
}

nlohmann::json RunBench(const std::string& filter, const BenchOptions& options) {
  std::regex re;
  try {
    re = std::regex(filter.empty() ? std::string(".") : filter);
  } catch (const std::regex_error& e) {
    throw std::invalid_argument(fmt::format("--filter: '{}' is not a valid regular expression ({})", filter, e.what()));
  }
  nlohmann::json figures = nlohmann::json::object();
  std::string names;
  for (const BenchFigure& f : BenchFigures()) {
    names += (names.empty() ? "" : ", ") + f.name;
    if (!std::regex_search(f.name, re)) continue;
    if (options.progress) *options.progress << f.name << ": " << f.description << "\n";
    const double t0 = WallSeconds();
    figures[f.name] = f.run(options);
    figures[f.name]["figure_seconds"] = WallSeconds() - t0;
  }
  if (figures.empty()) throw std::invalid_argument(fmt::format("--filter '{}' matches no figure; figures: {}", filter, names));
  return {{"date", UtcNow()},
          {"git", GitRevision()},
          {"machine", MachineInfo()},
          {"load_average_1min", LoadAverage1()},
          {"quick", options.quick},
          {"figures", figures},
          {"headline", Headline(figures)},
          {"targets", HeadlineTargets(Headline(figures))}};
}

const std::vector<HeadlineTarget>& HeadlineTargetTable() {
  // The targets of docs/performance.md's headline table (issue 7).
  static const std::vector<HeadlineTarget> t = {
      {"hand40_update_ms", '<', 1.0, "< 1 ms"},
      {"hand40_block_vs_dense_ratio", '>', 20.0, ">= 20x"},
      {"ddp_iteration_over_rollout", '<', 4.0, "<= 4"},
      {"boxddp_vs_ipopt_ms_ratio", '>', 100.0, ">= 100x"},
      {"scaling_exponent_N", '<', 1.1, "<= 1.1"},
      {"scaling_exponent_nact", '<', 1.1, "<= 1.1"},
      {"threads2_speedup", '>', 1.7, ">= 1.7"},
      {"hand40_thinplate_update_ms", '<', 2.5, "<= 2.5 ms"},
      {"realtime_1khz_miss_fraction", '<', 0.0, "<= 0 (no missed tick)"},
      {"realtime_1khz_reply_us_p99", '<', 100.0, "<= 100 us"},
      {"realtime_1khz_policy_lag_p99_ms", '<', 1.0, "<= 1 ms"},
      {"realtime_highest_rate_without_misses_hz", '>', 200.0, ">= 200 Hz"},
  };
  return t;
}

nlohmann::json HeadlineTargets(const nlohmann::json& headline) {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& t : HeadlineTargetTable()) {
    if (!headline.contains(t.key) || !headline[t.key].is_number()) continue;
    const double v = headline[t.key].get<double>();
    // "< 1 ms" is strict; the ">= / <=" targets include their bound.
    const bool met = t.op == '<' ? (t.text[1] == '=' ? v <= t.bound : v < t.bound) : v >= t.bound;
    out[t.key] = {{"target", t.text}, {"met", met}};
  }
  return out;
}

nlohmann::json Headline(const nlohmann::json& f) {
  nlohmann::json h = nlohmann::json::object();
  auto get = [&](const char* fig, std::initializer_list<const char*> path, const char* key) {
    if (!f.contains(fig)) return;
    const nlohmann::json* node = &f[fig];
    for (const char* p : path) {
      if (!node->contains(p)) return;
      node = &(*node)[p];
    }
    if (node->is_number()) h[key] = *node;
  };
  get("hand40_update", {"update_ms"}, "hand40_update_ms");
  get("hand40_update", {"block_vs_dense_ratio"}, "hand40_block_vs_dense_ratio");
  get("near_limit", {"worst_iteration_over_rollout"}, "ddp_iteration_over_rollout");
  get("vs_ipopt", {"chamber-sine", "ipopt_ms_over_boxddp"}, "boxddp_vs_ipopt_ms_ratio");
  get("vs_ipopt", {"chamber-sine", "ipopt_dircol_over_boxddp"}, "boxddp_vs_ipopt_dircol_ratio");
  get("threads", {"speedup"}, "threads2_speedup");
  get("hand40_thinplate", {"update_ms"}, "hand40_thinplate_update_ms");
  get("scaling", {"exponent_N"}, "scaling_exponent_N");
  get("scaling", {"exponent_nact"}, "scaling_exponent_nact");
  get("realtime", {"highest_rate_without_misses_hz"}, "realtime_highest_rate_without_misses_hz");
  // The 1 kHz row of the real-time figure (issue 18's targets), when it ran.
  if (f.contains("realtime") && f["realtime"].contains("rows"))
    for (const auto& row : f["realtime"]["rows"]) {
      if (row.value("rate_hz", 0.0) != 1000.0 || !row.contains("deadline_misses") || row.value("ticks", 0) <= 0) continue;
      h["realtime_1khz_miss_fraction"] = row["deadline_misses"].get<double>() / row["ticks"].get<double>();
      h["realtime_1khz_reply_us_p99"] = row["reply_us"]["p99"];
      h["realtime_1khz_policy_lag_p99_ms"] = row["policy_lag_ms"]["p99"];
    }
  return h;
}

namespace {

std::string Num(const nlohmann::json& v, const char* fmt_spec = "{:.3g}") {
  return v.is_number() ? fmt::format(fmt::runtime(fmt_spec), v.get<double>()) : std::string("-");
}

// A repeated timing's spread: "min-p90-max ms".
std::string Spread(const nlohmann::json& stats) {
  if (!stats.is_object()) return "-";
  return fmt::format("{}-{}-{} ms", Num(stats.value("min_ms", nlohmann::json())), Num(stats.value("p90_ms", nlohmann::json())),
                     Num(stats.value("max_ms", nlohmann::json())));
}

}  // namespace

std::string BenchTable(const nlohmann::json& r) {
  std::string out = fmt::format("Pneuma bench, {} ({}, {} threads; load {:.1f}), git {}\n\n", r.value("date", ""),
                                r["machine"].value("cpu", "?"), r["machine"].value("cores", 0),
                                r.value("load_average_1min", 0.0), r.value("git", "?"));
  out += "| headline | value | target | met |\n|---|---|---|---|\n";
  const nlohmann::json targets = HeadlineTargets(r["headline"]);
  for (const auto& [k, v] : r["headline"].items()) {
    const nlohmann::json t = targets.value(k, nlohmann::json::object());
    out += fmt::format("| {} | {} | {} | {} |\n", k, Num(v, "{:.4g}"), t.value("target", "-"),
                       t.contains("met") ? (t["met"].get<bool>() ? "met" : "NOT MET") : "-");
  }
  const nlohmann::json& f = r["figures"];
  if (f.contains("hand40_update")) {
    const auto& h = f["hand40_update"];
    out += fmt::format("\nhand-40 MPC update (median wall, spread min-p90-max over {} updates; CPU in brackets): blocks {} ms "
                       "({}) ({} ms), stacked {} ms ({} ms); "
                       "ratio x{}; {} iterations per update; one iteration per update (--iterations 1): {} ms\n",
                       h["blocks"]["wall"].value("n", 0), Num(h["blocks"]["wall"]["median_ms"]), Spread(h["blocks"]["wall"]),
                       Num(h["blocks"]["cpu"]["median_ms"]),
                       Num(h["stacked"]["wall"]["median_ms"]), Num(h["stacked"]["cpu"]["median_ms"]),
                       Num(h["block_vs_dense_ratio"]), Num(h["blocks_mean_iterations"]),
                       Num(h["update_one_iteration_ms"]));
  }
  if (f.contains("near_limit")) {
    out += "\n| near the limit | iteration ns/stage/act | rollout+derivatives ns | ratio |\n|---|---|---|---|\n";
    for (const char* p : {"chamber-sine", "hand-40"}) {
      const auto& n = f["near_limit"][p];
      out += fmt::format("| {} | {} | {} | {} |\n", p, Num(n["iteration_ns_per_stage_actuator"]),
                         Num(n["rollout_ns_per_stage_actuator"]), Num(n["iteration_over_rollout"]));
    }
  }
  if (f.contains("vs_ipopt")) {
    out += "\n| vs Ipopt | boxddp ms (min-p90-max) | boxddp warm ms | ipopt-ms ms | ipopt-dircol ms | ms/boxddp | dircol/boxddp | J gap boxddp-ms |\n"
           "|---|---|---|---|---|---|---|---|\n";
    for (const char* p : {"chamber-sine", "joint-1dof"}) {
      const auto& v = f["vs_ipopt"][p];
      out += fmt::format("| {} | {} ({}) | {} | {} | {} | {} | {} | {} |\n", p, Num(v["boxddp"]["wall"]["median_ms"]),
                         Spread(v["boxddp"]["wall"]),
                         Num(v["boxddp_warm"]["wall"]["median_ms"]),
                         Num(v["ipopt-ms"]["wall"]["median_ms"]), Num(v["ipopt-dircol"]["wall"]["median_ms"]),
                         Num(v["ipopt_ms_over_boxddp"]), Num(v["ipopt_dircol_over_boxddp"]), Num(v["boxddp_ms_gap_rel"]));
    }
  }
  if (f.contains("scaling")) {
    const auto& s = f["scaling"];
    out += "\n| N | ms/iteration |\n|---|---|\n";
    for (const auto& row : s["horizon"]["rows"]) out += fmt::format("| {} | {} |\n", row["N"].get<int>(), Num(row["ms_per_iteration"]));
    out += fmt::format("fitted exponent in N: {}\n", Num(s["exponent_N"]));
    out += "\n| actuators | blocks ms/iteration | stacked ms/iteration |\n|---|---|---|\n";
    for (const auto& row : s["actuators"]["rows"])
      out += fmt::format("| {} | {} | {} |\n", row["actuators"].get<int>(), Num(row["blocks_ms_per_iteration"]),
                         Num(row.value("stacked_ms_per_iteration", nlohmann::json())));
    out += fmt::format("fitted exponent in actuators: blocks {}, stacked {}\n", Num(s["exponent_nact"]),
                       Num(s["actuators"]["exponent_stacked"]));
  }
  if (f.contains("threads")) {
    const auto& t = f["threads"];
    out += fmt::format("\nthreads: 1 -> {} ms, 2 -> {} ms, speedup x{}, bit identical over {} updates: {}\n",
                       Num(t["threads1"]["wall"]["median_ms"]), Num(t["threads2"]["wall"]["median_ms"]), Num(t["speedup"]),
                       t["updates_compared"].dump(), t["bit_identical"].dump());
  }
  if (f.contains("hand40_thinplate")) {
    const auto& t = f["hand40_thinplate"];
    out += fmt::format("\nhand-40 planned with the thin-plate model, 2 threads: {} ms ({}), {} iterations per update; "
                       "the parametric hand-40 on 2 threads in the same run: {} ms (x{})\n",
                       Num(t["update_ms"]), Spread(t["thinplate"]["wall"]), Num(t["mean_iterations"]),
                       Num(t["parametric_update_ms"]), Num(t["thinplate_over_parametric"]));
  }
  if (f.contains("stiff_model")) {
    out += "\n| thin-plate step | us per step (with Jacobian) | max error kPa |\n|---|---|---|\n";
    for (const auto& row : f["stiff_model"]["rows"])
      out += fmt::format("| {} | {} | {} |\n", row["integrator"].get<std::string>(), Num(row["us_per_step_with_jacobian"]),
                         Num(row["max_error_kPa"]));
  }
  if (f.contains("realtime")) {
    out += "\n| rate Hz | ticks | deadline misses | reply us p50/p99/max | policy lag ms p50/p99 | age at first use ms "
           "p50/p99 | planner overruns | reply thread |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& row : f["realtime"]["rows"]) {
      if (!row.contains("reply_us")) {
        out += fmt::format("| {} | failed: {} | | | | | | |\n", Num(row["rate_hz"]), row.value("error", ""));
        continue;
      }
      const nlohmann::json age = row.value("policy_first_use_age_ms", nlohmann::json{{"p50", 0}, {"p99", 0}});
      out += fmt::format("| {} | {} | {} | {}/{}/{} | {}/{} | {}/{} | {} of {} | {} |\n", Num(row["rate_hz"]),
                         row["ticks"].dump(), row["deadline_misses"].dump(), Num(row["reply_us"]["p50"]),
                         Num(row["reply_us"]["p99"]), Num(row["reply_us"]["max"]), Num(row["policy_lag_ms"]["p50"]),
                         Num(row["policy_lag_ms"]["p99"]), Num(age["p50"]), Num(age["p99"]), row["planner_overruns"].dump(),
                         row["plans"].dump(), row.value("reply_scheduling", ""));
    }
  }
  return out;
}

}  // namespace pneuma::bench
