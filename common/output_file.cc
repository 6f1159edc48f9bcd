#include "pneuma/common/output_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <stdio.h>  // renameat2
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace pneuma {
namespace {

constexpr std::size_t kBufferBytes = 1 << 16;

std::string Folder(const std::string& path) {
  const std::string p = std::filesystem::path(path).parent_path().string();
  return p.empty() ? "." : p;
}

const char* KindName(mode_t m) {
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISDIR(m)) return "a directory";
  if (S_ISLNK(m)) return "a symbolic link";
  return "not a regular file";
}

std::string NotRegular(const std::string& path, mode_t m) {
  return fmt::format("{} is {}; only a regular file is ever replaced, even with --force (refused, left as it is)", path, KindName(m));
}

bool WriteAll(int fd, const char* data, std::size_t size) noexcept {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    if (n == 0) {
      errno = EIO;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

}  // namespace

void CheckOutputPath(const std::string& path, bool force) {
  if (path.empty()) return;
  const std::string folder = Folder(path);
  struct stat st {};
  if (::stat(folder.c_str(), &st) != 0)
    throw std::invalid_argument(fmt::format("{}: cannot write here: folder {}: {}", path, folder, std::strerror(errno)));
  if (!S_ISDIR(st.st_mode))
    throw std::invalid_argument(fmt::format("{}: cannot write here: {} is not a folder", path, folder));
  if (::lstat(path.c_str(), &st) != 0) {
    if (errno == ENOENT) return;
    throw std::invalid_argument(fmt::format("{}: cannot check the output: {}", path, std::strerror(errno)));
  }
  if (!force) throw std::invalid_argument(fmt::format("{} exists; not overwriting it (pass --force to replace it)", path));
  if (!S_ISREG(st.st_mode)) throw std::invalid_argument(NotRegular(path, st.st_mode));
}

std::string TempNameBeside(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  const std::filesystem::path p(path);
  return (p.parent_path() / fmt::format(".{}.tmp-{}-{}", p.filename().string(), ::getpid(), counter++)).string();
}

void SyncParentFolder(const std::string& path) {
  const int dfd = ::open(Folder(path).c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd < 0) return;
  ::fsync(dfd);  // best effort: some file systems refuse fsync on folders
  ::close(dfd);
}

void MoveIntoPlace(const std::string& temp, const std::string& path, bool force) {
  if (force) {
    // Swap atomically, then look at what was there: a regular file is
    // deleted, anything else is swapped back untouched.
    if (::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE) == 0) {
      struct stat st {};
      if (::lstat(temp.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
        ::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, path.c_str(), RENAME_EXCHANGE);
        throw std::runtime_error(NotRegular(path, st.st_mode));
      }
      ::unlink(temp.c_str());
      SyncParentFolder(path);
      return;
    }
    if (errno != ENOENT && errno != EINVAL && errno != ENOSYS)
      throw std::runtime_error(fmt::format("{}: cannot move the output into place: {}", path, std::strerror(errno)));
    if (errno != ENOENT) {  // no RENAME_EXCHANGE here: check, then replace
      struct stat st {};
      if (::lstat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) throw std::runtime_error(NotRegular(path, st.st_mode));
      if (::rename(temp.c_str(), path.c_str()) != 0)
        throw std::runtime_error(fmt::format("{}: cannot move the output into place: {}", path, std::strerror(errno)));
      SyncParentFolder(path);
      return;
    }
  }
  int rc = ::renameat2(AT_FDCWD, temp.c_str(), AT_FDCWD, path.c_str(), RENAME_NOREPLACE);
  if (rc != 0 && (errno == EINVAL || errno == ENOSYS)) {  // file system without RENAME_NOREPLACE
    rc = ::link(temp.c_str(), path.c_str());
    if (rc == 0) ::unlink(temp.c_str());
  }
  if (rc != 0) {
    if (errno == EEXIST)
      throw std::runtime_error(fmt::format(
          "{} appeared while the command ran; not overwriting it (pass --force to replace it; this run's output was "
          "discarded)",
          path));
    throw std::runtime_error(fmt::format("{}: cannot move the output into place: {}", path, std::strerror(errno)));
  }
  SyncParentFolder(path);
}

std::string PartialName(const std::string& path) { return path + ".partial"; }

OutputFile::OutputFile(std::string path, bool force, WhileWriting mode) : path_(std::move(path)), force_(force) {
  if (mode == WhileWriting::kTailable)
    CreateTailable();
  else
    CreateHidden();
  buffer_.resize(kBufferBytes);
}

void OutputFile::CreateHidden() {
  for (int attempt = 0; attempt < 100 && fd_ < 0; ++attempt) {
    temp_ = TempNameBeside(path_);
    fd_ = ::open(temp_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0666);
    if (fd_ < 0 && errno != EEXIST)
      throw std::runtime_error(fmt::format("{}: cannot create the output (in {}): {}", path_, Folder(path_),
                                           std::strerror(errno)));
  }
  if (fd_ < 0) throw std::runtime_error(fmt::format("{}: cannot create a temporary file beside it", path_));
}

void OutputFile::CreateTailable() {
  const std::string partial = PartialName(path_);
  fd_ = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0666);
  if (fd_ < 0 && errno == EEXIST) {
    struct stat st {};
    const bool regular = ::lstat(partial.c_str(), &st) == 0 && S_ISREG(st.st_mode);
    if (!force_ || !regular)
      throw std::runtime_error(
          !regular ? NotRegular(partial, st.st_mode)
                   : fmt::format("{} exists: an earlier run's log, left when it was killed before it finished; "
                                 "not overwriting it (move it away, or pass --force to replace it)",
                                 partial));
    if (::unlink(partial.c_str()) != 0)
      throw std::runtime_error(fmt::format("{}: cannot replace it: {}", partial, std::strerror(errno)));
    fd_ = ::open(partial.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0666);
  }
  if (fd_ < 0)
    throw std::runtime_error(fmt::format("{}: cannot create the output (in {}): {}", partial, Folder(path_),
                                         std::strerror(errno)));
  temp_ = partial;
}

OutputFile::~OutputFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!temp_.empty()) ::unlink(temp_.c_str());
}

bool OutputFile::FlushBuffer() noexcept {
  if (error_ != 0) return false;
  if (used_ > 0 && !WriteAll(fd_, buffer_.data(), used_)) {
    error_ = errno;
    error_op_ = "write failed";
    return false;
  }
  used_ = 0;
  return true;
}

bool OutputFile::Flush() noexcept { return fd_ >= 0 && FlushBuffer(); }

bool OutputFile::TryWrite(const char* data, std::size_t size) noexcept {
  if (error_ != 0 || fd_ < 0) return false;
  if (used_ + size > buffer_.size()) {
    if (!FlushBuffer()) return false;
    if (size > buffer_.size()) {
      if (!WriteAll(fd_, data, size)) {
        error_ = errno;
        error_op_ = "write failed";
        return false;
      }
      return true;
    }
  }
  std::memcpy(buffer_.data() + used_, data, size);
  used_ += size;
  return true;
}

void OutputFile::Write(std::string_view text) {
  if (!TryWrite(text.data(), text.size())) Fail(error_op_.empty() ? "write failed" : error_op_, error_);
}

void OutputFile::Fail(const std::string& what, int err) {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  ::unlink(temp_.c_str());
  temp_.clear();
  throw std::runtime_error(fmt::format("{}: {}: {} (nothing was written there)", path_, what, std::strerror(err)));
}

void OutputFile::Commit() {
  Finish();
  Publish();
}

void OutputFile::Finish() {
  if (fd_ < 0) throw std::runtime_error(fmt::format("{}: already committed or failed", path_));
  if (!FlushBuffer()) Fail(error_op_, error_);
  if (::fsync(fd_) != 0) Fail("fsync failed", errno);
  struct stat st {};
  if (::fstat(fd_, &st) == 0) {
    dev_ = st.st_dev;
    ino_ = st.st_ino;
  }
  const int fd = fd_;
  fd_ = -1;
  if (::close(fd) != 0) Fail("close failed", errno);
  finished_ = true;
}

void OutputFile::Publish() {
  if (!finished_ || temp_.empty()) throw std::runtime_error(fmt::format("{}: not finished, or already published", path_));
  try {
    MoveIntoPlace(temp_, path_, force_);
  } catch (...) {
    ::unlink(temp_.c_str());
    temp_.clear();
    throw;
  }
  temp_.clear();
}

void OutputFile::Withdraw() noexcept {
  struct stat st {};
  if (finished_ && temp_.empty() && ::lstat(path_.c_str(), &st) == 0 && st.st_dev == dev_ && st.st_ino == ino_)
    ::unlink(path_.c_str());
}

void CommitTogether(const std::vector<OutputFile*>& files) {
  for (OutputFile* f : files) f->Finish();  // a failure here: nothing moved; the destructors remove the rest
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      files[i]->Publish();
    } catch (const std::runtime_error& e) {
      for (std::size_t j = 0; j < i; ++j) files[j]->Withdraw();
      throw std::runtime_error(fmt::format("{} (the {} file(s) of the same output moved before it were withdrawn)",
                                           e.what(), i));
    }
  }
}

void WriteFileAtomic(const std::string& path, std::string_view text, bool force) {
  OutputFile f(path, force);
  f.Write(text);
  f.Commit();
}

}  // namespace pneuma
