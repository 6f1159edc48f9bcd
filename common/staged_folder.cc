#include "pneuma/common/staged_folder.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "pneuma/common/output_file.h"

namespace pneuma {
namespace fs = std::filesystem;

namespace {

void RemoveTree(const std::string& dir) {
  std::error_code ec;
  fs::remove_all(dir, ec);  // cleanup: errors ignored
}

std::string WithoutTrailingSlashes(std::string dir) {
  while (dir.size() > 1 && dir.back() == '/') dir.pop_back();
  return dir;
}

}  // namespace

StagedFolder::StagedFolder(std::string dir, std::vector<std::string> guarded_names, bool force)
    : dir_(WithoutTrailingSlashes(std::move(dir))), guarded_(std::move(guarded_names)), force_(force) {
  std::error_code ec;
  if (const fs::path parent = fs::path(dir_).parent_path(); !parent.empty()) fs::create_directories(parent, ec);
  existed_ = fs::is_directory(dir_, ec);
  staging_ = existed_ ? (fs::path(dir_) / fmt::format(".staging.tmp-{}", ::getpid())).string() : TempNameBeside(dir_);
  RemoveTree(staging_);
  if (!fs::create_directory(staging_, ec))
    throw std::runtime_error(fmt::format("{}: cannot create the staging folder {}: {}", dir_, staging_,
                                         ec ? ec.message() : "it exists"));
}

StagedFolder::~StagedFolder() {
  if (!staging_.empty()) RemoveTree(staging_);
}

void StagedFolder::Commit() {
  if (staging_.empty()) throw std::runtime_error(fmt::format("{}: already committed", dir_));
  if (!existed_) {
    if (::rename(staging_.c_str(), dir_.c_str()) != 0)
      throw std::runtime_error(fmt::format("{}: cannot move the folder into place: {}", dir_, std::strerror(errno)));
    staging_.clear();
    SyncParentFolder(dir_);
    return;
  }
  for (const auto& e : fs::directory_iterator(staging_)) {
    const std::string name = e.path().filename().string();
    const bool guarded = std::find(guarded_.begin(), guarded_.end(), name) != guarded_.end();
    MoveIntoPlace(e.path().string(), (fs::path(dir_) / name).string(), guarded ? force_ : true);
  }
  RemoveTree(staging_);
  staging_.clear();
}

}  // namespace pneuma
