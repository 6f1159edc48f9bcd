// `pneuma merge OUT shard*.jsonl [--force]` and `pneuma report RESULTS... --out DIR [--force]`.
#include <fmt/core.h>

#include <filesystem>
#include <map>
#include <set>

#include "pneuma/runners/cli/commands.h"
#include "pneuma/common/output_file.h"
#include "pneuma/common/output_guard.h"
#include "pneuma/runners/studies/report_runner.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/runners/studies/result_reader.h"

namespace pneuma::cli {
namespace {

struct MergeOptions {
  std::string out;
  std::vector<std::string> inputs;
  bool force = false;
};

void RunMerge(const MergeOptions& o) {
  GuardOutputFile(o.out, o.force);
  std::set<std::string> keys;
  std::vector<nlohmann::json> merged;
  std::map<std::string, std::pair<size_t, std::set<int>>> studies;  // hash -> (n_entries, indices seen)
  int duplicates = 0;
  for (const auto& in : o.inputs) {
    if (!std::filesystem::exists(in)) throw std::invalid_argument(fmt::format("{}: no such file", in));
    ResultFile f = ReadResultFile(in);
    for (const auto& w : f.warnings) fmt::print(stderr, "merge: warning: {}\n", w);
    for (auto& l : f.lines) {
      if (!l.contains("key") || !l.contains("study")) {
        throw std::invalid_argument(fmt::format("{}: a line without key/study: not a study result file", in));
      }
      if (!keys.insert(l["key"].get<std::string>()).second) {
        ++duplicates;
        continue;
      }
      auto& s = studies[l["study"].value("hash", "")];
      s.first = l["study"].value("n_entries", size_t{0});
      s.second.insert(l.value("entry_index", -1));
      merged.push_back(std::move(l));
    }
  }
  if (merged.empty()) throw std::invalid_argument("merge: no result lines in the inputs");
  if (studies.size() > 1)
    throw std::invalid_argument(fmt::format("merge: the inputs belong to {} different studies (mismatched shard files)",
                                            studies.size()));
  const auto& [n_entries, seen] = studies.begin()->second;
  std::vector<int> missing;
  for (int i = 0; i < static_cast<int>(n_entries); ++i)
    if (!seen.count(i)) missing.push_back(i);
  OutputFile file(o.out, o.force);  // whole or not at all; --force replaces a regular file only
  for (const auto& l : merged) file.Write(l.dump() + "\n");
  file.Commit();
  fmt::print("merge: {} lines into {} ({} duplicates dropped), study has {} entries\n", merged.size(), o.out,
             duplicates, n_entries);
  if (!missing.empty()) {
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 20; ++i) list += (i ? ", " : "") + std::to_string(missing[i]);
    throw std::runtime_error(fmt::format("merge: {} entries missing (indices {}{})", missing.size(), list,
                                         missing.size() > 20 ? ", ..." : ""));
  }
}

}  // namespace

void AddMergeCommand(CLI::App& app) {
  auto o = std::make_shared<MergeOptions>();
  auto* cmd = app.add_subcommand("merge", "Merge shard result files, dedupe, and check every study entry is present");
  cmd->add_option("out", o->out, "Merged output (.jsonl)")->required();
  cmd->add_option("inputs", o->inputs, "Shard result files")->required();
  cmd->add_flag("--force", o->force, "Replace an existing output file");
  cmd->callback([o] { RunMerge(*o); });
}

void AddReportCommand(CLI::App& app) {
  auto results = std::make_shared<std::vector<std::string>>();
  auto out = std::make_shared<std::string>();
  auto force = std::make_shared<bool>(false);
  auto pareto = std::make_shared<std::string>();
  auto* cmd = app.add_subcommand("report", "Tables and figures (HTML + Markdown) from result files");
  cmd->add_option("results", *results, "Result files (.jsonl)")->required();
  cmd->add_option("--out", *out, "Output directory")->required();
  cmd->add_flag("--force", *force, "Replace a report already in the output directory");
  cmd->add_option("--pareto", *pareto, "Pareto plot axes X,Y: metric names, e.g. rmse_kPa,command_total_variation (default: by the swept keys)");
  cmd->callback([results, out, force, pareto] {
    for (const auto& r : *results)
      if (!std::filesystem::exists(r)) throw std::invalid_argument(fmt::format("{}: no such file", r));
    GuardOutputDir(*out, ReportFileNames(), *force);
    fmt::print("report: {}\n", MakeReport(*results, *out, *pareto, *force));
  });
}

}  // namespace pneuma::cli
