#include "pneuma/runners/studies/entry_runner.h"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>

#include "pneuma/common/file_lock.h"
#include "pneuma/common/input_file.h"
#include "pneuma/runners/studies/machine_info.h"
#include "pneuma/runners/studies/progress.h"
#include "pneuma/runners/studies/result_io.h"
#include "pneuma/runners/studies/result_reader.h"

namespace pneuma {

void ParseShard(const std::string& text, int& index, int& count) {
  const auto slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    size_t a = 0, b = 0;
    index = std::stoi(text.substr(0, slash), &a);
    count = std::stoi(text.substr(slash + 1), &b);
    if (a != slash || b != text.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw std::invalid_argument(fmt::format("--shard: expected I/N with integers, got '{}'", text));
  }
  if (count < 1 || index < 0 || index >= count)
    throw std::invalid_argument(fmt::format("--shard: expected 0 <= I < N, got {}/{}", index, count));
}

RunSummary RunKeyedEntries(const std::string& label, const std::vector<KeyedEntry>& entries, const RunOptions& o,
                           const std::function<nlohmann::json(size_t)>& run, const nlohmann::json& common) {
  RunSummary summary;
  FileLock lock(o.out, o.wait);  // held until every line is appended
  if (o.start_over) lock.Truncate();
  const std::string text = ReadInputFile(o.out, kMaxResultFileBytes, "results file");
  if (const std::string why = ExplainNotResumable(text, o.out); !why.empty())
    throw std::invalid_argument(fmt::format(
        "{}; refusing to resume into {} (left untouched): pick another --out, or remove the file", why, o.out));
  ResultFile existing = ParseResultText(text, o.out);
  summary.warnings = existing.warnings;
  // A killed run may have torn its last line: cut it before appending (the
  // reader above already dropped it and said so; its entry runs again).
  if (auto note = RepairTornTail(o.out); !note.empty()) summary.warnings.push_back(note);
  std::set<std::string> done;
  for (const auto& l : existing.lines)
    if (l.contains("key") && l["key"].is_string()) done.insert(l["key"].get<std::string>());
  std::vector<size_t> todo;
  for (size_t i = 0; i < entries.size(); ++i) {
    if (entries[i].index % o.shard_count != o.shard_index) continue;
    ++summary.total;
    if (done.count(entries[i].key)) ++summary.already;
    else todo.push_back(i);
  }
  const nlohmann::json machine = MachineInfo();
  const std::string revision = GitRevision();
  const std::string name = o.shard_count > 1 ? fmt::format("{} shard {}/{}", label, o.shard_index, o.shard_count) : label;
  std::vector<double> expected;
  for (size_t i : todo) expected.push_back(entries[i].expected_cost);
  Progress progress(name, std::move(expected), o.progress);
  std::mutex write_mu;
  std::atomic<size_t> next{0};
  std::atomic<int> failed{0};
  auto worker = [&] {
    for (size_t t = next++; t < todo.size(); t = next++) {
      const size_t i = todo[t];
      nlohmann::json line = run(i);
      for (const auto& [k, v] : common.items()) line[k] = v;
      line["key"] = entries[i].key;
      line["entry_index"] = entries[i].index;
      line["git_revision"] = revision;
      line["machine"] = machine;
      line["date"] = UtcNow();
      line["parallel_jobs"] = o.jobs;
      if (line.value("status", "error") != "converged") ++failed;
      {
        std::lock_guard<std::mutex> lock(write_mu);
        AppendJsonLine(o.out, line);
      }
      progress.Tick(t);
    }
  };
  const int jobs = std::max(1, std::min<int>(o.jobs, static_cast<int>(todo.size())));
  std::vector<std::thread> threads;
  for (int j = 1; j < jobs; ++j) threads.emplace_back(worker);
  worker();
  for (auto& th : threads) th.join();
  progress.Finish();
  summary.ran = static_cast<int>(todo.size());
  summary.failed = failed;
  return summary;
}

}  // namespace pneuma
