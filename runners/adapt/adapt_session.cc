#include "pneuma/runners/adapt/adapt_session.h"

#include <fmt/format.h>

#include <stdexcept>

#include "pneuma/runners/adapt/adapt_log.h"

namespace pneuma {

AdaptSession::AdaptSession(MpcController& c, const ProblemConfig& config, const AdaptOptions& o)
    : controller_(c), o_(o) {
  if (const std::string why = c.AdaptRefusal(); !why.empty()) throw std::invalid_argument("--adapt: " + why);
  settings_.every_s = o.every_s;
  settings_.window_s = o.window_s;
  settings_.holdout_s = std::min(settings_.holdout_s, 0.25 * o.window_s);
  settings_.u_min = config.u_min;
  settings_.u_max = config.u_max;
  std::vector<ParametricParams> initial;
  for (int a = 0; a < c.n_act(); ++a) initial.push_back(c.PlanningConstants(a));
  channel_ = std::make_unique<AdaptationChannel>();
  adapter_ = std::make_unique<Adapter>(*channel_, std::move(initial), settings_);
  if (!o.log.empty()) {
    log_ = std::make_unique<AdaptLogWriter>(o.log, o.force);
    adapter_->OnDecision([log = log_.get()](const AdaptCandidate& row) { log->Append(row); });
  }
  c.AttachAdaptation(channel_.get());
}

AdaptSession::~AdaptSession() {
  adapter_->Stop();
  controller_.AttachAdaptation(nullptr);
}

nlohmann::json AdaptSession::SummaryJson() const {
  const AdaptCounts n = adapter_->counts();
  nlohmann::json j = {{"every_s", settings_.every_s},   {"window_s", settings_.window_s},
                      {"holdout_s", settings_.holdout_s}, {"margin", settings_.margin},
                      {"refits", n.refits},              {"swaps", n.swaps},
                      {"rejections", n.rejections},      {"reverts", n.reverts}, {"kept_after_worse_tracking", n.kept},
                      {"samples", n.samples},            {"samples_dropped", n.dropped},
                      {"planner_swaps_taken", controller_.constants_swaps()}};
  auto constants = [&](auto which) {
    nlohmann::json all = nlohmann::json::array();
    for (int a = 0; a < controller_.n_act(); ++a) {
      const ParametricParams& p = which(a);
      all.push_back({{"c2", p.c2}, {"c3", p.c3}, {"c4", p.c4}, {"c5", p.c5}, {"c6", p.c6}, {"c7", p.c7},
                     {"c8", p.c8}, {"c9", p.c9}, {"cg", p.cg}});
    }
    return all;
  };
  j["initial_constants"] = constants([&](int a) -> const ParametricParams& { return adapter_->initial(a); });
  j["final_constants"] = constants([&](int a) -> const ParametricParams& { return adapter_->current(a); });
  return j;
}

std::string AdaptSession::SummaryLine() const {
  const AdaptCounts n = adapter_->counts();
  return fmt::format("adapt: {} refits, {} swaps, {} rejections, {} reverts, {} swaps kept after worse tracking ({} "
                     "samples, {} dropped)",
                     n.refits, n.swaps, n.rejections, n.reverts, n.kept, n.samples, n.dropped);
}

void AdaptSession::CommitLog() {
  adapter_->Stop();  // no row may be appended while the file moves
  if (log_) log_->Commit();
}

}  // namespace pneuma
