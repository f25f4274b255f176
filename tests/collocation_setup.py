"""The collocation's entry points on a spec, for the tests: the system built once
(:func:`ocp.pipeline.system_of`), the options resolved as the pipeline resolves them
(:func:`ocp.spec.with_collocation`), then the method on the task, which never sees the spec."""
from __future__ import annotations

from ocp.methods.collocation import run, solve_collocation
from ocp.methods.collocation.problem import ElasticDAE
from ocp.model.task import Task
from ocp.pipeline import system_of
from ocp.spec import with_collocation


def task_of(spec, theta=None) -> Task:
    """The task of ``spec``'s system (with ``theta``: the leaves as parameters)."""
    return Task(system_of(spec, theta))


def options_of(spec, **overrides):
    """``spec``'s collocation options with ``overrides``, validated with the spec."""
    return with_collocation(spec, **overrides).collocation if overrides else spec.collocation


def collocate(spec, **overrides):
    """The collocation nominal of ``spec`` (no joints added, no pipeline check)."""
    return solve_collocation(task_of(spec), options_of(spec, **overrides))


def collocation_run(spec, theta=None, **overrides):
    """The collocation :class:`~ocp.methods.collocation.method.CollocationRun` of ``spec``."""
    return run(task_of(spec, theta), options_of(spec, **overrides))


def dae_of(spec, **overrides) -> ElasticDAE:
    """The collocation problem builder of ``spec``."""
    return ElasticDAE(task_of(spec), options_of(spec, **overrides))
