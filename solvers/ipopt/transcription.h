#pragma once
// A transcription of the optimal-control problem into the NLP that Ipopt solves,
//   min f(z)  s.t.  c_l <= c(z) <= c_u,  z_l <= z <= z_u,
// with exact sparse first and second derivatives. No Ipopt types here: the
// TNLP adapter (tnlp_adapter.h) forwards Ipopt's callbacks to this class.
//
// Shared by both transcriptions: the stage/terminal cost and the path
// constraints, evaluated at "nodes". A node k has a full state x_k and a
// control u_k assembled from z by NodeState()/UOffset(), and a column map
// from the local vector [x (nx); u (nu)] to the columns of z (-1 where the
// entry is fixed data, e.g. x_0). Derivatives then flow into z by that map
// (the chain rule of a selection), so the costs stay model-agnostic.
// The dynamics part (defects) is the derived class's.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "pneuma/problems/ocp.h"
#include "pneuma/solvers/ipopt/triplet_sink.h"

namespace pneuma::ipopt {

/// Ipopt treats bounds with |b| >= 1e19 as absent.
constexpr double kNoBound = 2e19;

class Transcription {
 public:
  virtual ~Transcription() = default;

  /// Sizes every workspace and builds the Jacobian (and, with exact_hessian,
  /// the lower-triangle Hessian) structure for problems shaped like p. Cold
  /// path: allocates (vectors, the sparsity tables, the dynamics data).
  void Bind(const Problem& p, bool exact_hessian);
  /// True when the last Bind was for a problem of p's shape (N, nx, nu, rows).
  bool BoundTo(const Problem& p, bool exact_hessian) const;
  /// Points evaluations at p (same shape as bound); called by every solve.
  void Attach(const Problem& p) { p_ = &p; }

  int n() const { return n_; }
  int m() const { return m_; }
  const TripletSink& jacobian() const { return jac_; }
  const TripletSink& hessian() const { return hess_; }

  virtual void Bounds(double* z_l, double* z_u, double* c_l, double* c_u) const = 0;
  /// From warm (its us, and its xs where sized), else u = 0 projected onto the
  /// bounds with states by rollout through F.
  virtual void InitialPoint(const Trajectory* warm, double* z) = 0;
  /// Writes us (projected onto the bounds: Ipopt may stop inside its bound
  /// relaxation of ~1e-8) and the transcription's node states into traj.
  virtual void Extract(const double* z, Trajectory& traj) = 0;

  // Evaluations; each returns false when a value is not finite.
  bool Objective(const double* z, double& f);
  bool Gradient(const double* z, double* grad);
  bool Constraints(const double* z, double* c);
  bool Jacobian(const double* z, double* values);
  bool Hessian(const double* z, double obj_factor, const double* lambda, double* values);

 protected:
  /// Sets n_, m_, node_cols_ and the derived workspaces for *p_ (nx_, nu_, N_,
  /// ng_, nt_ and local_block_ are set before).
  virtual void Layout() = 0;
  /// Full state of node k (0..N) from z.
  virtual void NodeState(int k, const double* z, Eigen::VectorXd& x) const = 0;
  /// Offset of u_k in z.
  virtual int UOffset(int k) const = 0;
  /// First row of the path constraints of node k < N, and of the terminal rows.
  virtual int PathRow(int k) const = 0;
  virtual int TerminalRow() const = 0;
  /// The dynamics: defect rows, their Jacobian and their Hessian terms. Walks
  /// evaluate models only when sink.numeric() (z and lambda are null otherwise).
  virtual bool Defects(const double* z, double* c) = 0;
  virtual bool WalkDefectJacobian(const double* z, TripletSink& sink) = 0;
  virtual bool WalkDefectHessian(const double* z, const double* lambda, TripletSink& sink) = 0;

  const int* NodeCols(int k) const { return node_cols_.data() + static_cast<size_t>(k) * (nx_ + nu_); }
  /// Same block of a separable problem (always true otherwise): local [x; u] indices.
  bool Coupled(int a, int b) const { return local_block_[a] == local_block_[b]; }
  void Project(Eigen::Ref<Eigen::VectorXd> u) const;

  const Problem* p_ = nullptr;
  int n_ = 0, m_ = 0;
  int N_ = 0, nx_ = 0, nu_ = 0;
  int ng_ = 0, nt_ = 0;               ///< path-constraint rows per stage node / at the terminal node
  std::vector<int> node_cols_;        ///< (N+1) x (nx+nu) column map
  std::vector<int> local_block_;      ///< block id of each local [x; u] entry
  std::unique_ptr<DynamicsData> data_;

 private:
  bool WalkPathJacobian(const double* z, TripletSink& sink);
  bool WalkCostHessian(const double* z, double obj_factor, TripletSink& sink);

  TripletSink jac_, hess_;
  int bound_rows_ = -1;
  bool bound_exact_ = false;
  // Node workspaces.
  Eigen::VectorXd x_, g_;
  Eigen::MatrixXd gx_, gu_, h_;
  CostDerivatives cd_;
};

}  // namespace pneuma::ipopt
