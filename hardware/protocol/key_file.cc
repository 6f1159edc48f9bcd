#include "pneuma/hardware/protocol/key_file.h"

#include <fcntl.h>
#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace pneuma {
namespace {

std::string Quoted(const std::string& path) { return "key file '" + path + "'"; }

bool IsSpace(unsigned char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }

int HexValue(unsigned char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Closes the descriptor on every path out of LoadKeyFile.
struct Fd {
  int fd;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

AuthKey LoadKeyFile(const std::string& path) {
  const std::string what = Quoted(path);
  // O_NONBLOCK: opening a FIFO must not hang; fstat then refuses it.
  Fd f{::open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC)};
  if (f.fd < 0) throw std::invalid_argument(what + ": cannot open: " + std::strerror(errno));
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) throw std::invalid_argument(what + ": cannot stat: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw std::invalid_argument(what + ": not a regular file");
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    throw std::invalid_argument(what + " is accessible by group or others (mode " + mode +
                                "); the secret must be private: run chmod 600 '" + path + "'");
  }
  if (st.st_size > kMaxKeyFileSize)
    throw std::invalid_argument(what + ": " + std::to_string(st.st_size) + " bytes; a key file holds at most " +
                                std::to_string(kMaxKeyFileSize) + " (32..512 bytes of secret, raw or as hex)");
  std::array<unsigned char, kMaxKeyFileSize + 1> text{};
  std::size_t n = 0;
  for (;;) {
    const ssize_t got = ::read(f.fd, text.data() + n, text.size() - n);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) throw std::invalid_argument(what + ": cannot read: " + std::strerror(errno));
    if (got == 0) break;
    n += static_cast<std::size_t>(got);
    if (n == text.size()) throw std::invalid_argument(what + ": grew past " + std::to_string(kMaxKeyFileSize) + " bytes");
  }
  // Hex text: digits between optional whitespace.
  std::size_t b = 0, e = n;
  while (b < e && IsSpace(text[b])) ++b;
  while (e > b && IsSpace(text[e - 1])) --e;
  bool hex = e > b;
  for (std::size_t i = b; i < e && hex; ++i) hex = HexValue(text[i]) >= 0;
  AuthKey key;
  if (hex) {
    const std::size_t digits = e - b;
    if (digits < 2 * kMinAuthKeySize || digits % 2 != 0)
      throw std::invalid_argument(what + ": hex text of " + std::to_string(digits) +
                                  " digits; a hex key needs an even count of at least 64 (32 bytes)");
    std::array<std::uint8_t, kMaxAuthKeySize> secret{};
    for (std::size_t i = 0; i < digits / 2; ++i)
      secret[i] = static_cast<std::uint8_t>(HexValue(text[b + 2 * i]) * 16 + HexValue(text[b + 2 * i + 1]));
    key = MakeAuthKey(secret.data(), digits / 2);
    sodium_memzero(secret.data(), secret.size());
  } else {
    if (n < kMinAuthKeySize || n > kMaxAuthKeySize)
      throw std::invalid_argument(what + ": " + std::to_string(n) +
                                  " bytes of raw secret; expected 32..512 (or hex text of 64+ digits)");
    key = MakeAuthKey(text.data(), n);
  }
  sodium_memzero(text.data(), text.size());
  return key;
}

}  // namespace pneuma
