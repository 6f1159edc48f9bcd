"""step, step_jacobian, cost, rollout, and bad arrays turned into exceptions."""
import numpy as np
import pytest

import pneuma


@pytest.fixture(scope="module")
def problem():
    return pneuma.Problem.from_dict({"problem": "chamber-sine", "horizon": {"N": 40}})


def test_rollout_is_repeated_step(problem):
    rng = np.random.default_rng(3)
    us = rng.uniform(-1.5, 1.5, size=(problem.N, problem.nu))
    xs = problem.rollout(None, us)
    assert xs.shape == (problem.N + 1, problem.nx)
    np.testing.assert_array_equal(xs[0], problem.x0)
    for k in (0, 7, problem.N - 1):
        np.testing.assert_array_equal(problem.step(xs[k], us[k], k), xs[k + 1])
    # From another initial state; and 1-D commands when nu == 1.
    x0 = problem.x0 + np.array([0.1, 0.0])
    xs2 = problem.rollout(x0, us[:, 0])
    np.testing.assert_array_equal(xs2[0], x0)
    assert not np.allclose(xs2[1:, 0], xs[1:, 0])


def test_step_jacobian_matches_finite_differences(problem):
    x = np.array([0.3, 0.4])
    u = np.array([0.7])
    k = 5
    xn, fx, fu = problem.step_jacobian(x, u, k)
    np.testing.assert_allclose(xn, problem.step(x, u, k), rtol=1e-12)
    assert fx.shape == (2, 2) and fu.shape == (2, 1)
    h = 1e-6
    for j in range(2):
        e = np.zeros(2)
        e[j] = h
        fd = (problem.step(x + e, u, k) - problem.step(x - e, u, k)) / (2 * h)
        np.testing.assert_allclose(fx[:, j], fd, rtol=1e-4, atol=1e-8)
    fd_u = (problem.step(x, u + h, k) - problem.step(x, u - h, k)) / (2 * h)
    np.testing.assert_allclose(fu[:, 0], fd_u, rtol=1e-4, atol=1e-8)


def test_cost_is_the_solvers_J(problem):
    r = pneuma.solve(problem, "boxddp")
    assert problem.cost(r.x, r.u) == pytest.approx(r.cost, rel=1e-12)
    zero = np.zeros((problem.N, problem.nu))
    assert problem.cost(problem.rollout(None, zero), zero) > r.cost
    assert problem.max_violation(r.x, r.u) <= 1e-9


@pytest.mark.parametrize("call, match", [
    (lambda p: p.step([0.3], [0.0], 0), r"x: expected shape \(2,\), got \(1,\)"),
    (lambda p: p.step([0.3, 0.1], [[0.0]], 0), r"u: expected shape \(1,\)"),
    (lambda p: p.step([np.nan, 0.1], [0.0], 0), "x: expected finite numbers"),
    (lambda p: p.step([0.3, 0.1], [np.inf], 0), "u: expected finite numbers"),
    (lambda p: p.rollout(None, np.zeros((p.N - 1, 1))), r"us: expected shape \(40, 1\)"),
    (lambda p: p.rollout([0.3, np.nan], np.zeros((p.N, 1))), "x0: expected finite"),
    (lambda p: p.cost(np.zeros((p.N, 2)), np.zeros((p.N, 1))), r"xs: expected shape \(41, 2\)"),
    (lambda p: p.cost(np.full((p.N + 1, 2), np.nan), np.zeros((p.N, 1))), "xs: expected finite"),
])
def test_bad_arrays_raise_value_error(problem, call, match):
    with pytest.raises(ValueError, match=match):
        call(problem)


def test_bad_types_and_indices(problem):
    with pytest.raises(TypeError, match="x: expected an array of numbers"):
        problem.step(["a", "b"], [0.0], 0)
    with pytest.raises(TypeError, match="x: expected an array of numbers"):
        problem.step({"x": 1}, [0.0], 0)
    for k in (-1, problem.N):
        with pytest.raises(IndexError, match=r"k: expected a stage index in \[0, 40\)"):
            problem.step([0.3, 0.1], [0.0], k)
