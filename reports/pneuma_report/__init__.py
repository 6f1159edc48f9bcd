"""Pneuma result reports: read JSONL result files, write tables and figures.

Modules, one job each:
  load          read and de-duplicate result lines (torn lines are skipped)
  values        small numeric helpers shared by the others
  table         per-problem comparison rows (fine status, violation), best J, winners (rule best-cost)
  closedloop    closed-loop runs: metrics table and tracking / command / timing figures
  plotting      matplotlib (Agg) setup, colours, file names
  convergence   J - J_best and constraint violation against iteration and wall time
  trajectories  p / pdes (kPa) and u (V) against time
  sweeps        figures along the grid's own axes, and Pareto plots
  markdown      report.md
  html          index.html (self-contained: inline CSS, an inline table-sorting script)
  report        the pipeline: load -> summarize -> draw -> write
"""
