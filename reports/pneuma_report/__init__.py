"""Pneuma result reports: read JSONL result files, write tables and figures.

Modules, one job each:
  load          read and de-duplicate result lines (torn lines are skipped)
  values        small numeric helpers shared by the others
  table         per-problem comparison rows, best J, winners (rule best-cost)
  plotting      matplotlib (Agg) setup, colours, file names
  convergence   J - J_best against iteration and wall time
  trajectories  p / pdes (kPa) and u (V) against time
  sweeps        heat maps over horizon.N x horizon.dt and Pareto plots
  markdown      report.md
  html          index.html (self-contained: inline CSS, no JS)
  report        the pipeline: load -> summarize -> draw -> write
"""
