#include "pneuma/common/input_file.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace pneuma {
namespace {

const char* KindName(mode_t m) {
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISSOCK(m)) return "a socket";
  if (S_ISDIR(m)) return "a directory";
  return "not a regular file";
}

struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::optional<std::string> ReadInputFileIfExists(const std::string& path, std::uint64_t max_bytes,
                                                 const std::string& what) {
  // O_NONBLOCK: opening a FIFO must not wait for a writer; it is refused below.
  Fd f{::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOCTTY | O_NONBLOCK)};
  if (f.fd < 0) {
    if (errno == ENOENT) return std::nullopt;
    throw InputFileError(fmt::format("{}: cannot open the {}: {}", path, what, std::strerror(errno)));
  }
  struct stat st {};
  if (::fstat(f.fd, &st) != 0)
    throw InputFileError(fmt::format("{}: cannot stat the {}: {}", path, what, std::strerror(errno)));
  if (!S_ISREG(st.st_mode))
    throw InputFileError(fmt::format("{}: the {} is {}, not a regular file", path, what, KindName(st.st_mode)));
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes)
    throw InputFileError(fmt::format("{}: the {} is {} bytes; the limit is {} bytes", path, what, st.st_size, max_bytes));
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(f.fd, text.data() + got, text.size() - got);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputFileError(fmt::format("{}: cannot read the {}: {}", path, what, std::strerror(errno)));
    }
    if (n == 0) break;  // shrank while reading: take what is there
    got += static_cast<std::size_t>(n);
  }
  text.resize(got);
  return text;
}

std::string ReadInputFile(const std::string& path, std::uint64_t max_bytes, const std::string& what) {
  auto text = ReadInputFileIfExists(path, max_bytes, what);
  if (!text) throw InputFileError(fmt::format("{}: cannot open the {}: {}", path, what, std::strerror(ENOENT)));
  return *text;
}

}  // namespace pneuma
