#!/usr/bin/python3
"""End-to-end test of reports/make_report.py.

usage: /usr/bin/python3 tests/reports/test_report.py [REAL_RESULTS.jsonl] [--keep]

Without an argument: writes a small synthetic results set (two problems, three
solvers with traces and repeats, a failed line, a torn last line, a duplicate
key in a second file, closed- and open-loop sweep lines over N x dt), runs the
report on it and checks the outputs; then an edge case (many channels, no
trace, a winner.json, stale figures in a reused folder) and the error exits.
With REAL_RESULTS.jsonl (e.g. written by `pneuma compare`): the same output
checks on that file instead. Prints 'N passed, M failed'; exit 0 iff M == 0.
"""
import json
import math
import os
import random
import re
import shutil
import struct
import subprocess
import sys
import tempfile
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
MAKE_REPORT = os.path.normpath(os.path.join(HERE, "..", "..", "reports", "make_report.py"))
PYTHON = "/usr/bin/python3" if os.path.exists("/usr/bin/python3") else sys.executable
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


# ----------------------------------------------------------------- harness

class Checks:
    def __init__(self):
        self.passed = 0
        self.failed = 0

    def check(self, name, fn):
        try:
            fn()
        except Exception as e:  # a failed check reports and the run goes on
            self.failed += 1
            print(f"FAIL {name}: {e.__class__.__name__}: {e}")
        else:
            self.passed += 1
            print(f"ok   {name}")


def expect(cond, text):
    if not cond:
        raise AssertionError(text)


def run_report(inputs, out_dir):
    cmd = [PYTHON, MAKE_REPORT, *inputs, "--out", out_dir]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600)


# ----------------------------------------------------------------- synthetic data

def _settings(solver):
    base = {"max_iterations": "200", "tolerance": "1e-09", "gradient_tolerance": "1e-07", "threads": "1"}
    if solver == "alddp":
        base.update({"rho_init": "10", "violation_tolerance": "1e-06"})
    return base


def _trace(j_final, j0, iterations, ms_per_iter, rate, rng):
    out, j_prev, t = [], j0, 0.0
    for i in range(1, iterations + 1):
        j = j_final + (j0 - j_final) * rate ** i
        t += ms_per_iter * 1e-3 * (1.0 + 0.1 * rng.random())
        out.append({"iteration": i, "cost": j, "expected_reduction": 1.02 * (j_prev - j),
                    "actual_reduction": j_prev - j, "step": 1.0 if i > 1 else 0.5,
                    "regularization": 0.0 if i > 2 else 1e-6, "max_violation": 0.0, "wall_time_s": t})
        j_prev = j
    return out


def _chamber_trajectories(N, dt, lag, rng):
    t = [k * dt for k in range(N + 1)]
    pdes = [350.0 + 150.0 * math.sin(2 * math.pi * 2.0 * tk) for tk in t]
    p, u = [101.325], []
    for k in range(N):
        uk = max(-2.0, min(2.0, 0.012 * (pdes[k + 1] - p[k]) + 0.01 * rng.gauss(0, 1)))
        u.append(uk)
        p.append(p[k] + lag * (pdes[k + 1] - p[k]))
    return u, p, pdes


def _joint_trajectories(N, dt, rng):
    u, p, pdes = [], [[101.325, 101.325]], []
    for k in range(N):
        tk = k * dt
        u.append([1.5 * math.exp(-tk / 0.02) * math.cos(40 * tk), -0.2 * math.exp(-tk / 0.05)])
    for k in range(N):
        a, b = p[k]
        p.append([a + 0.3 * (140 + 150 * math.exp(-k * dt / 0.02) - a), b + 0.2 * (110 + 5 * k * dt - b)])
    pdes = [[None, None] for _ in range(N + 1)]
    return u, p, pdes


def _line(problem, solver, status, cost, iterations, solve_ms, trace, N, dt, nx, nu, u, p, pdes, key, repeat,
          entry_index, message="relative cost change below tolerance"):
    return {"solver": solver, "problem": problem, "status": status,
            "status_detail": {"converged": "converged", "max_iterations": "max_iterations"}.get(status, status),
            "message": message, "cost": cost, "objective": cost, "iterations": iterations,
            "solve_time_s": solve_ms * 1e-3, "time_per_iteration_s": solve_ms * 1e-3 / max(iterations, 1),
            "max_constraint_violation": 0.0, "primal_infeasibility": 0.0, "dual_infeasibility": 1e-9,
            "timings": {"setup_s": 0.002, "solve_s": solve_ms * 1e-3, "model_s": 0.4 * solve_ms * 1e-3,
                        "linear_algebra_s": 0.3 * solve_ms * 1e-3},
            "N": N, "dt": dt, "nx": nx, "nu": nu, "settings": _settings(solver), "trace": trace,
            "u": u, "p": p, "pdes": pdes, "key": key, "repeat": repeat, "entry_index": entry_index,
            "study": {"name": "synthetic-compare", "hash": "c0ffee12", "n_entries": 6}, "problem_hash": "ab12",
            "git_revision": "0123abcd", "machine": {"cpu": "Synthetic CPU @ 3.0GHz", "cores": 8},
            "date": "2024-12-14T15:30:00Z"}


def synthetic_lines():
    """(compare and sweep lines, expected winners {problem: solver})."""
    rng = random.Random(20241214)
    lines, entry = [], 0
    N, dt = 100, 0.005
    # chamber-sine: three converged solvers, costs tied within 1e-6 relative -> the fastest median wins (ilqg).
    chamber = [("ilqg", 0.06319083379460128, 4, 1.2, 0.01, 0.55),
               ("boxddp", 0.06319083379015888, 9, 2.5, 0.1, 0.6),
               ("alddp", 0.06319083379015888, 9, 3.1, 0.1, 0.6)]
    for solver, cost, iters, ms, rate, lag in chamber:
        u, p, pdes = _chamber_trajectories(N, dt, lag, rng)
        for rep in range(3):
            solve_ms = ms * (1.0 + 0.05 * rep)
            lines.append(_line("chamber-sine", solver, "converged", cost, iters, solve_ms,
                               _trace(cost, 3.57, iters, solve_ms / iters, rate, rng), N, dt, 2, 1, u, p, pdes,
                               f"synthetic-compare/{entry}/r{rep}", rep, entry))
        entry += 1
    # joint-1dof: ilqg hits max_iterations with a lower J (not eligible), boxddp converges, alddp fails.
    u, p, pdes = _joint_trajectories(N, dt, rng)
    for rep in range(2):
        lines.append(_line("joint-1dof", "ilqg", "max_iterations", 0.0100, 200, 190.0 + rep, _trace(
            0.0100, 17.4, 200, 0.95, 0.9, rng), N, dt, 6, 2, u, p, pdes, f"synthetic-compare/{entry}/r{rep}", rep,
            entry, message="maximum number of iterations reached"))
    entry += 1
    for rep in range(2):
        lines.append(_line("joint-1dof", "boxddp", "converged", 0.010205128641977144, 45, 50.6 + rep,
                           _trace(0.010205128641977144, 17.4, 45, 1.1, 0.6, rng), N, dt, 6, 2, u, p, pdes,
                           f"synthetic-compare/{entry}/r{rep}", rep, entry))
    entry += 1
    # The failed line, in the shape of FailedResultJson (no N, dt, timings...).
    lines.append({"solver": "alddp", "problem": "joint-1dof", "status": "error", "status_detail": "backend_failure",
                  "message": "Setup failed: augmented Lagrangian needs at least one constraint", "cost": None,
                  "iterations": 0, "solve_time_s": 0.0, "time_per_iteration_s": 0.0,
                  "max_constraint_violation": None, "trace": [], "u": [], "p": [], "pdes": [],
                  "key": f"synthetic-compare/{entry}/r0", "repeat": 0, "entry_index": entry})
    entry += 1
    # Sweeps: closed loop on the simulated rig, N x dt grid, two solvers; one cell without metrics.
    for solver, slow in (("boxddp", 1.0), ("ilqg", 0.6)):
        for Ns in (25, 50, 100):
            for dts in (0.0025, 0.005, 0.01):
                horizon = Ns * dts
                rmse = 4.0 + 30.0 * math.exp(-horizon / 0.08) + 2.0 * (dts / 0.01) ** 2 + (1.5 if solver == "ilqg" else 0)
                p50 = slow * (0.03 * Ns + 0.2)
                metrics = {"rmse_kPa": rmse, "max_error_kPa": 3.1 * rmse, "command_total_variation": 12.0 / dts,
                           "valve_range_fraction": 0.4, "compute_ms_p50": p50, "compute_ms_p99": 1.8 * p50,
                           "compute_ms_max": 2.5 * p50, "deadline_misses": 0 if p50 < 2 else 3}
                status = "converged"
                if solver == "ilqg" and Ns == 100 and dts == 0.01:
                    metrics, status = None, "diverged"
                rec = {"solver": solver, "problem": "chamber-sine", "status": status, "status_detail": status,
                       "message": "", "cost": None, "iterations": 3, "solve_time_s": p50 * 1e-3 * 200,
                       "time_per_iteration_s": p50 * 1e-3 / 3, "N": Ns, "dt": dts, "nx": 2, "nu": 1,
                       "settings": _settings(solver), "trace": [], "u": [], "p": [], "pdes": [],
                       "key": f"synthetic-sweep/{solver}/{Ns}/{dts}", "repeat": 0, "entry_index": entry,
                       "study": {"name": "synthetic-sweep", "hash": "beef0042", "n_entries": 22},
                       "mode": "closed_loop", "plant": "simulated_rig",
                       "grid": {"horizon.N": Ns, "horizon.dt": dts}}
                if metrics is not None:
                    rec["metrics"] = metrics
                lines.append(rec)
                entry += 1
    # Open-loop sweep: J against N x dt, solve time only.
    for Ns in (50, 100):
        for dts in (0.005, 0.01):
            cost = 0.063 * (100 * 0.005) / (Ns * dts) + 0.001 * Ns
            lines.append({"solver": "boxddp", "problem": "chamber-sine", "status": "converged",
                          "status_detail": "converged", "message": "", "cost": cost, "iterations": 9,
                          "solve_time_s": 0.025e-3 * Ns * 9, "time_per_iteration_s": 0.025e-3 * Ns, "N": Ns,
                          "dt": dts, "nx": 2, "nu": 1, "settings": _settings("boxddp"), "trace": [], "u": [],
                          "p": [], "pdes": [], "key": f"synthetic-sweep-ol/{Ns}/{dts}", "repeat": 0,
                          "entry_index": entry, "mode": "open_loop", "plant": "planning_model",
                          "grid": {"horizon.N": Ns, "horizon.dt": dts}})
            entry += 1
    return lines, {"chamber-sine": "ilqg", "joint-1dof": "boxddp"}


SYNTHETIC_FIGURES = ["convergence_chamber-sine.png", "convergence_joint-1dof.png", "trajectories_chamber-sine.png",
                     "trajectories_joint-1dof.png", "sweep_chamber-sine_boxddp_closed_loop_simulated_rig.png",
                     "sweep_chamber-sine_ilqg_closed_loop_simulated_rig.png",
                     "sweep_chamber-sine_boxddp_open_loop_planning_model.png",
                     "pareto_chamber-sine_closed_loop_simulated_rig.png",
                     "pareto_chamber-sine_open_loop_planning_model.png"]


def write_synthetic(tmp):
    lines, winners = synthetic_lines()
    main = os.path.join(tmp, "results.jsonl")
    with open(main, "w") as f:
        for rec in lines:
            f.write(json.dumps(rec) + "\n")
        f.write('{"solver": "boxddp", "problem": "chamber-sine", "status": "conv')  # torn by a crash
    torn_line = len(lines) + 1
    more = os.path.join(tmp, "more.jsonl")
    dup = dict(next(r for r in lines if r.get("key") == "synthetic-compare/1/r1"))
    dup["solve_time_s"] = 9.99  # a duplicate key: must be ignored (its 9990 ms must not show)
    with open(more, "w") as f:
        f.write(json.dumps(dup) + "\n")
    return main, more, torn_line, winners


# ----------------------------------------------------------------- independent expectations

def parse_file(path):
    """(records, unparsable line numbers), the way the spec describes the format."""
    recs, bad = [], []
    with open(path, encoding="utf-8", errors="replace") as f:
        for n, text in enumerate(f.read().split("\n"), start=1):
            if not text.strip():
                continue
            try:
                rec = json.loads(text)
            except ValueError:
                bad.append(n)
                continue
            if isinstance(rec, dict) and "problem" in rec and "solver" in rec:
                recs.append(rec)
            else:
                bad.append(n)
    return recs, bad


def dedup(recs):
    seen, out = set(), []
    for r in recs:
        k = r.get("key")
        if k is not None:
            k = json.dumps(k, sort_keys=True)
            if k in seen:
                continue
            seen.add(k)
        out.append(r)
    return out


def _fin(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def expected_groups_and_winners(recs):
    """{problem: [solver...]} of comparison (non-grid) lines and the best-cost winner per problem."""
    groups = {}
    for r in recs:
        if isinstance(r.get("grid"), dict) or str(r.get("mode", "")).startswith("closed_loop") or "experiment" in r:
            continue  # sweep lines and closed-loop runs are not solves
        groups.setdefault(str(r["problem"]), {}).setdefault((str(r["solver"]), r.get("entry_index")), []).append(r)
    solvers, winners = {}, {}
    for problem, entries in groups.items():
        solvers[problem] = [s for s, _ in entries]
        cands = []
        for (solver, _), lines in entries.items():
            rep = next((x for x in lines if x.get("repeat") == 0), lines[0])
            times = sorted(x["solve_time_s"] for x in lines if _fin(x.get("solve_time_s")))
            med = (times[len(times) // 2] if len(times) % 2 else 0.5 * (times[len(times) // 2 - 1] +
                   times[len(times) // 2])) if times else math.inf
            viol = rep.get("max_constraint_violation")
            if rep.get("status") == "converged" and _fin(rep.get("cost")) and not (_fin(viol) and viol > 1e-6):
                cands.append((rep["cost"], med, solver))
        if cands:
            best = min(c for c, _, _ in cands)
            tied = [c for c in cands if c[0] - best <= 1e-6 * abs(best)]
            winners[problem] = min(tied, key=lambda c: (c[1], c[0]))[2]
        else:
            winners[problem] = None
    return solvers, winners


# ----------------------------------------------------------------- output checks

def png_problems(path):
    """'' when path is a valid, non-blank PNG, else the reason."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != PNG_SIGNATURE:
        return "bad PNG signature"
    if len(data) < 33:
        return "truncated PNG"
    length, ctype = struct.unpack(">I4s", data[8:16])
    if ctype != b"IHDR" or length != 13:
        return f"first chunk is {ctype!r} (length {length}), not IHDR"
    body = data[16:29]
    (crc,) = struct.unpack(">I", data[29:33])
    if zlib.crc32(ctype + body) & 0xFFFFFFFF != crc:
        return "IHDR CRC mismatch"
    width, height, depth, colour = struct.unpack(">IIBB", body[:10])
    if width == 0 or height == 0 or depth not in (1, 2, 4, 8, 16) or colour not in (0, 2, 3, 4, 6):
        return f"implausible IHDR {width}x{height} depth {depth} colour {colour}"
    if b"IEND" not in data[-12:]:
        return "no IEND chunk at the end"
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import numpy as np
    pixels = mpimg.imread(path)
    if pixels.shape[0] != height or pixels.shape[1] != width:
        return f"decoded shape {pixels.shape} differs from IHDR {width}x{height}"
    if float(np.var(pixels)) <= 0.0:
        return "blank image (pixel variance 0)"
    return ""


def img_sources(html_text):
    return re.findall(r'<img\b[^>]*\bsrc="([^"]+)"', html_text)


def section(md, title):
    m = re.search(r"^## " + re.escape(title) + r"\s*$(.*?)(?=^## |\Z)", md, re.S | re.M)
    return m.group(1) if m else None


def add_output_checks(checks, name, result, out_dir, inputs, expected_figures=None, expected_winners=None,
                      winner_rule=None):
    """Checks shared by the synthetic and the real-file runs."""
    state = {}

    def ran():
        expect(result.returncode == 0, f"exit {result.returncode}; stderr:\n{result.stderr}")
        last = result.stdout.strip().splitlines()[-1] if result.stdout.strip() else ""
        expect(os.path.abspath(last) == os.path.abspath(os.path.join(out_dir, "index.html")),
               f"stdout does not end with the index.html path: {result.stdout!r}")
        for f in ("index.html", "report.md"):
            expect(os.path.isfile(os.path.join(out_dir, f)), f"{f} missing")
        with open(os.path.join(out_dir, "index.html"), encoding="utf-8") as f:
            state["html"] = f.read()
        with open(os.path.join(out_dir, "report.md"), encoding="utf-8") as f:
            state["md"] = f.read()
    checks.check(f"{name}: report runs, prints index.html", ran)
    if "html" not in state:
        return

    html, md = state["html"], state["md"]
    srcs = img_sources(html)

    def referenced_exist():
        expect(srcs or expected_figures == [], "the HTML references no figure")
        for s in srcs:
            expect("://" not in s and not s.startswith("/"), f"img src is not a relative path: {s}")
            expect(os.path.isfile(os.path.join(out_dir, s)), f"referenced figure missing: {s}")
    checks.check(f"{name}: every <img> of the HTML exists (relative path)", referenced_exist)

    def valid_pngs():
        bad = [f"{s}: {why}" for s in srcs if os.path.isfile(os.path.join(out_dir, s))
               for why in [png_problems(os.path.join(out_dir, s))] if why]
        expect(not bad, "; ".join(bad))
    checks.check(f"{name}: every figure is a valid, non-blank PNG (signature, IHDR, variance > 0)", valid_pngs)

    def all_pngs_referenced():
        pngs = sorted(f for f in os.listdir(out_dir) if f.lower().endswith(".png"))
        missing = [p for p in pngs if p not in srcs]
        expect(not missing, f"PNG files not referenced by the HTML: {missing}")
    checks.check(f"{name}: every PNG in the folder is referenced by the HTML", all_pngs_referenced)

    def self_contained():
        low = html.lower()
        expect("<style" in low, "no inline <style>")
        expect(not re.search(r"<script[^>]*\bsrc=", low), "loads a script from a file")
        expect("<link" not in low, "contains <link>")
        expect(not re.search(r'(src|href)="(https?:)?//', low), "references an external resource")
        expect(low.count("<table") >= 1, "no table in the HTML")
    checks.check(f"{name}: HTML is self-contained (inline CSS and script, no external resources)", self_contained)

    if expected_figures is not None:
        def figures_present():
            missing = [f for f in expected_figures if f not in srcs]
            expect(not missing, f"expected figures not in the HTML: {missing} (have {srcs})")
        checks.check(f"{name}: the expected figures are drawn", figures_present)

    recs = []
    bad_lines = []
    for path in inputs:
        r, bad = parse_file(path)
        recs += r
        bad_lines += [(path, n) for n in bad]
    recs = dedup(recs)
    solvers, winners = expected_groups_and_winners(recs)

    def table_rows():
        for problem, names in solvers.items():
            sec = section(md, f"Problem {problem}")
            expect(sec is not None, f"report.md has no section for problem {problem}")
            for solver in names:
                expect(re.search(r"^\| " + re.escape(problem) + r" \| " + re.escape(solver) + r"( #\S+)? \|",
                                 sec, re.M), f"report.md has no table row for {problem} / {solver}")
            expect(problem in html, f"index.html does not mention {problem}")
    checks.check(f"{name}: report.md holds a table row per problem and solver", table_rows)

    def winner_rows():
        sec = section(md, "Winners")
        expect(sec is not None, "report.md has no Winners section")
        want = expected_winners if expected_winners is not None else winners
        for problem, solver in want.items():
            if solver is None:
                expect(re.search(r"^\| " + re.escape(problem) + r" \| none", sec, re.M),
                       f"{problem}: expected 'none' as winner")
            else:
                expect(re.search(r"^\| " + re.escape(problem) + r" \| " + re.escape(solver) + r"\b", sec, re.M),
                       f"{problem}: winner {solver} not in the Winners table:\n{sec}")
        if winner_rule is not None:
            expect(winner_rule in sec, f"rule '{winner_rule}' not shown")
    checks.check(f"{name}: report.md names the winner per problem", winner_rows)

    def warnings_for_bad_lines():
        for path, n in bad_lines:
            expect(f"{path}:{n}" in result.stderr and "warning" in result.stderr,
                   f"no warning naming {path}:{n} on stderr:\n{result.stderr}")
    checks.check(f"{name}: a warning names each unparsable line", warnings_for_bad_lines)


# ----------------------------------------------------------------- scenarios

def synthetic_scenario(checks, tmp):
    main, more, torn_line, winners = write_synthetic(tmp)
    out = os.path.join(tmp, "out")
    result = run_report([main, more], out)
    add_output_checks(checks, "synthetic", result, out, [main, more], SYNTHETIC_FIGURES, winners)

    def torn_warning():
        expect(re.search(r"warning: .*" + re.escape(f"{main}:{torn_line}"), result.stderr),
               f"no warning for the torn line {main}:{torn_line}:\n{result.stderr}")
    checks.check("synthetic: the torn last line produced a warning naming file and line", torn_warning)

    def failed_line_row():
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        row = re.search(r"^\| joint-1dof \| alddp \| backend_failure \| \u2014 \| \u2014 \|.*$", md, re.M)
        expect(row, "the failed line's row (status backend_failure, violation and J \u2014) is missing")
        expect("augmented Lagrangian" in row.group(0), "the failed line's reason is not shown")
        row = re.search(r"^\| joint-1dof \| ilqg \| max_iterations \| 0 \| 0\.01 \|.*$", md, re.M)
        expect(row, "the max_iterations row is missing")
    checks.check("synthetic: failed and non-converged lines are rows with their status", failed_line_row)

    def duplicates_dropped():
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        expect("9990" not in md, "the duplicate key's solve time leaked into the table")
        expect("duplicates dropped (same key): 1" in md, "the duplicate count is not 1")
        row = re.search(r"^\| chamber-sine \| boxddp \| converged \|.*$", md, re.M).group(0)
        cells = [c.strip() for c in row.strip("|").split("|")]
        expect(cells[10] == "3", f"boxddp repeats {cells[10]} != 3")
        expect(cells[8] == "2.62" and cells[9] == "2.5", f"median/min total ms {cells[8]}/{cells[9]} != 2.62/2.5")
    checks.check("synthetic: duplicate keys are dropped, medians over repeats", duplicates_dropped)

    # Edge case, reusing the same folder: 6 channels, no trace, a winner.json in DIR naming another winner.
    edge = os.path.join(tmp, "edge.jsonl")
    rng = random.Random(3)
    with open(edge, "w") as f:
        for solver, cost, ms in (("ilqg", 1.2430273, 68.6), ("boxddp", 1.2430259, 23.2)):
            N, dt = 40, 0.005
            u = [[0.1 * math.sin(0.2 * k + c) for c in range(6)] for k in range(N)]
            p = [[300 + 50 * math.sin(0.1 * k + c) + rng.random() for c in range(6)] for k in range(N + 1)]
            pdes = [[300 + 50 * math.sin(0.1 * k + c) for c in range(6)] for k in range(N + 1)]
            rec = _line("hand-6", solver, "converged", cost, 8, ms, [], N, dt, 12, 6, u, p, pdes,
                        f"edge/{solver}", 0, 0 if solver == "ilqg" else 1)
            f.write(json.dumps(rec) + "\n")
    with open(os.path.join(out, "winner.json"), "w") as f:
        json.dump({"rule": "lead-rule-fastest", "winners": {"hand-6": {"solver": "ilqg", "cost": 1.2430273}}}, f)
    result = run_report([edge], out)
    add_output_checks(checks, "edge", result, out, [edge], ["trajectories_hand-6.png"], {"hand-6": "ilqg"},
                      winner_rule="lead-rule-fastest")

    def edge_notes():
        with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
            md = f.read()
        sec = section(md, "Figures not drawn")
        expect(sec and "convergence for hand-6" in sec, "the skipped convergence figure is not listed")
        expect(not os.path.exists(os.path.join(out, "convergence_chamber-sine.png")),
               "stale figure of the previous run left in the folder")
    checks.check("edge: skipped figures listed, stale figures of the previous run removed", edge_notes)

    def errors():
        r = run_report([os.path.join(tmp, "nope.jsonl")], os.path.join(tmp, "out_err"))
        expect(r.returncode != 0 and "not found" in r.stderr, f"missing file: exit {r.returncode}, {r.stderr!r}")
        garbage = os.path.join(tmp, "garbage.jsonl")
        with open(garbage, "w") as f:
            f.write("not json\n{\"torn\": \n")
        r = run_report([garbage], os.path.join(tmp, "out_err"))
        expect(r.returncode != 0 and "no result line" in r.stderr, f"garbage: exit {r.returncode}, {r.stderr!r}")
        expect(f"{garbage}:1" in r.stderr and f"{garbage}:2" in r.stderr, "garbage lines not named in warnings")
    checks.check("errors: missing file and unreadable file exit non-zero with a message", errors)


# ----------------------------------------------------------------- studies: closed loop, any grid axes

def png_text(path):
    """The PNG's tEXt chunks {keyword: text} (the report writes every figure label into Description)."""
    with open(path, "rb") as f:
        data = f.read()
    out, pos = {}, 8
    while pos + 8 <= len(data):
        length, ctype = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if ctype == b"tEXt" and b"\0" in body:
            k, v = body.split(b"\0", 1)
            out[k.decode("latin-1")] = v.decode("latin-1")
        elif ctype == b"iTXt" and b"\0" in body:
            k, rest = body.split(b"\0", 1)
            # compression flag, method, language\0, translated keyword\0, text
            rest = rest[2:]
            rest = rest.split(b"\0", 2)[-1]
            out[k.decode("latin-1")] = rest.decode("utf-8", errors="replace")
        pos += 12 + length
    return out


def closed_loop_line(problem, solver, rmse, tv, p50, dt=0.005, ticks=400, lag=0.3, grid=None, experiment=None,
                     joint=False, seed=0):
    """A closed-loop line in the shape of runners/studies/result_io.cc's ClosedLoopToJson."""
    rng = random.Random(seed)
    t = [k * dt for k in range(ticks)]
    ref = [350.0 + 150.0 * math.sin(2 * math.pi * 1.0 * tk) for tk in t]
    p, u, prev = [], [], 101.3
    for k in range(ticks):
        prev += lag * (ref[k] - prev)
        p.append(prev + rng.gauss(0, rmse * 0.3))
        u.append(max(-5.0, min(5.0, 0.01 * (ref[k] - prev))))
    rec = {"solver": solver, "problem": problem, "status": "converged", "mode": "closed_loop",
           "plant": "simulated_rig", "dt": dt, "N": 40, "trace_every": 1, "t": t, "u": u,
           "metrics": {"command_total_variation": tv, "valve_range_fraction": 0.3, "compute_ms_p50": p50,
                       "compute_ms_p99": 2 * p50, "compute_ms_max": 3 * p50, "deadline_misses": 0,
                       "safe_replies": 1, "ticks": ticks},
           "compute_ms_histogram": {"edges_ms": [p50 * 10 ** (i / 10) for i in range(-3, 5)],
                                    "counts": [5, 40, 200, 100, 40, 10, 5], "plans": 400}}
    if joint:
        rec["metrics"].update({"angle_rmse_rad": rmse, "angle_max_error_rad": 3 * rmse})
        rec["theta"] = [0.5 * math.sin(tk) + rng.gauss(0, rmse) for tk in t]
        rec["theta_des"] = [0.5 * math.sin(tk) for tk in t]
        rec["p"], rec["pdes"] = [[x, x] for x in p], [[None, None] for _ in p]
    else:
        rec["metrics"].update({"rmse_kPa": rmse, "max_error_kPa": 3 * rmse})
        rec["p"], rec["pdes"] = p, ref
    if grid is not None:
        rec["grid"] = grid
        rec["key"] = f"{problem}/{solver}/{json.dumps(grid, sort_keys=True)}"
    if experiment:
        rec["experiment"] = experiment
    return rec


def studies_lines():
    lines = []
    # An experiment: MPC against PIDF (closed loop only on chamber-exp).
    lines.append(closed_loop_line("chamber-exp", "boxddp", 3.2, 40.0, 0.4, experiment="mpc-vs-pidf", lag=0.5))
    lines.append(closed_loop_line("chamber-exp", "pidf", 9.6, 25.0, 0.002, experiment="mpc-vs-pidf", lag=0.1,
                                  seed=1))
    # A closed-loop weight sweep over cost.alpha_u x cost.alpha_w (3 x 2), with a 0.02 kPa spread.
    for i, au in enumerate((1e-4, 1e-3, 1e-2)):
        for j, aw in enumerate((0.0, 0.1)):
            lines.append(closed_loop_line("chamber-w", "boxddp", 5.00 + 0.004 * i + 0.002 * j, 60.0 / (1 + 10 * i),
                                          0.3 + 0.01 * j, grid={"cost.alpha_u": au, "cost.alpha_w": aw},
                                          seed=10 + 2 * i + j))
    # One axis: horizon.N.
    for n in (10, 20, 40, 80, 160):
        lines.append(closed_loop_line("chamber-n", "ilqg", 30.0 / n + 1.0, 30.0, 0.01 * n, grid={"horizon.N": n},
                                      seed=n))
    # Three axes: horizon.N x horizon.dt x cost.alpha_u.
    for n in (20, 40):
        for dt in (0.005, 0.01):
            for au in (1e-3, 1e-2):
                lines.append(closed_loop_line("chamber-3", "boxddp", 2 + n * dt + 100 * au, 20, 0.02 * n,
                                              grid={"horizon.N": n, "horizon.dt": dt, "cost.alpha_u": au},
                                              seed=int(n * dt * 1000 + au * 1e4)))
    # The lowest RMSE missed deadlines: the winner (rule tracking) is the next one.
    fast = closed_loop_line("chamber-dm", "boxddp", 2.0, 30, 0.4, experiment="deadlines", seed=3)
    fast["metrics"]["deadline_misses"] = 5
    lines.append(fast)
    lines.append(closed_loop_line("chamber-dm", "ilqg", 2.5, 30, 0.3, experiment="deadlines", seed=4))
    # The joint in closed loop, and open loop with its angle.
    lines.append(closed_loop_line("joint-cl", "boxddp", 0.02, 10, 0.5, joint=True, experiment="joint"))
    N, dt = 60, 0.005
    rng = random.Random(7)
    u, p, _ = _joint_trajectories(N, dt, rng)
    for solver, cost, status, detail, viol, iters in (("boxddp", 0.0105, "converged", "converged", 0.0, 12),
                                                      ("alddp", 0.0101, "converged", "acceptable", 5.4e-6, 30)):
        rec = _line("joint-ol", solver, status, cost, iters, 10.0, _trace(cost, 2.0, iters, 0.5, 0.6, rng), N, dt,
                    6, 2, u, p, [[None, None]] * (N + 1), f"joint-ol/{solver}", 0, 0 if solver == "boxddp" else 1)
        rec["status_detail"] = detail
        rec["max_constraint_violation"] = viol
        rec["theta"] = [0.3 * math.sin(4 * k * dt) for k in range(N + 1)]
        rec["theta_des"] = [0.3 * math.sin(4 * k * dt) + 0.01 for k in range(N + 1)]
        if solver == "alddp":
            # AL-DDP's inner iterates: infeasible, J below the feasible optimum.
            for k, it in enumerate(rec["trace"]):
                it["max_violation"] = 5.4e-6 + 1e-2 * 0.7 ** k
                it["cost"] = 0.0100 + 1e-4 * (1 - 0.9 ** k)
        lines.append(rec)
    return lines


def figure_desc(out_dir, name):
    path = os.path.join(out_dir, name)
    expect(os.path.isfile(path), f"{name} missing")
    why = png_problems(path)
    expect(not why, f"{name}: {why}")
    return png_text(path).get("Description", "")


def studies_scenario(checks, tmp):
    path = os.path.join(tmp, "studies.jsonl")
    with open(path, "w") as f:
        for rec in studies_lines():
            f.write(json.dumps(rec) + "\n")
    out = os.path.join(tmp, "studies_out")
    result = run_report([path], out)
    add_output_checks(checks, "studies", result, out, [path], None, {"joint-ol": "boxddp"})
    if result.returncode != 0:
        return
    with open(os.path.join(out, "report.md"), encoding="utf-8") as f:
        md = f.read()
    with open(os.path.join(out, "index.html"), encoding="utf-8") as f:
        html = f.read()

    def closed_loop_table():
        sec = section(md, "Closed loop chamber-exp")
        expect(sec, "no Closed loop section for chamber-exp")
        head = next(l for l in sec.splitlines() if l.startswith("| problem"))
        for col in ("RMSE (kPa)", "ratio to best", "command total variation (V)", "compute p99 (ms)",
                    "deadline misses"):
            expect(col in head, f"column {col} missing: {head}")
        rows = [l for l in sec.splitlines() if l.startswith("| chamber-exp")]
        expect(len(rows) == 2 and "boxddp" in rows[0] and "pidf" in rows[1], f"rows not sorted by RMSE: {rows}")
        expect("| 3.000 |" in rows[1], f"PIDF ratio to best is not 9.6/3.2 = 3.000: {rows[1]}")
        expect("converged" not in sec, "a closed-loop run is called converged")
        expect('class="sortable"' in html, "the closed-loop table is not sortable")
        expect("none (no converged" not in md, "closed-loop problems judged as solves in Winners")
        for problem in ("chamber-exp", "chamber-w", "joint-cl"):
            expect(f"convergence for {problem}" not in md, f"convergence 'not drawn' listed for {problem}")
    checks.check("studies: closed-loop table per problem with units, ratio, sorted; no solve verdicts", closed_loop_table)

    def closed_loop_winner():
        sec = section(md, "Closed loop chamber-dm")
        expect("Winner: ilqg" in sec and "rule tracking" in sec, f"the winner is not the run without misses:\n{sec}")
        expect("Lowest tracking RMSE of all runs: boxddp" in sec, "the lower RMSE that missed deadlines is not named")
        rows = [l for l in sec.splitlines() if l.startswith("| chamber-dm")]
        expect(len(rows) == 2 and "winner" in rows[1] and "ilqg" in rows[1] and "winner" not in rows[0],
               f"winner mark on the wrong row: {rows}")
        marked = re.findall(r'<tr class="winner">(.*?)</tr>', html, re.S)
        expect(any("ilqg [deadlines]" in m for m in marked), "the HTML row of the winner is not highlighted")
        expect(not any("boxddp [deadlines]" in m and "deadlines" in m and "5" in m.split("</td>")[-3] for m in marked),
               "the run with deadline misses is highlighted")
        top = section(md, "Winners")
        expect("chamber-dm (closed loop) | ilqg [deadlines]" in top, f"closed-loop winner missing in Winners:\n{top}")
    checks.check("studies: closed-loop winner (rule tracking) highlighted; deadline misses cannot win",
                 closed_loop_winner)

    def winner_file_names_the_closed_loop_winner():
        o2 = os.path.join(tmp, "studies_winner_file")
        wpath = os.path.splitext(path)[0] + ".winner.json"
        grid = {"cost.alpha_u": 0.01, "cost.alpha_w": 0.1}
        with open(wpath, "w") as f:
            json.dump({"rule": "tracking-within:0.35", "winners": {
                "chamber-w": {"solver": "boxddp", "mode": "closed_loop", "grid": grid}}}, f)
        try:
            r = subprocess.run([PYTHON, MAKE_REPORT, path, "--out", o2], capture_output=True, text=True, timeout=600)
            expect(r.returncode == 0, r.stderr)
            with open(os.path.join(o2, "report.md"), encoding="utf-8") as f:
                md2 = f.read()
            sec = section(md2, "Closed loop chamber-w")
            expect("Winner: boxddp cost.alpha_u=0.01, cost.alpha_w=0.1" in sec and "tracking-within:0.35" in sec,
                   f"the winner file's closed-loop winner is not used:\n{sec[:600]}")
        finally:
            os.remove(wpath)
    checks.check("studies: a winner file's closed-loop winner is the one highlighted", winner_file_names_the_closed_loop_winner)

    def closed_loop_figures():
        d = figure_desc(out, "closed_loop_tracking_chamber-exp.png")
        expect("tracking error p \u2212 p_des (kPa)" in d and "zoom" in d, f"tracking figure labels: {d[:300]}")
        d = figure_desc(out, "closed_loop_commands_chamber-exp.png")
        expect("command u (V)" in d, f"commands figure labels: {d[:300]}")
        d = figure_desc(out, "closed_loop_timing_chamber-exp.png")
        expect("policy compute time per plan (ms, log)" in d, f"timing figure labels: {d[:300]}")
        d = figure_desc(out, "closed_loop_tracking_joint-cl.png")
        expect("(rad)" in d, f"the joint's closed-loop error is not in rad: {d[:300]}")
    checks.check("studies: closed-loop tracking, zoom, commands and timing figures, labelled", closed_loop_figures)

    def two_axes():
        d = figure_desc(out, "sweep_chamber-w_boxddp_closed_loop_simulated_rig.png")
        for text in ("cost.alpha_u", "cost.alpha_w", "0.0001", "0.01", "0.1", "tracking RMSE (kPa)",
                     "command total variation (V)"):
            expect(text in d, f"heat maps not labelled with {text!r}: {d[:400]}")
        expect("colour from 0" in d, "a 0.01 kPa RMSE spread is drawn on a full min-max colour scale")
        expect("?" not in d.split("|")[0], "a '?' tick label")
    checks.check("studies: two axes -> heat maps with key names, values and units", two_axes)

    def one_axis():
        d = figure_desc(out, "sweep_chamber-n_ilqg_closed_loop_simulated_rig.png")
        expect("horizon.N" in d and "compute p50 (ms)" in d, f"line plots not labelled: {d[:300]}")
    checks.check("studies: one axis -> line plots against the key", one_axis)

    def three_axes():
        d = figure_desc(out, "sweep_chamber-3_boxddp_closed_loop_simulated_rig_rmse_pairs.png")
        for k in ("horizon.N", "horizon.dt", "cost.alpha_u", "best point"):
            expect(k in d, f"pair panels not labelled with {k}: {d[:300]}")
        d = figure_desc(out, "sweep_chamber-3_boxddp_closed_loop_simulated_rig_parallel.png")
        expect("parallel coordinates" in d and "cost.alpha_u" in d, f"parallel coordinates: {d[:300]}")
    checks.check("studies: three axes -> pair panels at the best point and parallel coordinates", three_axes)

    def pareto_defaults():
        d = figure_desc(out, "pareto_chamber-w_closed_loop_simulated_rig.png")
        expect("command total variation (V)" in d, f"weight sweep Pareto is not error vs command effort: {d[:300]}")
        d = figure_desc(out, "pareto_chamber-n_closed_loop_simulated_rig.png")
        expect("compute p50 (ms)" in d, f"N sweep Pareto is not error vs compute: {d[:300]}")
    checks.check("studies: Pareto defaults by the swept keys", pareto_defaults)

    def pareto_flag():
        o2 = os.path.join(tmp, "studies_pareto")
        r = subprocess.run([PYTHON, MAKE_REPORT, path, "--out", o2, "--pareto", "compute_ms_p99,rmse_kPa"],
                           capture_output=True, text=True, timeout=600)
        expect(r.returncode == 0, r.stderr)
        d = figure_desc(o2, "pareto_chamber-w_closed_loop_simulated_rig.png")
        expect("compute p99 (ms)" in d and "tracking RMSE (kPa)" in d, f"--pareto axes not used: {d[:300]}")
        r = subprocess.run([PYTHON, MAKE_REPORT, path, "--out", o2, "--pareto", "rmse_kPa,nonsense"],
                           capture_output=True, text=True, timeout=600)
        expect(r.returncode == 2 and "nonsense" in r.stderr and "known:" in r.stderr,
               f"bad --pareto: exit {r.returncode}, {r.stderr!r}")
    checks.check("studies: --pareto X,Y picks the axes; an unknown metric exits 2 naming it", pareto_flag)

    def fine_status_and_violation():
        sec = section(md, "Problem joint-ol")
        row = re.search(r"^\| joint-ol \| alddp \| acceptable \| 5\.4e-06 \|.*$", sec, re.M)
        expect(row, f"the acceptable row with its violation is missing:\n{sec}")
        expect("excluded: violation" in row.group(0), "the infeasible acceptable solve is not marked excluded")
    checks.check("studies: fine status (acceptable) and a violation column; infeasible solve excluded",
                 fine_status_and_violation)

    def convergence_honest():
        d = figure_desc(out, "convergence_joint-ol.png")
        expect("infeasible iterate" in d, "infeasible iterates are not marked")
        expect("max constraint violation" in d, "no violation panel")
        expect("wall time since solve start (ms, log)" in d, "wall time axis is not log")
        expect("alddp (acceptable, 30 it." in d and "boxddp (converged, 12 it." in d,
               f"legend iteration counts differ from the table: {d[:400]}")
    checks.check("studies: convergence marks infeasible iterates, violation panel, log time, table's counts",
                 convergence_honest)

    def joint_angle():
        d = figure_desc(out, "trajectories_joint-ol.png")
        expect("joint angle \u03b8 (rad)" in d, f"the joint's angle is not drawn: {d[:300]}")
        expect("no pressure reference" not in d, "still says (no pressure reference)")
    checks.check("studies: the joint's angle and target drawn in rad", joint_angle)


def real_scenario(checks, tmp, path):
    def exists():
        expect(os.path.isfile(path), f"real results file not found: {path}")
    checks.check("real: results file exists", exists)
    if not os.path.isfile(path):
        return
    out = os.path.join(tmp, "out")
    result = run_report([path], out)
    expected_winners = None
    winner_json = os.path.join(os.path.dirname(os.path.abspath(path)), "winner.json")
    if os.path.isfile(winner_json):
        expected_winners = {}  # winners come from the lead's file: only check the table exists
    add_output_checks(checks, "real", result, out, [path], None, expected_winners)


def main(argv):
    keep = "--keep" in argv
    args = [a for a in argv if a != "--keep"]
    tmp = tempfile.mkdtemp(prefix="pneuma_report_test_")
    checks = Checks()
    try:
        if args:
            real_scenario(checks, tmp, os.path.abspath(args[0]))
        else:
            synthetic_scenario(checks, tmp)
            studies_scenario(checks, tmp)
    finally:
        if keep:
            print(f"outputs kept in {tmp}")
        else:
            shutil.rmtree(tmp, ignore_errors=True)
    print(f"{checks.passed} passed, {checks.failed} failed")
    return 0 if checks.failed == 0 else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
