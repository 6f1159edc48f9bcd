"""pneuma.closed_loop: MPC against the planning model and the simulated rig."""
import numpy as np
import pytest

import pneuma


@pytest.fixture(scope="module")
def chamber():
    return pneuma.Problem.from_dict({"problem": "chamber-sine", "horizon": {"N": 40}})


@pytest.mark.parametrize("plant, label", [("model", "planning_model"), ("rig", "simulated_rig")])
def test_closed_loop_tracks_the_reference(chamber, plant, label):
    run = pneuma.closed_loop(chamber, "boxddp", plant=plant, duration_s=1.0, settle_s=0.25, latency=0)
    ticks = 200  # 1 s at dt = 5 ms
    assert run["t"].shape == (ticks,) and run["u"].shape == run["p_kPa"].shape == run["pdes_kPa"].shape == (ticks, 1)
    np.testing.assert_allclose(np.diff(run["t"]), chamber.dt, rtol=1e-9)
    m = run["metrics"]
    assert m["plant"] == label and m["ticks"] == ticks and run["controller"] == "mpc/boxddp"
    # The metrics are those of the returned trajectories, after settle_s.
    after = run["t"] >= 0.25
    err = run["pdes_kPa"][after, 0] - run["p_kPa"][after, 0]
    assert m["rmse_kPa"] == pytest.approx(np.sqrt(np.mean(err ** 2)), rel=1e-6)
    # Tracking a 150 kPa sine: the error stays a fraction of its amplitude.
    assert m["rmse_kPa"] < 50, m
    assert np.all(np.abs(run["u"]) <= 2.0 + 1e-12)


def test_closed_loop_joint_reports_angle_metrics():
    run = pneuma.closed_loop(pneuma.Problem.shipped("joint-1dof"), "boxddp", plant="model", duration_s=0.5,
                             settle_s=0.1, latency=0, iterations=5)
    assert run["u"].shape[1] == 2 and np.isfinite(run["metrics"]["angle_rmse_rad"])


@pytest.mark.parametrize("kwargs, exc, match", [
    ({"plant": "hardware"}, ValueError, "plant"),
    ({"duration_s": 0.0}, ValueError, "duration_s"),
    ({"duration_s": float("nan")}, ValueError, "duration_s"),
    ({"duration_s": 1e9}, ValueError, "duration_s"),
    ({"settle_s": 5.0}, ValueError, "settle_s"),
    ({"latency": "soon"}, ValueError, "latency|soon"),
    ({"latency": [1]}, TypeError, "latency"),
    ({"solver": "newton"}, ValueError, "valid solvers"),
    ({"iterations": 0}, ValueError, "iterations"),
    ({"iterations": 2.5}, TypeError, "iterations|incompatible"),
])
def test_bad_closed_loop_arguments_raise(chamber, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        pneuma.closed_loop(chamber, **{"duration_s": 0.5, **kwargs})
