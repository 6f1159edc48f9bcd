#pragma once
// Reading a data file (results, CSV logs): regular files only, and never more
// than a stated size, so a device (/dev/zero, /dev/full), a FIFO or a runaway
// file is refused at once instead of being read forever into memory.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace pneuma {

/// The caps of the readers that use this (documented in docs/files.md).
inline constexpr std::uint64_t kMaxResultFileBytes = std::uint64_t{512} << 20;
inline constexpr std::uint64_t kMaxLogFileBytes = std::uint64_t{256} << 20;

struct InputFileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The contents of `path`; nullopt when nothing is there. Throws
/// InputFileError "PATH: <what> is a character device, not a regular file",
/// "... is N bytes; the limit is M" or the strerror of a failed open/read.
std::optional<std::string> ReadInputFileIfExists(const std::string& path, std::uint64_t max_bytes,
                                                 const std::string& what);
/// The same, but a missing file is an error too.
std::string ReadInputFile(const std::string& path, std::uint64_t max_bytes, const std::string& what);

}  // namespace pneuma
