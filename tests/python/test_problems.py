"""pneuma.Problem: shipped problems, files, dicts (through the CLI's loader) and their data."""
import math

import numpy as np
import pytest

import pneuma


def test_problems_lists_the_shipped_names():
    names = pneuma.problems()
    assert "chamber-sine" in names and "hand-40" in names and "joint-1dof" in names
    for name in names:
        p = pneuma.Problem.shipped(name)
        assert p.N >= 1 and p.dt > 0


def test_shipped_problem_data_has_the_documented_shapes():
    p = pneuma.Problem.shipped("chamber-sine")
    assert (p.N, p.nx, p.nu) == (100, 2, 1)
    assert p.dt == pytest.approx(0.005)
    assert p.x0.shape == (2,) and p.x0[0] == pytest.approx(0.101325)  # MPa
    lo, hi = p.bounds
    assert lo.shape == hi.shape == (1,) and lo[0] < hi[0]
    assert p.references.shape == (p.N + 1, p.n_ref)
    assert p.times.shape == (p.N + 1,) and p.times[-1] == pytest.approx(p.t0 + p.N * p.dt)
    # chamber-sine tracks 350 +- 150 kPa at 2 Hz: the sampled reference shows it.
    pdes = p.pdes_kPa[:, 0]
    assert pdes.shape == (p.N + 1,)
    assert pdes.max() <= 500 + 1e-9 and pdes.min() >= 200 - 1e-9 and pdes.max() - pdes.min() > 100
    hand = pneuma.Problem.shipped("hand-40")
    assert hand.nu == 40 and hand.n_blocks == 40 and hand.pdes_kPa.shape == (hand.N + 1, 40)


def test_arrays_are_copies():
    p = pneuma.Problem.shipped("chamber-sine")
    x0 = p.x0
    x0[0] = 99.0
    assert p.x0[0] == pytest.approx(0.101325)


def test_unknown_shipped_name_lists_the_valid_ones():
    with pytest.raises(ValueError, match="chamber-sine"):
        pneuma.Problem.shipped("chamber-sin")


def test_from_dict_equals_the_same_problem_file(tmp_path):
    text = "problem: chamber-steps\nhorizon: {N: 60, dt: 0.01}\ncost: {alpha_u: 0.001, penalty: smooth_abs}\n"
    path = tmp_path / "mine.yaml"
    path.write_text(text)
    from_file = pneuma.Problem.from_file(path)
    d = {"problem": "chamber-steps", "horizon": {"N": 60, "dt": 0.01},
         "cost": {"alpha_u": 1e-3, "penalty": "smooth_abs"}}
    from_dict = pneuma.Problem.from_dict(d)
    from_yaml = pneuma.Problem.from_yaml(text)
    assert from_dict.N == 60 and from_dict.dt == 0.01
    # The same configuration (the file's stem is its name; the dict keeps the base's).
    strip = lambda y: "\n".join(l for l in y.splitlines() if not l.startswith(("name:", "description:", "problem:")))
    assert strip(from_dict.to_yaml()) == strip(from_file.to_yaml()) == strip(from_yaml.to_yaml())
    assert from_file.name == "mine"
    np.testing.assert_array_equal(from_dict.references, from_file.references)


def test_from_dict_accepts_numpy_values():
    p = pneuma.Problem.from_dict({
        "horizon": {"N": np.int64(50), "dt": np.float32(0.01)},
        "reference": {"kind": "levels", "times_s": np.array([0.0, 0.2]), "levels_kPa": [200, 400]},
    })
    assert p.N == 50 and p.dt == pytest.approx(0.01)
    pdes = p.pdes_kPa[:, 0]
    assert pdes[0] == pytest.approx(200) and pdes[-1] == pytest.approx(400)


def test_to_yaml_reads_back_to_the_same_problem():
    for name in ("chamber-sine", "joint-1dof", "hand-40"):
        p = pneuma.Problem.shipped(name)
        assert pneuma.Problem.from_yaml(p.to_yaml()).to_yaml() == p.to_yaml()


@pytest.mark.parametrize("d, key, expect", [
    ({"horizon": {"dtt": 0.1}}, "horizon.dtt", "did you mean 'dt'"),
    ({"horizon": {"N": "80"}}, "horizon.N", "the string \"80\""),
    ({"horizon": {"N": 80.0}}, "horizon.N", "expected an integer"),
    ({"horizon": {"N": 0}}, "horizon.N", "expected an integer in [1, 1000000]"),
    ({"horizon": {"dt": math.nan}}, "horizon.dt", "finite"),
    ({"horizon": {"dt": math.inf}}, "horizon.dt", "finite"),
    ({"cost": {"penalty": "cubic"}}, "cost.penalty", "quadratic, smooth_abs"),
    ({"model": {"motion": {"enabled": "yes"}}}, "model.motion.enabled", "true or false"),
    ({"reference": {"kind": "levels", "times_s": [0, 0.5], "levels_kPa": [200, float("nan")]}},
     "reference.levels_kPa[1]", "finite"),
    ({"problem": "no-such-problem"}, "problem", "chamber-sine"),
    ({"bounds": {"u_min": 2.0, "u_max": -2.0}}, "u_min", "u_max"),
])
def test_from_dict_errors_name_the_dotted_key(d, key, expect):
    with pytest.raises(pneuma.ProblemError) as e:
        pneuma.Problem.from_dict(d)
    assert isinstance(e.value, ValueError)
    assert key in str(e.value) and expect in str(e.value), str(e.value)


@pytest.mark.parametrize("d, where", [
    ({"horizon": {1: 10}}, "horizon"),
    ({"horizon": {"N": object()}}, "horizon.N"),
    ({"reference": {"times_s": {1, 2}}}, "reference.times_s"),
])
def test_from_dict_rejects_what_no_problem_file_can_hold(d, where):
    with pytest.raises(TypeError, match=where):
        pneuma.Problem.from_dict(d)


def test_from_dict_needs_a_dict():
    with pytest.raises(TypeError):
        pneuma.Problem.from_dict([("horizon", {"N": 10})])


def test_deeply_nested_data_is_an_error_not_a_crash():
    d = {}
    inner = d
    for _ in range(10000):
        inner["a"] = {}
        inner = inner["a"]
    with pytest.raises(ValueError, match="nested"):
        pneuma.Problem.from_dict(d)


def test_from_file_errors_name_the_file(tmp_path):
    with pytest.raises(pneuma.ProblemError, match="no such file"):
        pneuma.Problem.from_file(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("horizon: {N: [1, 2]}\n")
    with pytest.raises(pneuma.ProblemError, match=r"bad.yaml: horizon.N: expected an integer.*line 1"):
        pneuma.Problem.from_file(str(bad))
    with pytest.raises(pneuma.ProblemError, match="malformed|YAML"):
        pneuma.Problem.from_yaml("horizon: {N: [1, 2")


def test_params_file_resolves_against_base_dir(tmp_path):
    (tmp_path / "fit.yaml").write_text("c2: 1.5e-7\n")
    p = pneuma.Problem.from_dict({"model": {"params_file": "fit.yaml"}}, base_dir=tmp_path)
    assert "c2: 1.5e-07" in p.to_yaml() or "c2: 1.5e-7" in p.to_yaml()
    with pytest.raises(pneuma.ProblemError, match="params_file"):
        pneuma.Problem.from_dict({"model": {"params_file": "fit.yaml"}}, base_dir=tmp_path / "elsewhere")
