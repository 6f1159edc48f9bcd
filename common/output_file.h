#pragma once
// Output files appear whole or not at all. An OutputFile writes into a
// temporary file in the target's folder, checks every write through fsync and
// close, and only then moves it into place: without replacing anything that
// is there (renameat2 RENAME_NOREPLACE, or link + unlink where the file system
// lacks it), or, with force, replacing a regular file only. A file created at
// the path while the command ran is never overwritten without force. Not
// committed (an error, an exception): the temporary file is removed.
//
// A log that must be readable while the command runs (`tail -f`) is written
// under the visible name PATH.partial instead (WhileWriting::kTailable) and
// flushed by its writer; the same rules move it to PATH at the end.
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace pneuma {

/// Checks, before any work, that `path` can become an output: its folder
/// exists and is a folder, and nothing is at `path` — or, with force, a
/// regular file is (never a device, FIFO, directory or symlink). Throws
/// std::invalid_argument naming the path and what is wrong. Empty: no output.
void CheckOutputPath(const std::string& path, bool force);

/// Where the bytes sit until Commit: a hidden temporary name, or PATH.partial
/// for logs a user follows while the command runs.
enum class WhileWriting { kHidden, kTailable };

/// "PATH.partial": the name a tailable output has while it is written.
std::string PartialName(const std::string& path);

class OutputFile {
 public:
  /// Creates the temporary file next to `path`. Throws std::runtime_error
  /// naming the path and strerror. kTailable refuses a PATH.partial that is
  /// already there (an earlier run's, killed before it finished) unless
  /// force is given and it is a regular file.
  OutputFile(std::string path, bool force, WhileWriting mode = WhileWriting::kHidden);
  ~OutputFile();  ///< not committed: removes the temporary file
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  /// Buffered; throws std::runtime_error naming the path and the reason.
  void Write(std::string_view text);
  /// For loops that must not throw or allocate: false after the first
  /// failure, which Commit reports.
  bool TryWrite(const char* data, std::size_t size) noexcept;
  /// Hands the buffered bytes to the file (no fsync), so a reader of
  /// PATH.partial sees every row written so far. False after a failure,
  /// which Commit reports.
  bool Flush() noexcept;
  /// Flushes, fsyncs, closes and moves the file into place. Throws
  /// std::runtime_error naming the path and the reason (the temporary file
  /// is removed; nothing is left at the path). Finish + Publish.
  void Commit();
  /// The first half of Commit: flush, fsync, close (throws as Commit).
  void Finish();
  /// The second half: moves the finished file into place (throws as Commit).
  void Publish();
  /// Undoes Publish: removes the file at the path if it is still the one
  /// this object put there (same inode). For CommitTogether's roll-back.
  void Withdraw() noexcept;

  const std::string& path() const { return path_; }
  bool failed() const { return error_ != 0; }

 private:
  bool FlushBuffer() noexcept;
  void CreateHidden();
  void CreateTailable();
  [[noreturn]] void Fail(const std::string& what, int err);

  std::string path_, temp_;
  bool force_;
  bool finished_ = false;
  unsigned long long dev_ = 0, ino_ = 0;  // of the finished file, for Withdraw
  int fd_ = -1;
  int error_ = 0;         // first write errno
  std::string error_op_;  // what failed
  std::vector<char> buffer_;
  std::size_t used_ = 0;
};

/// Several files of one output (the rig's actuator_XX.csv, excite's
/// OUT_XX.csv) as a set: every file is finished first, then all are moved
/// into place; if a move fails, the files already moved are withdrawn, so
/// either all of them appear or none. Throws std::runtime_error naming the
/// file that failed.
void CommitTogether(const std::vector<OutputFile*>& files);

/// The whole file in one go: OutputFile + Write + Commit.
void WriteFileAtomic(const std::string& path, std::string_view text, bool force);

/// Moves the finished file `temp` to `path` (the rules above; temp in the
/// same folder). Throws std::runtime_error naming `path`; temp is left for
/// the caller to remove.
void MoveIntoPlace(const std::string& temp, const std::string& path, bool force);

/// A fresh temporary name next to `path` (".NAME.tmp-PID-N").
std::string TempNameBeside(const std::string& path);

/// fsync of the folder holding `path`, so a rename survives a crash.
void SyncParentFolder(const std::string& path);

}  // namespace pneuma
