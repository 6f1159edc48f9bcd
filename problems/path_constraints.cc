#include "pneuma/problems/path_constraints.h"

#include <fmt/format.h>

namespace pneuma {
namespace {

class PressureCeiling final : public PathConstraint {
 public:
  PressureCeiling(std::vector<int> idx, double p_max) : idx_(std::move(idx)), p_max_(p_max) {}
  std::string name() const override { return fmt::format("pressure_ceiling(p <= {} MPa)", p_max_); }
  int n_stage() const override { return static_cast<int>(idx_.size()); }
  int n_terminal() const override { return static_cast<int>(idx_.size()); }
  void Stage(const StageView& s, ConstVec x, ConstVec, Vec g) const override { Terminal(s, x, g); }
  void StageDiff(const StageView& s, ConstVec x, ConstVec, Vec g, Mat gx, Mat gu) const override {
    TerminalDiff(s, x, g, gx);
    gu.setZero();
  }
  void Terminal(const StageView&, ConstVec x, Vec g) const override {
    for (size_t i = 0; i < idx_.size(); ++i) g[i] = x[idx_[i]] - p_max_;
  }
  void TerminalDiff(const StageView& s, ConstVec x, Vec g, Mat gx) const override {
    Terminal(s, x, g);
    gx.setZero();
    for (size_t i = 0; i < idx_.size(); ++i) gx(i, idx_[i]) = 1.0;
  }

 private:
  std::vector<int> idx_;
  double p_max_;
};

// Rows 2j and 2j+1: (u - w) - du <= 0 and (w - u) - du <= 0.
class RateLimit final : public PathConstraint {
 public:
  RateLimit(std::vector<int> u, std::vector<int> w, double du) : u_(std::move(u)), w_(std::move(w)), du_(du) {}
  std::string name() const override { return fmt::format("rate_limit(|u - w| <= {} V)", du_); }
  int n_stage() const override { return 2 * static_cast<int>(u_.size()); }
  void Stage(const StageView&, ConstVec x, ConstVec u, Vec g) const override {
    for (size_t j = 0; j < u_.size(); ++j) {
      const double d = u[u_[j]] - x[w_[j]];
      g[2 * j] = d - du_;
      g[2 * j + 1] = -d - du_;
    }
  }
  void StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec g, Mat gx, Mat gu) const override {
    Stage(s, x, u, g);
    gx.setZero();
    gu.setZero();
    for (size_t j = 0; j < u_.size(); ++j) {
      gu(2 * j, u_[j]) = 1;
      gx(2 * j, w_[j]) = -1;
      gu(2 * j + 1, u_[j]) = -1;
      gx(2 * j + 1, w_[j]) = 1;
    }
  }

 private:
  std::vector<int> u_, w_;
  double du_;
};

}  // namespace

std::shared_ptr<const PathConstraint> MakePressureCeiling(std::vector<int> pressure_index, double p_max_mpa) {
  return std::make_shared<PressureCeiling>(std::move(pressure_index), p_max_mpa);
}
std::shared_ptr<const PathConstraint> MakeRateLimit(std::vector<int> u_index, std::vector<int> w_index,
                                                    double du_max) {
  return std::make_shared<RateLimit>(std::move(u_index), std::move(w_index), du_max);
}

}  // namespace pneuma
