#pragma once
// A folder of outputs (a report: data files, figures, index.html) appears
// whole or not at all: it is built in a staging folder on the same file
// system and moved into place by Commit: renamed to DIR when DIR does not
// exist, else its files moved into DIR one by one by the output rules
// (common/output_file.h: the guarded names replaced only with force, other
// files, e.g. figures of an earlier report, replaced when regular files).
// Not committed (an error, an exception, a failed child): the staging
// folder is removed and DIR is as it was.
#include <string>
#include <vector>

namespace pneuma {

class StagedFolder {
 public:
  /// Creates the staging folder (and DIR's parents). Throws
  /// std::runtime_error naming DIR and the reason.
  StagedFolder(std::string dir, std::vector<std::string> guarded_names, bool force);
  ~StagedFolder();  ///< not committed: removes the staging folder
  StagedFolder(const StagedFolder&) = delete;
  StagedFolder& operator=(const StagedFolder&) = delete;

  /// Where to write (a hidden folder beside DIR, or inside it when it exists).
  const std::string& path() const { return staging_; }
  const std::string& dir() const { return dir_; }
  /// Moves everything into DIR. Throws std::runtime_error naming the file.
  void Commit();

 private:
  std::string dir_, staging_;
  std::vector<std::string> guarded_;
  bool force_, existed_;
};

}  // namespace pneuma
