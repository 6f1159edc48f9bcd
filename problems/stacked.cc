#include "pneuma/problems/stacked.h"

#include <fmt/format.h>

namespace pneuma {
namespace {

StageView BlockView(const StageView& s, const BlockLayout& L, size_t b) {
  StageView v = s;
  v.exo = s.exo ? s.exo + L.exo[b] : nullptr;
  v.ref = s.ref ? s.ref + L.ref[b] : nullptr;
  return v;
}

struct StackedData : DynamicsData {
  std::vector<std::unique_ptr<DynamicsData>> blocks;
};

class StackedDynamics final : public Dynamics {
 public:
  StackedDynamics(std::vector<std::shared_ptr<const Dynamics>> b, BlockLayout L) : b_(std::move(b)), L_(std::move(L)) {}
  int nx() const override { return L_.x.back(); }
  int nu() const override { return L_.u.back(); }
  int n_exo() const override { return L_.exo.back(); }
  bool StepDiffRollsOutLikeStep() const override {
    for (const auto& b : b_)
      if (!b->StepDiffRollsOutLikeStep()) return false;
    return true;
  }
  std::unique_ptr<DynamicsData> CreateData() const override {
    auto d = std::make_unique<StackedData>();
    for (auto& b : b_) d->blocks.push_back(b->CreateData());
    return d;
  }
  void Step(const StageView& s, ConstVec x, ConstVec u, Vec xn, DynamicsData& d) const override {
    auto& sd = static_cast<StackedData&>(d);
    for (size_t b = 0; b < b_.size(); ++b) {
      const int nx = L_.x[b + 1] - L_.x[b], nu = L_.u[b + 1] - L_.u[b];
      b_[b]->Step(BlockView(s, L_, b), x.segment(L_.x[b], nx), u.segment(L_.u[b], nu), xn.segment(L_.x[b], nx),
                  *sd.blocks[b]);
    }
  }
  void StepDiff(const StageView& s, ConstVec x, ConstVec u, Vec xn, Mat fx, Mat fu, DynamicsData& d) const override {
    auto& sd = static_cast<StackedData&>(d);
    fx.setZero();
    fu.setZero();
    for (size_t b = 0; b < b_.size(); ++b) {
      const int nx = L_.x[b + 1] - L_.x[b], nu = L_.u[b + 1] - L_.u[b];
      b_[b]->StepDiff(BlockView(s, L_, b), x.segment(L_.x[b], nx), u.segment(L_.u[b], nu), xn.segment(L_.x[b], nx),
                      fx.block(L_.x[b], L_.x[b], nx, nx), fu.block(L_.x[b], L_.u[b], nx, nu), *sd.blocks[b]);
    }
  }
  bool HasStepHessian() const override {
    for (auto& b : b_)
      if (!b->HasStepHessian()) return false;
    return true;
  }
  void StepHessian(const StageView& s, ConstVec x, ConstVec u, ConstVec lambda, Mat H, DynamicsData& d) const override {
    // Blocks are independent: H is block diagonal in the (x_b, u_b) pairs.
    auto& sd = static_cast<StackedData&>(d);
    H.setZero();
    const int NX = nx();
    for (size_t b = 0; b < b_.size(); ++b) {
      const int nx = L_.x[b + 1] - L_.x[b], nu = L_.u[b + 1] - L_.u[b];
      Eigen::MatrixXd hb(nx + nu, nx + nu);  // cold path (Ipopt): allocation allowed
      b_[b]->StepHessian(BlockView(s, L_, b), x.segment(L_.x[b], nx), u.segment(L_.u[b], nu),
                         lambda.segment(L_.x[b], nx), hb, *sd.blocks[b]);
      const int xo = L_.x[b], uo = NX + L_.u[b];
      H.block(xo, xo, nx, nx) = hb.topLeftCorner(nx, nx);
      H.block(xo, uo, nx, nu) = hb.topRightCorner(nx, nu);
      H.block(uo, xo, nu, nx) = hb.bottomLeftCorner(nu, nx);
      H.block(uo, uo, nu, nu) = hb.bottomRightCorner(nu, nu);
    }
  }

 private:
  std::vector<std::shared_ptr<const Dynamics>> b_;
  BlockLayout L_;
};

class StackedCost final : public Cost {
 public:
  StackedCost(std::vector<std::shared_ptr<const Cost>> b, BlockLayout L) : b_(std::move(b)), L_(std::move(L)) {}
  int n_ref() const override { return L_.ref.back(); }
  double Stage(const StageView& s, ConstVec x, ConstVec u) const override {
    double J = 0;
    for (size_t b = 0; b < b_.size(); ++b)
      J += b_[b]->Stage(BlockView(s, L_, b), x.segment(L_.x[b], L_.x[b + 1] - L_.x[b]),
                        u.segment(L_.u[b], L_.u[b + 1] - L_.u[b]));
    return J;
  }
  using Cost::StageDiff;
  double StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec lx, Vec lu, Mat lxx, Mat lux,
                   Mat luu) const override {
    // The block costs fill slices of the dense derivatives; cross terms are zero.
    double J = 0;
    lxx.setZero();
    lux.setZero();
    luu.setZero();
    for (size_t b = 0; b < b_.size(); ++b) {
      const int xo = L_.x[b], uo = L_.u[b], nx = L_.x[b + 1] - xo, nu = L_.u[b + 1] - uo;
      J += b_[b]->StageDiff(BlockView(s, L_, b), x.segment(xo, nx), u.segment(uo, nu), lx.segment(xo, nx),
                            lu.segment(uo, nu), lxx.block(xo, xo, nx, nx), lux.block(uo, xo, nu, nx),
                            luu.block(uo, uo, nu, nu));
    }
    return J;
  }
  double Terminal(const StageView& s, ConstVec x) const override {
    double J = 0;
    for (size_t b = 0; b < b_.size(); ++b)
      J += b_[b]->Terminal(BlockView(s, L_, b), x.segment(L_.x[b], L_.x[b + 1] - L_.x[b]));
    return J;
  }
  double TerminalDiff(const StageView& s, ConstVec x, Vec lx, Mat lxx) const override {
    double J = 0;
    lxx.setZero();
    for (size_t b = 0; b < b_.size(); ++b) {
      const int nx = L_.x[b + 1] - L_.x[b];
      J += b_[b]->TerminalDiff(BlockView(s, L_, b), x.segment(L_.x[b], nx), lx.segment(L_.x[b], nx),
                               lxx.block(L_.x[b], L_.x[b], nx, nx));
    }
    return J;
  }

 private:
  std::vector<std::shared_ptr<const Cost>> b_;
  BlockLayout L_;
};

class SlicedConstraint final : public PathConstraint {
 public:
  SlicedConstraint(std::shared_ptr<const PathConstraint> c, int b, BlockLayout L) : c_(std::move(c)), b_(b), L_(std::move(L)) {}
  std::string name() const override { return fmt::format("{}[block {}]", c_->name(), b_); }
  int n_stage() const override { return c_->n_stage(); }
  int n_terminal() const override { return c_->n_terminal(); }
  bool IsLinear() const override { return c_->IsLinear(); }
  void Stage(const StageView& s, ConstVec x, ConstVec u, Vec g) const override {
    c_->Stage(BlockView(s, L_, b_), x.segment(L_.x[b_], nxb()), u.segment(L_.u[b_], nub()), g);
  }
  void StageDiff(const StageView& s, ConstVec x, ConstVec u, Vec g, Mat gx, Mat gu) const override {
    gx.setZero();
    gu.setZero();
    c_->StageDiff(BlockView(s, L_, b_), x.segment(L_.x[b_], nxb()), u.segment(L_.u[b_], nub()), g,
                  gx.middleCols(L_.x[b_], nxb()), gu.middleCols(L_.u[b_], nub()));
  }
  void Terminal(const StageView& s, ConstVec x, Vec g) const override {
    c_->Terminal(BlockView(s, L_, b_), x.segment(L_.x[b_], nxb()), g);
  }
  void TerminalDiff(const StageView& s, ConstVec x, Vec g, Mat gx) const override {
    gx.setZero();
    c_->TerminalDiff(BlockView(s, L_, b_), x.segment(L_.x[b_], nxb()), g, gx.middleCols(L_.x[b_], nxb()));
  }

 private:
  int nxb() const { return L_.x[b_ + 1] - L_.x[b_]; }
  int nub() const { return L_.u[b_ + 1] - L_.u[b_]; }
  std::shared_ptr<const PathConstraint> c_;
  int b_;
  BlockLayout L_;
};

}  // namespace

std::shared_ptr<const Dynamics> StackDynamics(std::vector<std::shared_ptr<const Dynamics>> blocks, BlockLayout layout) {
  return std::make_shared<StackedDynamics>(std::move(blocks), std::move(layout));
}
std::shared_ptr<const Cost> StackCosts(std::vector<std::shared_ptr<const Cost>> blocks, BlockLayout layout) {
  return std::make_shared<StackedCost>(std::move(blocks), std::move(layout));
}
std::shared_ptr<const PathConstraint> SliceConstraint(std::shared_ptr<const PathConstraint> c, int block,
                                                      BlockLayout layout) {
  return std::make_shared<SlicedConstraint>(std::move(c), block, std::move(layout));
}

}  // namespace pneuma
