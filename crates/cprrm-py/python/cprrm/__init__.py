"""cprrm: the CPRRM cable-robot simulator from Python.

Scenarios, runs with their traces as numpy arrays, parameter sweeps run in
parallel in Rust, the wrench-feasible workspace, and controllers written in
Python. Units are SI throughout (the key or column name's suffix says which).

>>> import cprrm
>>> s = cprrm.Scenario.preset("paper")
>>> s.set("controller.kp", 60)
>>> r = cprrm.simulate(s)
>>> r.trace["x"]          # numpy array [m], one value per output sample
>>> r.summary["max_position_error_m"]
"""

from ._cprrm import (
    Result,
    Scenario,
    SimulationError,
    __version__,
    pose,
    simulate,
    sweep,
    workspace,
)

__all__ = [
    "Result",
    "Scenario",
    "SimulationError",
    "__version__",
    "pose",
    "simulate",
    "sweep",
    "workspace",
]
