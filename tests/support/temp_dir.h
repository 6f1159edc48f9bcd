#pragma once
// A fresh folder under the system's temporary directory, removed with
// everything in it when the test's object goes out of scope.
#include <stdlib.h>

#include <filesystem>
#include <string>

namespace pneuma_test {

struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& prefix = "pneuma_test") {
    std::string t = (std::filesystem::temp_directory_path() / (prefix + "_XXXXXX")).string();
    path = ::mkdtemp(t.data());
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string File(const std::string& name) const { return (path / name).string(); }
};

}  // namespace pneuma_test
