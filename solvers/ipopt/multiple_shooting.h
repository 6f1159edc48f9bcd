#pragma once
// ipopt-ms: multiple shooting on the discrete map F.
//   z = [u_0, x_1, u_1, x_2, ..., u_{N-1}, x_N]   (x_0 = p.x0 is data)
//   rows per stage k: x_{k+1} - F(x_k, u_k) = 0 (nx), then g(x_k, u_k) <= 0;
//   terminal rows g_N(x_N) <= 0 last. Bounds on u are variable bounds.
// Exact Hessian: cost Hessians plus -lambda_k^T d2F(x_k, u_k) per stage
// (Dynamics::StepHessian), dense (nx+nu) blocks per stage, block diagonal
// over the blocks of a separable (stacked) problem.
#include <memory>

#include "pneuma/solvers/ipopt/ipopt_backend.h"
#include "pneuma/solvers/ipopt/transcription.h"

namespace pneuma::ipopt {

class ShootingTranscription final : public Transcription {
 public:
  void Bounds(double* z_l, double* z_u, double* c_l, double* c_u) const override;
  void InitialPoint(const Trajectory* warm, double* z) override;
  void Extract(const double* z, Trajectory& traj) override;

 protected:
  void Layout() override;
  void NodeState(int k, const double* z, Eigen::VectorXd& x) const override;
  int UOffset(int k) const override { return k * (nx_ + nu_); }
  int PathRow(int k) const override { return k * (nx_ + ng_) + nx_; }
  int TerminalRow() const override { return N_ * (nx_ + ng_); }
  bool Defects(const double* z, double* c) override;
  bool WalkDefectJacobian(const double* z, TripletSink& sink) override;
  bool WalkDefectHessian(const double* z, const double* lambda, TripletSink& sink) override;

 private:
  int XOffset(int k) const { return (k - 1) * (nx_ + nu_) + nu_; }  // k >= 1
  int DefectRow(int k) const { return k * (nx_ + ng_); }

  Eigen::VectorXd xk_, xn_, u_;
  Eigen::MatrixXd fx_, fu_, h_;
};

class IpoptMultipleShooting final : public IpoptBackend {
 public:
  explicit IpoptMultipleShooting(SolverSettings s = {}, IpoptOptions o = {}) : IpoptBackend(s, std::move(o)) {}
  std::string name() const override { return "ipopt-ms"; }

 protected:
  std::unique_ptr<Solver> Clone() const override;
  std::unique_ptr<Transcription> MakeTranscription(const Problem& p) const override;
  std::string WhyNoExactHessian(const Problem& p) const override;
};

}  // namespace pneuma::ipopt
