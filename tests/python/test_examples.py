"""examples/python/*.py run, and docs/python.md shows the quickstart exactly."""
import os
import re
import subprocess
import sys

import pytest


def run_example(repo, build_dir, name, out_dir):
    env = dict(os.environ, PYTHONPATH=os.path.join(build_dir, "python"), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, os.path.join(repo, "examples", "python", name), str(out_dir)],
                          cwd=out_dir, env=env, capture_output=True, text=True, timeout=600)


def test_quickstart_runs_and_writes_its_figure(repo, build_dir, tmp_path):
    proc = run_example(repo, build_dir, "quickstart.py", tmp_path)
    assert proc.returncode == 0, proc.stderr
    png = tmp_path / "quickstart.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10000
    out = proc.stdout
    assert re.search(r"boxddp\s+converged\s+J = ", out) and re.search(r"ipopt-ms\s+converged\s+J = ", out)
    # The sweep's table: four rows, one per grid point.
    rows = [l for l in out.splitlines() if re.match(r"\s*(60|120)\s+0\.0", l)]
    assert len(rows) == 4, out


def test_every_other_example_runs(repo, build_dir, tmp_path):
    folder = os.path.join(repo, "examples", "python")
    for name in sorted(os.listdir(folder)):
        if name.endswith(".py") and name not in ("quickstart.py", "closed_loop.py"):  # tested on their own
            proc = run_example(repo, build_dir, name, tmp_path)
            assert proc.returncode == 0, (name, proc.stderr)
            for written in re.findall(r"^wrote (.+)$", proc.stdout, flags=re.M):
                assert os.path.getsize(written) > 10000, (name, written)


def test_closed_loop_example_tracks_on_both_plants(repo, build_dir, tmp_path):
    proc = run_example(repo, build_dir, "closed_loop.py", tmp_path)
    assert proc.returncode == 0, proc.stderr
    rmse = {m.group(1): float(m.group(2)) for m in re.finditer(r"^(\w+)\s+rmse\s+([\d.]+) kPa", proc.stdout, flags=re.M)}
    assert set(rmse) == {"planning_model", "simulated_rig"}, proc.stdout
    assert all(v < 100 for v in rmse.values()), rmse


def test_docs_show_the_quickstart_exactly(repo):
    with open(os.path.join(repo, "docs", "python.md"), encoding="utf-8") as f:
        doc = f.read()
    with open(os.path.join(repo, "examples", "python", "quickstart.py"), encoding="utf-8") as f:
        example = f.read()
    blocks = re.findall(r"```python\n(.*?)```", doc, flags=re.S)
    assert example in blocks, "docs/python.md must show examples/python/quickstart.py verbatim in a ```python block"
