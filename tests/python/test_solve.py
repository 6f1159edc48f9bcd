"""pneuma.solve and pneuma.solvers: results equal to `pneuma solve`, settings, warm starts, errors."""
import json
import subprocess

import numpy as np
import pytest

import pneuma


def cli_line(cli, problem, solver, *sets):
    cmd = [cli, "solve", problem, "--solver", solver]
    for s in sets:
        cmd += ["--set", s]
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


# Fields that are measured times, not results.
TIMED = {"solve_time_s", "time_per_iteration_s", "timings", "trace"}


def test_solvers_lists_every_backend():
    entries = pneuma.solvers()
    names = [s["name"] for s in entries]
    assert {"boxddp", "ilqg", "alddp", "ipopt-ms", "ipopt-dircol"} <= set(names)
    for s in entries:
        assert s["method"] and s["supports"] and isinstance(s["available"], bool)


@pytest.mark.parametrize("problem, solver", [
    ("chamber-sine", "boxddp"),
    ("chamber-sine", "ipopt-ms"),
    ("joint-1dof", "ilqg"),
])
def test_result_equals_the_cli_line(cli, problem, solver):
    line = cli_line(cli, problem, solver)
    r = pneuma.solve(pneuma.Problem.shipped(problem), solver)
    d = r.to_dict()
    assert set(d) == set(line)
    assert d["cost"] == pytest.approx(line["cost"], rel=1e-12, abs=0)
    assert r.cost == pytest.approx(line["cost"], rel=1e-12, abs=0)
    for key in set(line) - TIMED:
        assert d[key] == line[key], key
    assert len(d["trace"]) == len(line["trace"]) == len(r.trace)
    # The arrays are the line's trajectories.
    u_line = np.array(line["u"], dtype=float).reshape(r.u.shape)
    np.testing.assert_allclose(r.u, u_line, rtol=1e-12, atol=0)
    p_line = np.array(line["p"], dtype=float).reshape(r.p_kPa.shape)
    np.testing.assert_allclose(r.p_kPa, p_line, rtol=1e-12, atol=0)
    assert r.status == line["status"] and r.status_detail == line["status_detail"]


def test_problem_file_gives_the_cli_cost(cli, tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text("problem: chamber-random\nhorizon: {N: 70}\ncost: {alpha_u: 0.001}\n")
    line = cli_line(cli, str(path), "boxddp", "max_iterations=30")
    r = pneuma.solve(pneuma.Problem.from_file(path), "boxddp", settings={"max_iterations": 30})
    assert r.cost == pytest.approx(line["cost"], rel=1e-12, abs=0)
    assert r.iterations == line["iterations"] and r.to_dict()["settings"] == line["settings"]


def test_result_shapes_and_fields():
    p = pneuma.Problem.shipped("chamber-sine")
    r = pneuma.solve(p)
    assert r.status == "converged" and r.success
    assert r.x.shape == (p.N + 1, p.nx) and r.u.shape == (p.N, p.nu)
    assert r.p_kPa.shape == r.pdes_kPa.shape == (p.N + 1, 1)
    np.testing.assert_allclose(r.pdes_kPa, p.pdes_kPa)
    np.testing.assert_allclose(r.p_kPa[:, 0], r.x[:, p.pressure_index[0]] * 1e3)
    assert r.iterations == len(r.trace) and r.trace[-1]["cost"] == pytest.approx(r.cost, rel=1e-9)
    assert r.solve_time_s > 0 and r.gains.shape == (p.N, p.nu, p.nx)
    assert np.all(r.u >= p.u_min - 1e-12) and np.all(r.u <= p.u_max + 1e-12)
    assert "boxddp" in repr(r) and "converged" in repr(r)


def test_settings_reach_the_backend():
    p = pneuma.Problem.shipped("chamber-sine")
    r = pneuma.solve(p, "boxddp", settings={"max_iterations": 2})
    assert r.iterations == 2 and r.status == "max_iterations"
    assert r.to_dict()["settings"]["max_iterations"] == 2  # typed, as the CLI writes it
    with pytest.raises(ValueError, match="max_iterations"):
        pneuma.solve(p, "boxddp", settings={"max_iteration": 2})
    with pytest.raises(ValueError):
        pneuma.solve(p, "boxddp", settings={"max_iterations": "many"})
    with pytest.raises(TypeError, match="settings"):
        pneuma.solve(p, "boxddp", settings={"max_iterations": [2]})
    with pytest.raises(TypeError, match="settings"):
        pneuma.solve(p, "boxddp", settings=[("max_iterations", 2)])


def test_unknown_solver_lists_the_valid_names():
    with pytest.raises(ValueError, match="valid solvers: .*boxddp"):
        pneuma.solve(pneuma.Problem.shipped("chamber-sine"), "newton")


def test_warm_start_from_a_result_converges_at_once():
    p = pneuma.Problem.shipped("chamber-sine")
    cold = pneuma.solve(p, "boxddp")
    warm = pneuma.solve(p, "boxddp", warm_start=cold)
    assert warm.iterations < cold.iterations
    assert warm.cost == pytest.approx(cold.cost, rel=1e-9)
    from_u = pneuma.solve(p, "boxddp", warm_start=cold.u)
    from_dict = pneuma.solve(p, "boxddp", warm_start={"u": cold.u, "x": cold.x})
    assert from_u.iterations < cold.iterations and from_dict.iterations < cold.iterations


def test_bad_warm_starts_raise():
    p = pneuma.Problem.shipped("chamber-sine")
    other = pneuma.solve(pneuma.Problem.from_dict({"horizon": {"N": 20}}), "boxddp", settings={"max_iterations": 3})
    with pytest.raises(ValueError, match="N=20"):
        pneuma.solve(p, warm_start=other)
    with pytest.raises(ValueError, match=r"warm_start u: expected shape \(100, 1\)"):
        pneuma.solve(p, warm_start=np.zeros((99, 1)))
    with pytest.raises(ValueError, match="finite"):
        pneuma.solve(p, warm_start=np.full((100, 1), np.nan))
    with pytest.raises(ValueError, match="unknown key 'us'"):
        pneuma.solve(p, warm_start={"us": np.zeros((100, 1))})
    with pytest.raises(TypeError):
        pneuma.solve(p, warm_start="zeros")


def test_unsupported_problem_is_a_value_error():
    # Plain DDP has no path constraints: the backend says so instead of solving.
    p = pneuma.Problem.from_dict({"constraints": {"p_max_kPa": 450}})
    with pytest.raises(ValueError, match="boxddp cannot solve .*path constraints"):
        pneuma.solve(p, "boxddp")
    r = pneuma.solve(p, "alddp")
    assert r.max_constraint_violation < 1e-3 and r.p_kPa.max() < 450 + 1.0
