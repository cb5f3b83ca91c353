"""Type stubs of cprrm (the Rust extension cprrm._cprrm)."""

from os import PathLike
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: A value for ``Scenario.set``: int, float, str, bool or a list of them.
Value = Union[int, float, str, bool, Sequence[Any], npt.NDArray[Any]]

#: ``f(t [s], measured, reference) -> voltages [V]``, one per cable.
#: ``measured``: ``theta`` [rad], ``thetadot`` [rad/s] (per cable); the
#: estimate from them, ``p`` [m], ``pdot`` [m/s] (and for a 6-DOF platform
#: ``orientation`` (a, b, c) [rad], ``omega`` [rad/s]); ``structure_matrix``
#: (n x 3 or n x 6, cables' wrench ``= structure_matrix.T @ T``) there; and
#: ``distribute``, a :class:`Distribute`. ``reference``: ``p``, ``pdot``,
#: ``pddot`` and per cable ``theta``, ``thetadot``, ``thetaddot``.
ControllerFn = Callable[
    [float, Dict[str, Any], Dict[str, npt.NDArray[np.float64]]],
    Union[Sequence[float], npt.NDArray[np.float64]],
]

class Distribute:
    """``measured["distribute"]`` of a Python controller: the tension
    distribution at the estimated pose, with the scenario's
    ``controller.tension_method`` (``unique`` for n = k) and tension limits."""

    def __call__(self, w: Sequence[float]) -> npt.NDArray[np.float64]:
        """Tensions [N], one per cable, with ``structure_matrix.T @ T = w``
        (``w``: the wrench [N] or [N, N m] the cables must exert on the
        carrier) within the limits; ValueError where none exist."""
        ...

class SimulationError(RuntimeError):
    """A run that stopped on an error; ``.trace`` and ``.summary`` hold
    what it recorded up to there."""

    trace: Dict[str, npt.NDArray[Any]]
    summary: Dict[str, Any]

class Scenario:
    """A scenario, as in a scenario TOML file (``docs/scenario.md``)."""

    @staticmethod
    def preset(name: str) -> "Scenario":
        """A built-in scenario: ``"paper"`` (the paper's 3-cable case study),
        ``"camera4"`` (a 4-cable point-mass camera robot) or ``"ipanema1"``
        (an 8-cable 6-DOF platform); ``cprrm scenario --preset NAME`` prints
        it with every key."""
    @staticmethod
    def from_file(path: Union[str, "PathLike[str]"]) -> "Scenario": ...
    @staticmethod
    def from_toml(text: str) -> "Scenario": ...
    def set(self, key: str, value: Value) -> None:
        """Set a dotted key (``controller.kp``, ``winch[2].r0_m``); ValueError
        with the CLI's message for an unknown key or a wrong type."""
    def validate(self) -> None: ...
    def to_toml(self) -> str: ...
    def copy(self) -> "Scenario": ...
    @property
    def name(self) -> str: ...
    @property
    def n_cables(self) -> int: ...

class Result:
    """The result of ``simulate``."""

    @property
    def trace(self) -> Dict[str, npt.NDArray[Any]]:
        """One numpy array per ``trace.csv`` column (float64; str for regions)."""
    @property
    def units(self) -> Dict[str, str]: ...
    @property
    def summary(self) -> Dict[str, Any]: ...
    @property
    def elapsed_s(self) -> float:
        """Wall time of the simulation in Rust [s]."""
    @property
    def controller_calls(self) -> int: ...
    def summary_text(self) -> str: ...
    def to_csv(self) -> str:
        """The CLI's ``trace.csv``, byte for byte."""
    def to_pandas(self) -> Any:
        """A pandas DataFrame of the trace (ImportError without pandas)."""
    def figures(self, format: str = "svg") -> Dict[str, bytes]:
        """Figures 3-19: stem -> SVG text (UTF-8 bytes) or PNG image."""

def simulate(scenario: Scenario, controller: Optional[ControllerFn] = None) -> Result:
    """Run a scenario; with ``controller``, a sampled-data Python controller
    at ``controller.period_s`` [s] (required)."""

def sweep(
    scenario: Scenario,
    vary: Mapping[str, Sequence[Value]],
    threads: Optional[int] = None,
    client: Optional[Any] = None,
) -> Dict[str, Union[List[Any], npt.NDArray[np.float64]]]:
    """The runs of the product of ``vary``, in parallel: a dict of columns.

    ``client``: a ``dask.distributed.Client`` (``Client(LocalCluster(...))``
    on this machine, ``Client("tcp://scheduler:8786")`` for a cluster) to
    run the runs on its workers; the columns are bit for bit the same."""

def optimize(
    scenario: Scenario,
    vary: Sequence[str],
    minimize: Optional[str] = None,
    maximize: Optional[str] = None,
    constraints: Sequence[str] = (),
    verdict: str = "ok",
    check: bool = False,
    budget: int = 100,
    seed: int = 1,
    threads: Optional[int] = None,
    workspace_resolution: int = 12,
    population: Optional[int] = None,
    client: Optional[Any] = None,
) -> Dict[str, Any]:
    """CMA-ES with IPOP restarts over ``vary`` (``"KEYS=LO:HI"``), as
    ``cprrm optimize``: ``history`` (columns), ``best`` (index or None),
    ``best_scenario``, ``restarts``, ``ending``. ``client``: a Dask client
    (as for :func:`sweep`) evaluating each generation on its workers, with
    the same history as the local run."""

def workspace(
    scenario: Scenario,
    n: int = 20,
    method: Optional[str] = None,
    metric: Optional[Union[str, Sequence[str]]] = None,
    resolution: Optional[Union[int, Tuple[int, int, int]]] = None,
) -> Dict[str, Any]:
    """The wrench-feasible volume [m^3] on ``n``^3 cells (3T, and 3R3T at
    the scenario's orientation). With ``metric`` (a name such as
    ``"capacity-margin"``, a list, or ``"all"``): ``grid``, numpy arrays
    over the ``resolution`` grid (default ``n``): ``x``, ``y``, ``z`` [m],
    ``feasible`` and one array per metric column (NaN where it does not
    exist), and ``metrics``, the column names."""

def import_robot(
    path: Union[str, "PathLike[str]"],
    cables: Optional[Union[str, "PathLike[str]"]] = None,
    name: Optional[str] = None,
) -> Dict[str, Any]:
    """A scenario from a WireX ``.wcrfx`` robot or a CASPR model (bodies or
    cables XML; ``cables`` the other file, default beside it), as ``cprrm
    import``: ``toml`` (for ``Scenario.from_toml``), ``unmapped`` (every
    value not mapped), ``notes`` (the values chosen), ``name``, ``pattern``,
    ``n_cables``, ``source``."""

def pose(
    scenario: Scenario,
    position: Sequence[float],
    method: Optional[str] = None,
    orientation: Optional[Sequence[float]] = None,
    wrench: Optional[Sequence[float]] = None,
    tension_limits: Optional[Tuple[float, float]] = None,
) -> Dict[str, Any]:
    """Lengths, structure matrix, tensions, feasibility and winch angles at
    rest; ``orientation`` (a, b, c) [rad] for a 3R3T platform, ``wrench``
    [N, N m] instead of gravity's (``A^T T = -wrench``), ``tension_limits`` (lo, hi) [N]."""
