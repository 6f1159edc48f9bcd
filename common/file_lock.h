#pragma once
// One writer per results file: an exclusive flock on the file itself, taken
// before the file is read for resuming and held until the run ends. A second
// process refuses at once, naming the holder's pid, or waits for it.
#include <string>

namespace pneuma {

class FileLock {
 public:
  /// Opens (creating it empty if missing) and locks `path`, a regular file.
  /// wait = false: throws std::runtime_error "PATH is in use by pid N (another
  /// run writing it); pass --wait to wait for it" when another process holds
  /// it. wait = true: blocks until it is free (saying so on stderr once).
  FileLock(const std::string& path, bool wait);
  /// Unlocks; removes the file when this lock created it and it is still empty.
  ~FileLock();
  FileLock(const FileLock&) = delete;
  FileLock& operator=(const FileLock&) = delete;

  int fd() const { return fd_; }
  /// Empties the locked file (--force: start over). Throws naming the path.
  void Truncate();

 private:
  void Lock(bool existed, bool wait);

  std::string path_;
  int fd_ = -1;
  bool created_ = false;
};

/// The pid holding a flock on the file open as `fd` (from /proc/locks), or 0.
long FlockHolderPid(int fd);

}  // namespace pneuma
