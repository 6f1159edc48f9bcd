// pneuma bench: the performance figures (runners/bench/), as a table and JSON.
#include <fmt/format.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>

#include "pneuma/common/output_file.h"
#include "pneuma/common/cli_numbers.h"
#include "pneuma/runners/bench/bench_suite.h"
#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_guard.h"

namespace pneuma::cli {
namespace {

struct BenchCliOptions {
  std::string filter, json, markdown;
  bool quick = false, list = false, force = false;
  double realtime_seconds = 30;
};

std::string SelfExe() {
  std::error_code ec;
  auto p = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : p.string();
}

int RunBenchCommand(const BenchCliOptions& o) {
  if (o.list) {
    for (const auto& f : bench::BenchFigures()) fmt::print("{:<14} {}\n", f.name, f.description);
    return 0;
  }
  GuardOutputFiles({o.json, o.markdown}, o.force);
  bench::BenchOptions opts;
  opts.quick = o.quick;
  opts.realtime_seconds = o.realtime_seconds;
  opts.pneuma_exe = SelfExe();
  opts.progress = &std::cerr;
  const nlohmann::json r = bench::RunBench(o.filter, opts);
  const std::string table = bench::BenchTable(r);
  std::cout << table;
  // Whole or nothing, checked through fsync (common/output_file.h).
  if (!o.json.empty()) WriteFileAtomic(o.json, r.dump(2) + "\n", o.force);
  if (!o.markdown.empty()) WriteFileAtomic(o.markdown, "# Benchmark results\n\nCommand: `pneuma bench" +
                                                 (o.filter.empty() ? std::string() : " --filter '" + o.filter + "'") +
                                                 "`\n\n" + table,
                                           o.force);
  return 0;
}

}  // namespace

void AddBenchCommand(CLI::App& app) {
  auto o = std::make_shared<BenchCliOptions>();
  auto* cmd = app.add_subcommand("bench", "Measure the performance figures (ratios measured in one run)");
  cmd->add_option("--filter", o->filter, "Only figures whose name matches this regex (see --list)");
  cmd->add_option("--json", o->json, "Write every figure and the headline as JSON");
  cmd->add_option("--markdown", o->markdown, "Write the table as Markdown");
  cmd->add_option("--realtime-seconds", o->realtime_seconds, "Seconds per rate of the real-time figure (default 30)")
      ->check(cli::PositiveSeconds());
  cmd->add_flag("--quick", o->quick, "Fewer repeats (smoke runs; figures are noisier)");
  cmd->add_flag("--list", o->list, "List the figures and exit");
  cmd->add_flag("--force", o->force, "Replace existing --json/--markdown files");
  cmd->callback([o] { RunBenchCommand(*o); });
}

}  // namespace pneuma::cli
