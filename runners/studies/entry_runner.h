#pragma once
// Runs keyed entries of a study: resumable (keys already in the output file
// are skipped), sharded (entry index mod N), parallel (threads), with
// progress; each finished line is appended whole and flushed.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace pneuma {

struct RunOptions {
  std::string out = "results.jsonl";  ///< appended; entries already in it are skipped
  int jobs = 1;                       ///< parallel entries (threads)
  int shard_index = 0, shard_count = 1;
  bool progress = true;
  bool start_over = false;  ///< --force: empty the (locked) output file instead of resuming
  bool wait = false;        ///< --wait: wait for another run holding the output file instead of refusing
};

struct RunSummary {
  int total = 0;       ///< entries of this shard
  int already = 0;     ///< found in the output file and skipped
  int ran = 0;
  int failed = 0;      ///< ran but did not converge, or could not start
  std::vector<std::string> warnings;
};

struct KeyedEntry {
  int index = 0;     ///< position in the study's fixed order (shards take index mod N)
  std::string key;   ///< stable identity across runs
  double expected_cost = 1;  ///< relative, for the progress ETA (expected_cost.h)
};

/// The output file is locked for the whole run (common/file_lock.h: a second
/// run refuses naming the holder's pid, or waits); it is resumed only when it
/// holds result lines only (ExplainNotResumable), else refused untouched.
/// run(i) produces the line of entries[i]; `common` fields and key,
/// entry_index, git_revision, machine, date are added to it.
RunSummary RunKeyedEntries(const std::string& label, const std::vector<KeyedEntry>& entries, const RunOptions& o,
                           const std::function<nlohmann::json(size_t)>& run, const nlohmann::json& common);

/// Parses "I/N" (0 <= I < N). Throws with a clear message.
void ParseShard(const std::string& text, int& index, int& count);

}  // namespace pneuma
