#pragma once
// ipopt-dircol: direct collocation on the continuous form xc_dot = f(xc, u)
// (Dynamics::nxc / ContinuousIndex / Rate*), controls held per interval
// (zero-order hold, like F), interval k using p.View(k) at both ends.
//   z = [u_0, (xm_0), xc_1, u_1, (xm_1), xc_2, ..., u_{N-1}, (xm_{N-1}), xc_N]
//   (xm_k: Hermite-Simpson midpoint states; xc_0 comes from p.x0)
//   rows per interval k: defect (nxc), [HS: midpoint (nxc)], g(x_k, u_k) <= 0;
//   terminal rows last.
// The valve-memory states are not continuous: w_k = u_{k-1} (w_0 from x0) is
// substituted, so a node's full state is x_k = [xc_k, w_k = u_{k-1}] and the
// cost and constraint derivatives w.r.t. w flow into u_{k-1} by the chain rule.
#include <memory>
#include <string>
#include <vector>

#include "pneuma/solvers/ipopt/ipopt_backend.h"
#include "pneuma/solvers/ipopt/transcription.h"

namespace pneuma::ipopt {

enum class CollocationScheme { kTrapezoidal, kHermiteSimpson };

/// Classifies every state: role[i] = -1 when x_i is continuous, else the
/// command j with x_i[k+1] = u_j[k] (a valve memory). Probes F's Jacobian at
/// x0 with two commands. Returns why the problem cannot be collocated, or "".
std::string ClassifyStates(const Problem& p, std::vector<int>* role);

class CollocationTranscription final : public Transcription {
 public:
  CollocationTranscription(CollocationScheme scheme, std::vector<int> role);
  void Bounds(double* z_l, double* z_u, double* c_l, double* c_u) const override;
  void InitialPoint(const Trajectory* warm, double* z) override;
  void Extract(const double* z, Trajectory& traj) override;

 protected:
  void Layout() override;
  void NodeState(int k, const double* z, Eigen::VectorXd& x) const override;
  int UOffset(int k) const override { return k * stride_; }
  int PathRow(int k) const override { return k * rows_ + nxc_ + nm_; }
  int TerminalRow() const override { return N_ * rows_; }
  bool Defects(const double* z, double* c) override;
  bool WalkDefectJacobian(const double* z, TripletSink& sink) override;
  bool WalkDefectHessian(const double* z, const double* lambda, TripletSink& sink) override;

 private:
  int MidOffset(int k) const { return k * stride_ + nu_; }
  int XcOffset(int k) const { return k >= 1 ? (k - 1) * stride_ + nu_ + nm_ : -1; }
  int DefectRow(int k) const { return k * rows_; }
  /// xc at node k (k = 0: from x0) into xa_ or xb_.
  void NodeXc(int k, const double* z, Eigen::VectorXd& xc) const;
  void AddRateBlock(int xcol, int ucol, TripletSink& sink) const;
  bool HermiteSimpson() const { return scheme_ == CollocationScheme::kHermiteSimpson; }

  CollocationScheme scheme_;
  std::vector<int> role_;  // per state: -1 continuous, else its command
  std::vector<int> cidx_;  // continuous index -> state index
  int nxc_ = 0, nm_ = 0, stride_ = 0, rows_ = 0;
  Eigen::VectorXd xa_, xb_, xm_, fa_, fb_, fm_, wa_, wb_, wm_, xfull_, xnext_, u_;
  Eigen::MatrixXd fxa_, fua_, fxb_, fub_, fxm_, fum_, hr_;
};

/// ipopt-dircol's defaults: as IpoptOptions but mu_strategy monotone, which
/// converges where adaptive wanders on the chamber problems (docs/lab-notes.md).
IpoptOptions CollocationDefaultOptions();

class IpoptCollocation final : public IpoptBackend {
 public:
  explicit IpoptCollocation(SolverSettings s = {}, IpoptOptions o = CollocationDefaultOptions(),
                            CollocationScheme scheme = CollocationScheme::kHermiteSimpson)
      : IpoptBackend(s, std::move(o)), scheme_(scheme) {}
  std::string name() const override { return "ipopt-dircol"; }
  std::string DoExplainUnsupported(const Problem& p) const override;

 protected:
  std::unique_ptr<Solver> Clone() const override;
  std::unique_ptr<Transcription> MakeTranscription(const Problem& p) const override;
  std::string WhyNoExactHessian(const Problem& p) const override;
  bool SetBackendOption(const std::string& key, const std::string& value) override;
  void DescribeBackendSettings(std::map<std::string, std::string>& out) const override;

 private:
  CollocationScheme scheme_;
};

}  // namespace pneuma::ipopt
