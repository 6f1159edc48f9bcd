/* LD_PRELOAD shim for the reliability tests: write() to a regular file under
 * $PNEUMA_FAULT_DIR fails with ENOSPC once $PNEUMA_FAULT_BYTES bytes have gone
 * to such files (counted per process; a write that would cross the limit
 * writes the bytes up to it, as a full disk does). $PNEUMA_FAULT_FSYNC=1 makes
 * fsync of such files fail with EIO instead. Test-only: never linked into
 * Pneuma. */
#include <dlfcn.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

ssize_t (*real_write)(int, const void*, size_t);
int (*real_fsync)(int);
long long budget = -1; /* bytes left; -1: unlimited */
int fail_fsync;
const char* dir;
int ready;

void init() {
  if (ready) return;
  real_write = reinterpret_cast<ssize_t (*)(int, const void*, size_t)>(dlsym(RTLD_NEXT, "write"));
  real_fsync = reinterpret_cast<int (*)(int)>(dlsym(RTLD_NEXT, "fsync"));
  dir = getenv("PNEUMA_FAULT_DIR");
  const char* b = getenv("PNEUMA_FAULT_BYTES");
  if (b && *b) budget = atoll(b);
  const char* f = getenv("PNEUMA_FAULT_FSYNC");
  fail_fsync = f && *f == '1';
  ready = 1;
}

int targeted(int fd) {
  if (!dir || !*dir) return 0;
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) return 0;
  char link[64], path[4096];
  snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  const ssize_t n = readlink(link, path, sizeof path - 1);
  if (n <= 0) return 0;
  path[n] = 0;
  return strncmp(path, dir, strlen(dir)) == 0;
}

}  // namespace

extern "C" ssize_t write(int fd, const void* buf, size_t count) {
  init();
  if (budget < 0 || !targeted(fd)) return real_write(fd, buf, count);
  if (budget == 0) {
    errno = ENOSPC;
    return -1;
  }
  const size_t n = count < static_cast<size_t>(budget) ? count : static_cast<size_t>(budget);
  const ssize_t r = real_write(fd, buf, n);
  if (r > 0) budget -= r;
  return r;
}

extern "C" int fsync(int fd) {
  init();
  if (fail_fsync && targeted(fd)) {
    errno = EIO;
    return -1;
  }
  return real_fsync(fd);
}
