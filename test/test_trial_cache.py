"""test/trial_cache.py: one simulation per trial request and run, the same record for every
caller, and a plain run without the run's store."""

from __future__ import annotations

import pytest
import trial_cache

import grasp_nodes.experiments.trial as trial_mod

pytestmark = pytest.mark.unit


@pytest.fixture
def counted(monkeypatch):
    """run_trial replaced by a counter that returns a record with a tuple in it."""
    calls: list[tuple] = []

    def fake(*args, **kwargs):
        calls.append((args, kwargs))
        return {"n": len(calls), "state_trace": [(0.0, "start")], "args": list(args)}

    monkeypatch.setattr(trial_mod, "run_trial", fake)
    return calls


def test_a_request_is_simulated_once_per_store(counted, monkeypatch, tmp_path):
    monkeypatch.setenv(trial_cache.STORE_ENV, str(tmp_path))
    first = trial_cache.cached_trial("feed_forward_grasp", "pvc_tube", seed=0)
    # the same request spelled with the defaults plan_trial resolves: the same trial
    again = trial_cache.cached_trial("feed_forward_grasp", "pvc_tube", "sdm", (0.0, 0.0), 0, {},
                                     None, "fixed")
    assert len(counted) == 1
    assert first == again == {"n": 1, "state_trace": [[0.0, "start"]],
                              "args": ["feed_forward_grasp", "pvc_tube"]}
    first["n"] = 99  # a caller's dict is its own
    assert trial_cache.cached_trial("feed_forward_grasp", "pvc_tube")["n"] == 1
    # another seed, offset, hand or mount is another trial
    trial_cache.cached_trial("feed_forward_grasp", "pvc_tube", seed=1)
    trial_cache.cached_trial("feed_forward_grasp", "pvc_tube", offset=(0.01, 0.0))
    trial_cache.cached_trial("feed_forward_grasp", "pvc_tube", mount="free")
    assert len(counted) == 4


def test_without_a_store_every_call_runs_the_trial(counted, monkeypatch):
    monkeypatch.delenv(trial_cache.STORE_ENV, raising=False)
    a = trial_cache.cached_trial("surface_grasp", "allen_wrench")
    b = trial_cache.cached_trial("surface_grasp", "allen_wrench")
    assert len(counted) == 2 and (a["n"], b["n"]) == (1, 2)
    assert a["state_trace"] == [[0.0, "start"]]  # JSON's lists either way


def test_a_failing_trial_is_not_stored(monkeypatch, tmp_path):
    monkeypatch.setenv(trial_cache.STORE_ENV, str(tmp_path))

    def broken(*args, **kwargs):
        raise RuntimeError("no simulator")

    monkeypatch.setattr(trial_mod, "run_trial", broken)
    for _ in range(2):  # the second caller tries again and fails the same way
        with pytest.raises(RuntimeError, match="no simulator"):
            trial_cache.cached_trial("surface_grasp", "allen_wrench")
    assert not list(tmp_path.glob("*.json"))


def test_the_key_binds_run_trials_own_arguments():
    """trial_key binds plan_trial's signature: run_trial takes exactly its arguments plus
    `watch`, a diagnostic hook with side effects that a stored record cannot replay (next
    test)."""
    import inspect

    from grasp_nodes.experiments.trial import plan_trial, run_trial

    run, plan = inspect.signature(run_trial), inspect.signature(plan_trial)
    run_params = [(p.name, p.default) for p in run.parameters.values()]
    assert run_params[:-1] == [(p.name, p.default) for p in plan.parameters.values()]
    assert run_params[-1] == ("watch", None)


def test_a_watched_request_is_refused_by_the_store(counted, monkeypatch, tmp_path):
    monkeypatch.setenv(trial_cache.STORE_ENV, str(tmp_path))
    with pytest.raises(TypeError, match="watch"):
        trial_cache.cached_trial("surface_grasp", "allen_wrench", watch=lambda w, s: None)
    assert not counted and not list(tmp_path.glob("*.json"))
