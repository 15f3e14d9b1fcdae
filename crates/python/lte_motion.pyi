"""lte_motion: bake optimal robot trajectories offline, deform them online with a sound torque
guarantee. The bindings call the crates the `deform` and `ocp-bake` binaries call; a report's
`to_dict()` is `deform --json`'s document."""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str
SCHEMA_VERSION: int

_Path = Union[str, PathLike]
_F64 = npt.NDArray[np.float64]
_Progress = Callable[[int, int, int, str], Any]

class Error(Exception):
    """A call without an answer: args[0] is the CLI's one-line message."""

    kind: str

class BadInput(Error):
    """Bad input (the CLI's exit code 2); kind == "BadInput"."""

class InternalError(Error):
    """An internal fault (the CLI's exit code 1); kind == "Internal"."""

class EntryInfo:
    """One entry's outline, from the library's index."""

    index: int
    name: str
    status: str  # "solved" or "failed"
    reason: Optional[str]
    objective: float
    problem: Dict[str, Any]

class Entry:
    """One entry's nodes, arrays of shape (N + 1, n); None where the kind has no such array
    (x/xd/xdd: planar3, q/qd/qdd: joint space) or the entry failed."""

    index: int
    name: str
    status: str
    t: Optional[_F64]
    x: Optional[_F64]
    xd: Optional[_F64]
    xdd: Optional[_F64]
    q: Optional[_F64]
    qd: Optional[_F64]
    qdd: Optional[_F64]
    tau: Optional[_F64]

class Library:
    """A trajectory library file of either kind."""

    @staticmethod
    def open(path: _Path) -> Library: ...
    @property
    def path(self) -> str: ...
    @property
    def kind(self) -> str:
        """ "planar3" or "joint". """
    @property
    def robot(self) -> str: ...
    @property
    def robot_fingerprint(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> Optional[List[str]]: ...
    @property
    def entries(self) -> List[EntryInfo]: ...
    def entry(self, key: Union[str, int]) -> Entry: ...
    def __len__(self) -> int: ...

class Report:
    """The answer to one Session.deform, of either library kind (`kind`): verdict, margins,
    per-interval bounds (one row per interval of the superimposed grid, one column per joint,
    in `joint_names` order), the entry, the fallbacks' record (planar3). An attribute of the
    other kind raises AttributeError naming the one to use."""

    @property
    def kind(self) -> str:
        """ "planar3" or "joint". """
    @property
    def feasible(self) -> bool: ...
    @property
    def verdict(self) -> Dict[str, Any]:
        """The JSON document's verdict: {"kind": "feasible" | "torque_limit" | "workspace"
        (planar3) | "joint_limit" | "tracking_unbounded" (joint space), ...details}; `joint`
        is 0-based into joint_names."""
    @property
    def verdict_line(self) -> str: ...
    @property
    def undecided(self) -> bool: ...
    @property
    def margin(self) -> float: ...
    @property
    def decided_by(self) -> str: ...
    @property
    def binding(self) -> Optional[Dict[str, Any]]: ...
    @property
    def motion_time(self) -> float: ...
    @property
    def segments(self) -> int: ...
    @property
    def entry(self) -> str: ...
    @property
    def entry_index(self) -> int: ...
    @property
    def selected_by(self) -> str: ...
    @property
    def rescued(self) -> bool: ...
    @property
    def fallback(self) -> Optional[Dict[str, Any]]: ...
    @property
    def joint_names(self) -> List[str]:
        """planar3: ["joint 1", "joint 2", "joint 3"]; a chain: its robot file's names."""
    @property
    def tau_max(self) -> _F64:
        """(n,)"""
    @property
    def t0(self) -> _F64: ...
    @property
    def t1(self) -> _F64: ...
    @property
    def tau_paper(self) -> _F64: ...
    @property
    def margins(self) -> _F64:
        """(intervals, n): tau_max minus the sound bound."""
    @property
    def relative_margins(self) -> _F64: ...
    # planar3 only
    @property
    def tau_sound(self) -> _F64: ...
    @property
    def tau_paper_joint(self) -> _F64: ...
    @property
    def q2_range(self) -> _F64: ...
    @property
    def e(self) -> _F64: ...
    @property
    def edot(self) -> _F64: ...
    @property
    def u(self) -> _F64: ...
    # joint space only: (intervals, n), and (n,) for the tracking bounds
    @property
    def torque_lo(self) -> _F64: ...
    @property
    def torque_hi(self) -> _F64: ...
    @property
    def tau_bound(self) -> _F64:
        """max(|torque_lo|, |torque_hi|), the sound torque bound."""
    @property
    def q_lo(self) -> _F64: ...
    @property
    def q_hi(self) -> _F64: ...
    @property
    def qd_abs(self) -> _F64: ...
    @property
    def qdd_abs(self) -> _F64: ...
    @property
    def e_max(self) -> _F64: ...
    @property
    def edot_max(self) -> _F64: ...
    @property
    def u_max(self) -> _F64: ...
    def sample(self, rate: float) -> Tuple[_F64, _F64, _F64, _F64, _F64]:
        """(t, q, qdot, qddot, tau) at `rate` Hz, as `deform --emit` samples: (rows,) and
        (rows, n)."""
    def to_dict(self) -> Dict[str, Any]:
        """deform --json's document of the library's kind (same keys and values)."""
    def to_json(self) -> str: ...

class Session:
    """A robot and its open library (planar3 or joint space), queried many times; usable
    from several threads. The robot is the one the library carries; `robot`, when given,
    must be that robot (an older library without one needs it)."""

    def __init__(self, library: Union[Library, _Path], robot: Optional[_Path] = None) -> None: ...
    @property
    def kind(self) -> str: ...
    @property
    def robot(self) -> str: ...
    @property
    def robot_file(self) -> str: ...
    @property
    def library_file(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_names(self) -> List[str]: ...
    @property
    def tau_max(self) -> _F64: ...
    def deform(
        self,
        goal: Optional[Sequence[float]] = None,
        start: Optional[Sequence[float]] = None,
        time: Optional[float] = None,
        disturbance: Optional[float] = None,
        gains: Union[None, Tuple[Sequence[float], Sequence[float]], Dict[str, Sequence[float]]] = None,
        segments: Optional[int] = None,
        fallbacks: Union[None, str, Sequence[str]] = None,
        allow_retime: bool = False,
        entry: Union[None, str, int] = None,
        split_depth: Optional[int] = None,
        split_tolerance: Optional[float] = None,
        refine_budget: Optional[int] = None,
        bound: Optional[str] = None,
        goal_pose: Optional[Sequence[float]] = None,
        goal_twist: Optional[Sequence[float]] = None,
    ) -> Report:
        """planar3: goal/start are (x, y, phi, xdot, ydot, phidot), goal required. Joint
        space: goal/start are 2n numbers (--goal-q, --start-q), or goal_pose (+ goal_twist);
        disturbance is --d-bar; gains, fallbacks, allow_retime, split_* and bound are
        planar3's and raise BadInput."""

class BakeResult:
    path: str
    kind: str
    entries: int
    solved: int
    failed: List[Tuple[str, str]]
    reused: int
    solve_time: float

class CheckResult:
    passed: bool
    structure: Optional[str]
    entries: int
    checked: int
    results: List[Tuple[str, List[str], str]]
    @property
    def drifted(self) -> List[Tuple[str, List[str]]]: ...
    def __bool__(self) -> bool: ...

def bake(
    spec: _Path,
    out: _Path,
    jobs: Optional[int] = None,
    progress: Optional[_Progress] = None,
    resume: bool = False,
) -> BakeResult:
    """Bakes the spec's library into `out` (ocp-bake --config SPEC --out OUT)."""

def check(
    library: Union[Library, _Path],
    spec: _Path,
    sample: Optional[int] = None,
    jobs: Optional[int] = None,
    progress: Optional[_Progress] = None,
) -> CheckResult:
    """Re-solves entries and compares (ocp-bake check LIB --config SPEC --sample K)."""
