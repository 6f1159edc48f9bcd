#pragma once
// iLQG and box-DDP: the same DDP iteration with a different treatment of
// the control bounds (see ddp_core.h).
#include <memory>

#include "pneuma/solvers/ddp/ddp_core.h"
#include "pneuma/solvers/solver.h"

namespace pneuma {

class DdpSolver : public Solver {
 public:
  DdpSolver(std::string name, ControlLimits limits, SolverSettings s = {}, DdpSettings ds = {});
  std::string name() const override { return name_; }
  std::string DoExplainUnsupported(const Problem& p) const override;
  const DdpSettings& ddp_settings() const { return ddp_; }

 protected:
  void DoSetup(const Problem& p, int max_horizon) override;
  void DoSolve(const Problem& p, const Trajectory* warm_start, SolveResult& r) override;
  std::unique_ptr<Solver> Clone() const override;
  bool SetBackendOption(const std::string& key, const std::string& value) override;
  void DescribeBackendSettings(std::map<std::string, std::string>& out) const override;

 private:
  std::string name_;
  ControlLimits limits_;
  DdpSettings ddp_;
  DdpCore core_;
};

std::unique_ptr<Solver> MakeIlqg();
std::unique_ptr<Solver> MakeBoxDdp();

}  // namespace pneuma
