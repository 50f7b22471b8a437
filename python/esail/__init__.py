"""esail: radial deployment of electric solar wind sail tethers (Li, Zhu, Du 2021).

The simulator of the ``esail`` command line, as a library. A run releases the GIL, so
several runs can go at once in threads or processes::

    import esail
    r = esail.run("E", set={"integrator.t_end_s": 20.0})
    r.status, r.summary["steps"]
    r.timeseries["alpha_deg_1"]          # numpy float64 array, columns as timeseries.csv
    df = r.to_pandas()                   # when pandas is installed

Cases are nested dicts with the structure of a case file (``esail.case("E")``,
``esail.load(path)``, ``esail.dumps(case)``). Bad input raises :class:`CaseError` with the
CLI's checks and wording; a numerical failure raises :class:`SimulationError` carrying the
partial :class:`Result`; Ctrl-C raises ``KeyboardInterrupt`` after the current step.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import _esail

__all__ = [
    "CaseError",
    "Result",
    "SimulationError",
    "case",
    "cases",
    "dumps",
    "load",
    "resume",
    "run",
]


class CaseError(ValueError):
    """A case that cannot be run: unknown key, wrong type, value out of range, bad TOML.

    The message is the CLI's. ``field`` is the dotted key it is about
    (``"tether.diameter_m"``, ``"jam[0].time_s"``), or None when it is not about one key
    (malformed TOML, an unknown built-in case).
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


class SimulationError(RuntimeError):
    """A run that failed numerically (Newton did not converge even with halved steps).

    ``result`` holds what was computed up to the failure (status ``"failed"``); the
    message says where and why.
    """

    def __init__(self, message: str, result: "Result") -> None:
        super().__init__(message)
        self.result = result


def _arrays(raw: Mapping[str, bytearray] | None) -> dict[str, np.ndarray] | None:
    if raw is None:
        return None
    # A view of the bytearray, no copy; writable since a bytearray is.
    return {name: np.frombuffer(b, dtype=np.float64) for name, b in raw.items()}


class Result:
    """The outcome of :func:`run` or :func:`resume`.

    Attributes:
        summary: what ``summary.json`` holds (status, t_final_s, steps, wrap, Newton
            statistics, wall time, message).
        status: ``"completed"``, ``"wrapped"`` or ``"failed"``.
        wrap: the wrap event (tether, time_s, length_m, angle) or None.
        timeseries: column name -> float64 array, the columns of ``timeseries.csv`` in its
            order (one row per output interval).
        geometry: column name -> float64 array of ``geometry.csv`` (node positions in the
            hub frame), or None when the case has no ``output.geometry_interval_s``.
        out: the run directory, or None for a run kept in memory.
    """

    def __init__(self, summary: dict[str, Any], timeseries: dict[str, np.ndarray],
                 geometry: dict[str, np.ndarray] | None, out: Path | None) -> None:
        self.summary = summary
        self.timeseries = timeseries
        self.geometry = geometry
        self.out = out

    @property
    def status(self) -> str:
        return self.summary["status"]

    @property
    def wrap(self) -> dict[str, Any] | None:
        return self.summary.get("wrap")

    def to_pandas(self, which: str = "timeseries"):
        """The timeseries (or ``which="geometry"``) as a pandas DataFrame, same column names
        in the same order. Needs pandas."""
        import pandas as pd

        if which not in ("timeseries", "geometry"):
            raise ValueError(f"which must be 'timeseries' or 'geometry', found {which!r}")
        data = self.timeseries if which == "timeseries" else self.geometry
        if data is None:
            raise ValueError(f"this run has no {which} output")
        return pd.DataFrame(data)

    def __repr__(self) -> str:
        rows = len(next(iter(self.timeseries.values()), []))
        return (f"<esail.Result case {self.summary.get('case')!r} {self.status} at "
                f"t = {self.summary.get('t_final_s')} s, {rows} rows>")


def _result(raw: tuple, out: Path | None) -> Result:
    summary_json, ts, geo = raw
    result = Result(json.loads(summary_json), _arrays(ts), _arrays(geo), out)
    if result.status == "failed":
        raise SimulationError(f"numerical failure: {result.summary['message']}", result)
    return result


def cases() -> dict[str, str]:
    """The built-in cases (A-J of the paper): name -> description."""
    return dict(_esail.cases())


def case(name: str) -> dict[str, Any]:
    """A built-in case as a nested dict (the structure of its TOML file, every key written).
    An unknown name raises CaseError."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a str, not {type(name).__name__}")
    return _esail.builtin(name)


def load(path: str | os.PathLike) -> dict[str, Any]:
    """Read a case file (TOML) into a nested dict. Keys and types are checked (CaseError);
    ranges are checked when it runs. A missing file raises FileNotFoundError."""
    return _esail.load(Path(path))


def dumps(case: Mapping[str, Any]) -> str:
    """A case dict as TOML text that ``esail run FILE`` and :func:`load` read back."""
    if not isinstance(case, Mapping):
        raise TypeError(f"case must be a dict, not {type(case).__name__}")
    return _esail.dumps(dict(case))


def _names() -> list[str]:
    return [name for name, _ in _esail.cases()]


def _source(case: Any) -> tuple[str, Any]:
    if isinstance(case, Mapping):
        return "dict", dict(case)
    if isinstance(case, (str, os.PathLike)):
        if isinstance(case, str) and case.strip().upper() in _names():
            return "name", case
        path = Path(case)
        if not path.is_file():
            raise FileNotFoundError(
                2, f"no such case file (nor a built-in case: {', '.join(_names())})", str(path))
        return "file", str(path)
    raise TypeError(
        f"case must be a dict, a built-in case name or a path, not {type(case).__name__}")


def _sets(set: Mapping[str, Any] | None) -> dict[str, Any]:
    if set is None:
        return {}
    if not isinstance(set, Mapping):
        raise TypeError(f"set must be a dict of dotted keys to values, not {type(set).__name__}")
    return dict(set)


def _threads(threads: Any) -> int | None:
    if threads is None:
        return None
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be a positive integer or None, found {threads!r}")
    return threads


def run(case: Mapping[str, Any] | str | os.PathLike, out: str | os.PathLike | None = None,
        set: Mapping[str, Any] | None = None, threads: int | None = None,
        progress: bool = False, force: bool = False) -> Result:
    """Run a case and return its :class:`Result`.

    Args:
        case: a case dict (as :func:`case` or :func:`load` give), a built-in case name
            (``"A"`` to ``"J"``, any letter case), or the path of a TOML case file.
        out: None keeps everything in memory; a directory path writes the usual run
            directory there (``case.toml``, ``timeseries.csv``, ``summary.json``,
            checkpoint, ...) exactly as ``esail run --out`` does, and the result is read
            back from it.
        set: overrides by dotted key, the same as ``--set``:
            ``{"integrator.t_end_s": 50.0, "thrust.force_n": 0.01}``.
        threads: worker threads for the run's per-tether work, as the CLI's ``--threads``
            (None: the machine's cores; more than that are capped with a RuntimeWarning).
            The results are bit-identical for every count. Small sails step on one thread
            whatever the count; several runs at once go in threads or processes (the GIL is
            released while a run steps).
        progress: draw a progress bar on stderr (when it is a terminal).
        force: with ``out``, replace a run already in that directory (esail's files only),
            as ``--force`` does; without it such a directory raises FileExistsError.

    Raises:
        CaseError: an unknown key, a value of the wrong type (in the case or in ``set``)
            or out of range; ``.field`` names the dotted key.
        SimulationError: a numerical failure; ``.result`` holds the partial result.
        TypeError: ``case`` is not a dict, str or path.
        FileNotFoundError: ``case`` names neither a built-in case nor an existing file.
        KeyboardInterrupt: Ctrl-C, after the current step; with ``out`` the directory is
            left valid with a checkpoint and status ``interrupted`` (see :func:`resume`).
    """
    threads = _threads(threads)
    kind, value = _source(case)
    sets = _sets(set)
    if out is not None:
        out = Path(out)
        if out.exists() and not out.is_dir():
            raise NotADirectoryError(20, "exists and is not a directory", str(out))
    raw = _esail.run(kind, value, sets, out, bool(force), bool(progress), threads)
    return _result(raw, out)


def resume(dir: str | os.PathLike, set: Mapping[str, Any] | None = None,
           progress: bool = False, threads: int | None = None) -> Result:
    """Continue a stopped (interrupted, killed or checkpointed) run directory from its last
    checkpoint, bit for bit as if it had not stopped, as ``esail resume`` does.

    ``set`` may change only the end time and the output intervals
    (``{"integrator.t_end_s": 1500.0}`` extends a run); any other change raises ValueError.
    A run with nothing left to do returns its result as it is. The result holds the whole
    run, read back from the directory. ``threads`` as for :func:`run`.
    """
    threads = _threads(threads)
    path = Path(dir)
    if not path.exists():
        raise FileNotFoundError(2, "no such run directory", str(path))
    if not path.is_dir():
        raise NotADirectoryError(20, "not a run directory", str(path))
    return _result(_esail.resume(path, _sets(set), bool(progress), threads), path)
