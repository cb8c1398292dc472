"""The benchmark's records: one solver on one capture (:class:`RunRecord`) and a finished benchmark
(:class:`BenchResult`).

Data only, shared by the runner (:mod:`.runner`, which fills them) and the report (:mod:`.report`,
which writes them), so that neither imports the other.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .suite import CaptureSpec

#: An object whose estimate moves less than this from its first pose (m, deg) counts as still.
MOVE_M = 1e-3
MOVE_DEG = 0.1


@dataclass
class RunRecord:
    """One solver on one capture.

    ``status`` is ``"ok"`` or ``"failed"`` (then ``message`` says why, ``measures`` is empty);
    ``measures`` maps a measure name (every key of ``Metrics.overall``, then
    ``objects.<name>.e_obj_cm`` / ``.contact_gap_cm``, then ``runtime_s``, ``frames``, ``fps``) to
    a finite number or None, ``reasons`` says why for each None; ``runtime_s`` is the solver's
    wall time (s), ``fps`` body frames per second of it; ``result_dir`` the written result folder.
    """

    solver: str
    capture: str
    status: str
    message: str = ""
    measures: dict[str, float | None] = field(default_factory=dict)
    reasons: dict[str, str] = field(default_factory=dict)
    runtime_s: float | None = None
    frames: int | None = None
    fps: float | None = None
    result_dir: str | None = None
    #: Largest motion of any estimated object from its first pose: (metres, degrees); None when
    #: the result has no object. A solver whose objects never move satisfies motion constraints
    #: trivially, and the summary does not rank it on them.
    object_motion: tuple[float, float] | None = None

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @property
    def moves_object(self) -> bool | None:
        """Whether the solver moved an object (more than :data:`MOVE_M` or :data:`MOVE_DEG`)."""
        if self.object_motion is None:
            return None
        return self.object_motion[0] > MOVE_M or self.object_motion[1] > MOVE_DEG


@dataclass
class BenchResult:
    """A finished benchmark: its records (capture order, then solver order) and the files written.

    :meth:`failures` lists the failed runs (empty when every run succeeded).
    """

    suite: str
    out_dir: Path
    solvers: tuple[str, ...]
    captures: list[CaptureSpec]
    records: list[RunRecord]
    skipped: list[str]
    meta: dict = field(default_factory=dict)
    csv_path: Path | None = None
    json_path: Path | None = None
    summary_path: Path | None = None

    def failures(self) -> list[RunRecord]:
        """The runs that failed, in record order (each with its ``message``)."""
        return [r for r in self.records if not r.ok]
