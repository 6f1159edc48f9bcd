#include "pneuma/solvers/ddp/ddp_core.h"

#include "pneuma/solvers/ddp/ddp_kernel.h"

namespace pneuma {

// The shapes with a fixed-size instantiation; anything else runs on run-time
// sizes. The chamber block (x = [p, w], u = [u]) is every block of the hand;
// the antagonistic joint is x = [th, th_dot, p1, p2, w1, w2], u = [u1, u2].
template class DdpKernel<2, 1>;
template class DdpKernel<6, 2>;
template class DdpKernel<Eigen::Dynamic, Eigen::Dynamic>;

DdpCore::DdpCore() = default;
DdpCore::~DdpCore() = default;
DdpCore::DdpCore(DdpCore&&) noexcept = default;
DdpCore& DdpCore::operator=(DdpCore&&) noexcept = default;

void DdpCore::Setup(const Problem& p, int max_n, ControlLimits limits) {
  if (p.nx() == 2 && p.nu() == 1) impl_ = std::make_unique<DdpKernel<2, 1>>(p, max_n, limits);
  else if (p.nx() == 6 && p.nu() == 2) impl_ = std::make_unique<DdpKernel<6, 2>>(p, max_n, limits);
  else impl_ = std::make_unique<DdpKernel<Eigen::Dynamic, Eigen::Dynamic>>(p, max_n, limits);
}

void DdpCore::Run(const Problem& p, const Trajectory* warm_start, const SolverSettings& s, const DdpSettings& ds,
                  int max_iterations, double t_start, AugmentedLagrangian* al, SolveResult& r) {
  impl_->Run(p, warm_start, s, ds, max_iterations, t_start, al, r);
}

double DdpCore::cost() const { return impl_ ? impl_->cost() : 0.0; }
bool DdpCore::fixed_size() const { return impl_ && impl_->fixed_size(); }

}  // namespace pneuma
