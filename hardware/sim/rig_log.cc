#include "pneuma/hardware/sim/rig_log.h"

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include "pneuma/common/clock.h"

namespace pneuma {
namespace {

constexpr std::int64_t kFlushPeriodNs = 1000000000;  // what `tail -f` lags behind by, at most

// Appends x as the shortest decimal that reads back exactly.
char* Put(char* p, char* end, double x) {
  const auto r = std::to_chars(p, end, x);
  return r.ec == std::errc() ? r.ptr : p;
}

}  // namespace

std::string RigLog::FileName(int i) {
  char name[32];
  std::snprintf(name, sizeof name, "actuator_%02d.csv", i);
  return name;
}

RigLog::RigLog(const std::string& dir, int n_act, bool force) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw std::runtime_error("rig log: cannot create directory '" + dir + "': " + ec.message());
  files_.reserve(n_act);
  for (int i = 0; i < n_act; ++i) {
    files_.push_back(
        std::make_unique<OutputFile>((fs::path(dir) / FileName(i)).string(), force, WhileWriting::kTailable));
    files_.back()->Write(std::string(kHeader) + "\n");
  }
}

RigLog::~RigLog() = default;

bool RigLog::Append(double t_s, const double* u, const RigSensors& s) {
  bool ok = true;
  char line[256];
  char* const end = line + sizeof line;
  for (std::size_t i = 0; i < files_.size(); ++i) {
    char* p = line;
    p = Put(p, end, t_s);
    *p++ = ',';
    p = Put(p, end, u[i]);
    *p++ = ',';
    p = Put(p, end, s.p[i]);
    *p++ = ',';
    p = Put(p, end, s.v[i]);
    *p++ = ',';
    p = Put(p, end, s.v_dot[i]);
    *p++ = ',';
    p = Put(p, end, s.p_c);
    *p++ = ',';
    p = Put(p, end, s.p_r);
    *p++ = '\n';
    if (!files_[i]->TryWrite(line, static_cast<std::size_t>(p - line))) ok = false;
  }
  if (const std::int64_t now = MonoNs(); now - last_flush_ns_ >= kFlushPeriodNs) {
    last_flush_ns_ = now;
    for (auto& f : files_)
      if (!f->Flush()) ok = false;
  }
  ++rows_;
  if (!ok) ++write_errors_;
  return ok;
}

void RigLog::Commit() {
  std::vector<OutputFile*> all;
  for (auto& f : files_) all.push_back(f.get());
  CommitTogether(all);  // every actuator's file appears, or none
}

}  // namespace pneuma
