"""compare, sweep, read_results, to_dataframe: the CLI's study runners from Python."""
import json
import subprocess

import pytest

import pneuma

SMALL = {"horizon": {"N": 40}}


def test_compare_dict_runs_every_entry_in_parallel():
    study = {"name": "py-compare", "problems": ["chamber-sine", "joint-1dof"], "solvers": ["boxddp", "ilqg"],
             "repeat": 1, "settings": {"boxddp": {"max_iterations": 40}}}
    records = pneuma.compare(study, jobs=2)
    assert len(records) == 4
    assert {(r["problem"], r["solver"]) for r in records} == {
        (p, s) for p in ("chamber-sine", "joint-1dof") for s in ("boxddp", "ilqg")}
    for r in records:
        assert r["study"]["name"] == "py-compare" and r["key"] and r["cost"] > 0
    # The same J as one solve with the same settings.
    box = next(r for r in records if r["problem"] == "chamber-sine" and r["solver"] == "boxddp")
    direct = pneuma.solve(pneuma.Problem.shipped("chamber-sine"), "boxddp", settings={"max_iterations": 40})
    assert box["cost"] == pytest.approx(direct.cost, rel=1e-12)
    assert box["settings"]["max_iterations"] == 40


def test_compare_takes_problem_objects_and_resumes(tmp_path):
    mine = pneuma.Problem.from_dict({"problem": "chamber-steps", **SMALL})
    out = tmp_path / "results.jsonl"
    study = {"problems": [mine], "solvers": ["boxddp"], "repeat": 2}
    first = pneuma.compare(study, out=str(out))
    assert len(first) == 2 and all(r["problem"] == "chamber-steps" for r in first)
    assert first[0]["cost"] == pytest.approx(pneuma.solve(mine).cost, rel=1e-12)
    again = pneuma.compare(study, out=str(out))  # resumed: nothing rerun, nothing appended
    assert [r["key"] for r in again] == [r["key"] for r in first]
    assert len(out.read_text().splitlines()) == 2


def test_compare_study_file_matches_the_cli(cli, tmp_path):
    (tmp_path / "short.yaml").write_text("problem: chamber-sine\nhorizon: {N: 50}\n")
    study = tmp_path / "study.yaml"
    study.write_text("name: file-study\nproblems: [short.yaml]\nsolvers: [boxddp]\nrepeat: 1\n")
    records = pneuma.compare(str(study))
    out = tmp_path / "cli.jsonl"
    subprocess.run([cli, "compare", str(study), "--out", str(out), "--quiet"], check=True, capture_output=True)
    line = json.loads(out.read_text().splitlines()[0])
    assert records[0]["key"] == line["key"] and records[0]["study"] == line["study"]
    assert records[0]["cost"] == pytest.approx(line["cost"], rel=1e-12)


@pytest.mark.parametrize("study, exc, match", [
    ({"problems": ["chamber-sine"], "solver": ["boxddp"]}, ValueError, "solver: unknown key"),
    ({"problems": ["chamber-sine"], "solvers": ["newton"]}, ValueError, "valid solvers"),
    ({"problems": ["chamber-sine"], "solvers": ["boxddp"], "repeat": 0}, ValueError, "repeat"),
    ({"problems": ["no/such/file.yaml"], "solvers": ["boxddp"]}, ValueError, "neither a shipped problem"),
    ({"problems": ["chamber-sine"], "solvers": ["boxddp"], "settings": {"boxddp": {"bogus": 1}}}, ValueError, "bogus"),
    ("missing-study.yaml", FileNotFoundError, "no such study file"),
    (["chamber-sine"], TypeError, "study"),
])
def test_bad_studies_raise(study, exc, match):
    with pytest.raises(exc, match=match):
        pneuma.compare(study)
    with pytest.raises(ValueError, match="jobs"):
        pneuma.compare({"problems": ["chamber-sine"]}, jobs=0)


def test_sweep_2x2_gives_a_dataframe():
    records = pneuma.sweep({"name": "py-sweep", "problems": ["chamber-sine"], "solvers": ["boxddp"], "repeat": 1,
                            "sweep": {"horizon.N": [40, 60], "cost.alpha_u": [1e-4, 1e-2]}}, jobs=2)
    assert len(records) == 4
    grid = sorted((r["grid"]["horizon.N"], r["grid"]["cost.alpha_u"]) for r in records)
    assert grid == [(40, 1e-4), (40, 1e-2), (60, 1e-4), (60, 1e-2)]
    for r in records:
        assert r["N"] == r["grid"]["horizon.N"] and r["mode"] == "open_loop"
    # A larger command weight costs more at the same horizon.
    cost = {(r["grid"]["horizon.N"], r["grid"]["cost.alpha_u"]): r["cost"] for r in records}
    assert cost[(40, 1e-2)] > cost[(40, 1e-4)]
    df = pneuma.to_dataframe(records)
    assert len(df) == 4
    assert {"grid.horizon.N", "grid.cost.alpha_u", "cost", "solver", "timings.solve_s"} <= set(df.columns)
    assert "u" not in df.columns and "u" in pneuma.to_dataframe(records, arrays=True).columns
    assert sorted(df["grid.horizon.N"]) == [40, 40, 60, 60]


def test_sweep_closed_loop_records_metrics():
    records = pneuma.sweep({"problems": ["chamber-sine"], "solvers": ["boxddp"], "repeat": 1,
                            "sweep": {"solver.max_iterations": [5]}, "modes": ["closed_loop"],
                            "closed_loop": {"duration_s": 0.3, "settle_s": 0.1, "plant": "model", "latency": "0"}})
    assert len(records) == 1 and records[0]["mode"] == "closed_loop"
    assert records[0]["metrics"]["ticks"] == 60 and records[0]["metrics"]["rmse_kPa"] >= 0
    df = pneuma.to_dataframe(records)
    assert "metrics.rmse_kPa" in df.columns


def test_sweep_errors_name_the_key():
    with pytest.raises(ValueError, match="sweep"):
        pneuma.sweep({"problems": ["chamber-sine"], "solvers": ["boxddp"]})
    with pytest.raises(pneuma.ProblemError, match="horizon.N"):
        pneuma.sweep({"problems": ["chamber-sine"], "solvers": ["boxddp"], "sweep": {"horizon.N": [0]}})


def test_read_results_drops_a_torn_line_with_a_warning(tmp_path):
    out = tmp_path / "r.jsonl"
    records = pneuma.compare({"problems": ["chamber-sine"], "solvers": ["boxddp"], "repeat": 1}, out=str(out))
    with open(out, "a") as f:
        f.write('{"solver": "boxddp", "cost": 1.')  # a killed run's last line
    with pytest.warns(RuntimeWarning, match="r.jsonl:2"):
        back = pneuma.read_results(out)
    assert back == records
    with pytest.raises(FileNotFoundError):
        pneuma.read_results(tmp_path / "none.jsonl")


def test_to_dataframe_rejects_non_records():
    with pytest.raises(TypeError, match="records"):
        pneuma.to_dataframe([1, 2])


def test_sweep_takes_problem_objects():
    mine = pneuma.Problem.from_dict({"problem": "joint-1dof", "horizon": {"N": 30}})
    records = pneuma.sweep({"problems": [mine], "solvers": ["boxddp"], "repeat": 1,
                            "sweep": {"solver.max_iterations": [3, 50]}})
    assert sorted(r["grid"]["solver.max_iterations"] for r in records) == [3, 50]
    assert all(r["problem"] == "joint-1dof" and r["N"] == 30 for r in records)
    by_iters = {r["grid"]["solver.max_iterations"]: r for r in records}
    assert by_iters[3]["iterations"] <= 3
    assert by_iters[50]["cost"] == pytest.approx(pneuma.solve(mine, settings={"max_iterations": 50}).cost, rel=1e-12)
