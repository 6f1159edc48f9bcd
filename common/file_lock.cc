#include "pneuma/common/file_lock.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace pneuma {

long FlockHolderPid(int fd) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) return 0;
  // "1: FLOCK  ADVISORY  WRITE 1234 08:01:5678 0 EOF" (major:minor in hex).
  const std::string id = fmt::format("{:02x}:{:02x}:{}", major(st.st_dev), minor(st.st_dev), st.st_ino);
  std::ifstream locks("/proc/locks");
  std::string line;
  while (std::getline(locks, line)) {
    std::istringstream in(line);
    std::string num, type, mode, rw, dev;
    long pid = 0;
    if (!(in >> num >> type)) continue;
    if (type == "->") in >> type;  // a waiter, listed under the holder
    else if (!(in >> mode >> rw >> pid >> dev)) continue;
    if (type == "FLOCK" && dev == id && line.find("->") == std::string::npos) return pid;
  }
  return 0;
}

FileLock::FileLock(const std::string& path, bool wait) : path_(path) {
  // A holder that created the file may remove it (still empty) on release:
  // after locking, the path must still name the locked file, else retry.
  for (;;) {
    struct stat st {};
    const bool existed = ::lstat(path.c_str(), &st) == 0;
    if (existed && !S_ISREG(st.st_mode))
      throw std::runtime_error(
          fmt::format("{}: not a regular file; a results file must be one (refused, left as it is)", path));
    Lock(existed, wait);
    struct stat now {}, locked {};
    if (::stat(path.c_str(), &now) == 0 && ::fstat(fd_, &locked) == 0 && now.st_ino == locked.st_ino &&
        now.st_dev == locked.st_dev)
      return;
    ::close(fd_);
    fd_ = -1;
  }
}

void FileLock::Lock(bool existed, bool wait) {
  const std::string& path = path_;
  struct stat st {};
  fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0666);
  if (fd_ < 0) throw std::runtime_error(fmt::format("{}: cannot open: {}", path, std::strerror(errno)));
  created_ = !existed;
  if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(fmt::format("{}: not a regular file (refused, left as it is)", path));
  }
  if (::flock(fd_, LOCK_EX | LOCK_NB) == 0) return;
  const int err = errno;
  if (err != EWOULDBLOCK) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(fmt::format("{}: cannot lock: {}", path, std::strerror(err)));
  }
  const long holder = FlockHolderPid(fd_);
  const std::string who = holder > 0 ? fmt::format("pid {}", holder) : std::string("another process");
  if (!wait) {
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(
        fmt::format("{} is in use by {} (another run writing it); pass --wait to wait for it", path, who));
  }
  std::fprintf(stderr, "pneuma: waiting for %s, which holds %s\n", who.c_str(), path.c_str());
  while (::flock(fd_, LOCK_EX) != 0) {
    if (errno == EINTR) continue;
    const int e = errno;
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error(fmt::format("{}: cannot lock: {}", path, std::strerror(e)));
  }
}

FileLock::~FileLock() {
  if (fd_ < 0) return;
  struct stat st {};
  if (created_ && ::fstat(fd_, &st) == 0 && st.st_size == 0) ::unlink(path_.c_str());
  ::close(fd_);  // releases the flock
}

void FileLock::Truncate() {
  if (::ftruncate(fd_, 0) != 0)
    throw std::runtime_error(fmt::format("{}: cannot empty it: {}", path_, std::strerror(errno)));
}

}  // namespace pneuma
