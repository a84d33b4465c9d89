"""``pkm_dyn.validate`` on any trajectory, and what the report then says was run."""
from __future__ import annotations

import re

import numpy as np
import pytest

import pkm_dyn
from pkm_dyn import TaskSamples, TrajectoryError


@pytest.fixture(scope="module")
def trimule() -> pkm_dyn.Description:
    return pkm_dyn.load_description("trimule")


def line_of(trimule: pkm_dyn.Description, samples: int = 21) -> TaskSamples:
    """A straight line of A at constant speed [m, m/s]: 5 cm along x in 0.2 s from the circle's start."""
    start = pkm_dyn.description_samples(trimule, samples=2).position[0]
    t = np.linspace(0.0, 0.2, samples)
    velocity = np.tile([0.25, 0.0, 0.0], (samples, 1))
    return TaskSamples(t, start + np.outer(t, [0.25, 0.0, 0.0]), velocity, np.zeros((samples, 3)),
                       description="straight line, 0.25 m/s along x")


def test_the_report_states_the_users_trajectory(trimule: pkm_dyn.Description) -> None:
    run = pkm_dyn.validate(trimule, line_of(trimule), show_progress=False)
    assert run.passed and run.samples.count == 21
    stated = [a for a in run.assumptions() if a.startswith("trajectory as run")]
    assert stated == ["trajectory as run: straight line, 0.25 m/s along x; 21 samples, t = 0 to 0.2 s"]
    assert not any("circle" in a for a in run.assumptions())


def test_the_report_states_the_sidecar_trajectory() -> None:
    circle_run = pkm_dyn.validate("trimule", samples=11, show_progress=False)
    assert any(a.startswith("trajectory as run: circle (Eq. 11) of radius 0.45 m in task coordinates 0 and 1 "
                            "about (0, -0.145, 0.75) over 2 s") for a in circle_run.assumptions())
    lissajous = pkm_dyn.description_samples(pkm_dyn.load_description("tricept"), samples=3)
    assert lissajous.description.startswith("cycloidal Lissajous path over")
    assert TaskSamples(np.zeros(1), np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3))).description == "user-supplied samples"


def test_a_trajectory_object_is_sampled(trimule: pkm_dyn.Description) -> None:
    small = pkm_dyn.circle([0.0, -0.145, 0.75], 0.1, 1.0)
    run = pkm_dyn.validate(trimule, small, samples=15, show_progress=False)
    assert run.passed and run.samples.count == 15 and run.samples.time_s[-1] == 1.0
    assert "radius 0.1 m" in run.samples.description


@pytest.mark.parametrize("make, kwargs, fragment", [
    (lambda d: TaskSamples(np.linspace(0, 1, 3), np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2))), {},
     "the trajectory has 2 task coordinates; TriMule R(2RPS-RP)-UPS (paper model) has 3 (x_A, y_A, z_A)"),
    (lambda d: line_of(d), {"samples": 5}, "duration_s and samples apply to a trajectory to sample"),
    (lambda d: np.zeros((3, 3)), {}, "trajectory must be TaskSamples"),
])
def test_bad_trajectories_are_refused(trimule: pkm_dyn.Description, make, kwargs: dict, fragment: str) -> None:
    with pytest.raises(TrajectoryError, match=re.escape(fragment)):
        pkm_dyn.validate(trimule, make(trimule), show_progress=False, **kwargs)


@pytest.mark.parametrize("change, fragment", [
    ({"position": np.array([[0.0, 0.0, 0.0], [np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]])}, "TaskSamples.position: sample 1 is not finite"),
    ({"time_s": np.array([0.0, 0.5, 0.5])}, "TaskSamples.time_s must increase: sample 2 (t = 0.5 s) does not"),
    ({"velocity": np.zeros((3, 2))}, "TaskSamples.velocity has shape (3, 2), expected (3, f) like position"),
    ({"time_s": np.zeros((3, 1))}, "TaskSamples.time_s has shape (3, 1), expected (N,)"),
])
def test_task_samples_check_their_arrays(change: dict, fragment: str) -> None:
    arrays = {"time_s": np.linspace(0.0, 1.0, 3), "position": np.zeros((3, 3)), "velocity": np.zeros((3, 3)),
              "acceleration": np.zeros((3, 3))}
    with pytest.raises(TrajectoryError) as err:
        TaskSamples(**{**arrays, **change})
    assert str(err.value) == fragment


def test_task_samples_take_lists() -> None:
    samples = TaskSamples([0.0, 1.0], [[0.0], [1.0]], [[1.0], [1.0]], [[0.0], [0.0]])
    assert samples.position.dtype == float and samples.count == 2
