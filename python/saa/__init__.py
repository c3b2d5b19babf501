"""saa from Python: campaigns, estimates, falsification, replays and the avoider contract check.

Every function calls the same C++ code as the `saa` command's subcommand of the same name, with
the GIL released while it flies, and gives the same results for the same arguments: reports
as dicts (the JSON documents the command writes), records as NumPy structured arrays (the
fields of the records file), traces and event timelines as NumPy arrays. Avoiders written in
Python (a class with `name`, `reset()` and `command(input)`) are registered with
`register_avoider` and then fly like the built-ins. docs/python.md is the guide.

A config is a path, a dict (a config as JSON would hold it) or None (the built-in default).
Bad input raises `ConfigError` (file, pointer and rule as attributes) or `InputError` before any
work; an output that cannot be written raises `OutputError`.
"""

import json
import os
import subprocess
import sys
import time
from typing import NamedTuple

import numpy as np

# The module's symbols are made global so that avoider plugins (load_plugin) resolve the engine
# in it, as they resolve it in the saa executable.
_flags = sys.getdlopenflags()
sys.setdlopenflags(_flags | os.RTLD_GLOBAL)
from . import _saa  # noqa: E402
sys.setdlopenflags(_flags)

InputError = _saa.InputError
ConfigError = _saa.ConfigError
OutputError = _saa.OutputError
AvoiderInput = _saa.AvoiderInput
__version__ = _saa.version()

__all__ = [
    "InputError", "ConfigError", "OutputError", "AvoiderInput", "load_campaign", "load_scenario", "sample", "replay",
    "campaign", "sweep", "estimate", "falsify", "register_avoider", "check_avoider", "avoiders", "load_plugin", "Campaign",
    "Sweep", "Replay", "Sample",
]


def _source(config):
    if config is None:
        return _saa.Source("", "", "")
    if isinstance(config, (str, os.PathLike)):
        path = os.fspath(config)
        if not path:
            raise InputError("config: an empty path (give None for the built-in default)")
        return _saa.Source(path, "", "")
    if isinstance(config, dict):
        try:
            text = json.dumps(config, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise InputError(f"config (a dict): not JSON: {e}") from None
        return _saa.Source("", text, "config (a dict)")
    raise TypeError(f"config must be a path, a dict or None, not {type(config).__name__}")


def _names(avoiders):
    if avoiders is None:
        return []
    if isinstance(avoiders, str):
        return [a for a in avoiders.split(",") if a]  # as the command splits --avoiders
    return list(avoiders)


def _overrides(encounters=None, first=None, seed=None, avoiders=None, perception=None):
    return _saa.Overrides(encounters or 0, first, seed, _names(avoiders), perception or "")


def _threads(threads):
    return _saa.max_threads() if threads is None else int(threads)


def _warn(message):
    print(f"saa: warning: {message}", file=sys.stderr)


def _array(columns):
    """A structured array from [(name, 1-D array)], one copy per column."""
    n = len(columns[0][1]) if columns else 0
    out = np.empty(n, dtype=[(name, values.dtype) for name, values in columns])
    for name, values in columns:
        out[name] = values
    return out


class _CampaignProgress:
    """The saa command's progress lines, one per tenth of the campaign, written to Python's
    sys.stderr (which a notebook shows) rather than the process's stderr (which it does not)."""

    def __init__(self, what):
        self.what, self.start, self.decile = what, time.monotonic(), 0

    def __call__(self, done, total):
        elapsed = time.monotonic() - self.start
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else 0.0
        decile = 10 * done // max(total, 1)
        if decile > self.decile or done == total:
            self.decile = decile
            print(f"{self.what}: {done}/{total} encounters, {rate:.1f} enc/s, ETA {eta:.0f} s", file=sys.stderr)


def _progress(progress, what):
    if progress is True:
        return _CampaignProgress(what)
    if progress is False or progress is None:
        return None
    if callable(progress):
        return progress
    raise TypeError("progress must be True, False or a callable")


def load_campaign(config=None, *, encounters=None, first=None, seed=None, avoiders=None, perception=None):
    """The campaign config as it would fly (every default filled in), validated as `saa campaign` validates it."""
    return json.loads(_saa.load_campaign(_source(config), _overrides(encounters, first, seed, avoiders, perception)))


def load_scenario(config=None, *, avoider=None, perception=None):
    """The scenario config as `saa replay` would fly it, validated."""
    return json.loads(_saa.load_scenario(_source(config), avoider or "", perception or ""))


class Sample(NamedTuple):
    x: dict  #: the model's parameters of the encounter, by name
    log_p: float  #: their log density under the model
    config: dict  #: the encounter as a replayable scenario config (saa sample writes the same)


def sample(config=None, k=0, *, seed=None, perception=None):
    """Encounter k of a campaign: its x, log p(x), and a scenario config that replays it."""
    c = json.loads(_saa.sample(_source(config), _overrides(seed=seed, perception=perception), int(k)))
    return Sample(c["encounter_model"]["x"], c["encounter_model"]["log_p"], c)


class Replay(NamedTuple):
    summary: dict  #: the saa.replay document (saa replay --json)
    events: np.ndarray  #: the event timeline: t_s, type, object, zone, mode
    trace: np.ndarray  #: the trace (saa replay --trace's columns), at full precision
    text: str  #: what saa replay prints


def _trace(columns, values):
    modes, zones = np.array(_saa.mode_names()), np.array(_saa.zone_names())
    dtype, cells = [], []
    for j, (name, kind) in enumerate(columns):
        col = values[:, j]
        if kind in ("number", "optional"):
            cells.append((name, col))
        elif kind == "integer":
            cells.append((name, col.astype(np.int64)))
        elif kind == "flag":
            cells.append((name, col != 0))
        elif kind == "mode":
            cells.append((name, modes[col.astype(np.int64)]))
        else:
            cells.append((name, zones[col.astype(np.int64)]))
    return _array(cells)


def replay(config=None, avoider=None, perception=None):
    """One encounter flown again: its summary, event timeline and trace (as saa replay)."""
    r = _saa.replay(_source(config), avoider or "", perception or "")
    summary = json.loads(r["summary"])
    events = summary["events"]
    timeline = _array([("t_s", np.array([e["t_s"] for e in events], dtype=np.float64)),
                       ("type", np.array([e["type"] for e in events], dtype=str)),
                       ("object", np.array([e.get("object", 0) for e in events], dtype=np.int64)),
                       ("zone", np.array([e.get("zone", "") for e in events], dtype=str)),
                       ("mode", np.array([e["mode"] for e in events], dtype=str))])
    return Replay(summary, timeline, _trace(r["trace_columns"], r["trace_values"]), r["text"])


class Campaign(NamedTuple):
    report: dict  #: the saa.report document (saa campaign --out)
    records: np.ndarray  #: one row per encounter and avoider, the records file's fields


def campaign(config=None, *, encounters=None, first=None, seed=None, avoiders=None, perception=None, threads=None,
             journal=None, resume=False, allow_other_build=False, stop_after=0, shard=None, records=None, progress=True):
    """Flies every avoider through the campaign's encounters, as saa campaign does.

    Ctrl-C stops it as the command's first signal does: no new run starts, every finished block
    is in the journal, and KeyboardInterrupt is raised; resume=True continues it. `records`
    also writes the records file; the returned records hold the same rows either way.
    """
    r = _saa.campaign(_source(config), _overrides(encounters, first, seed, avoiders, perception), _threads(threads),
                      os.fspath(journal) if journal else "", bool(resume), bool(allow_other_build), int(stop_after),
                      shard or "", os.fspath(records) if records else "", _progress(progress, "campaign"), _warn)
    if r["interrupted"]:
        raise KeyboardInterrupt("campaign stopped: every finished block is in the journal" if journal else
                                "campaign stopped (give journal= to make a campaign resumable)")
    return Campaign(json.loads(r["report"]), _array(r["records"]))


class Sweep(NamedTuple):
    report: dict  #: the saa.sweep document (saa sweep --out)
    records: np.ndarray  #: one row per point, encounter and avoider: the point, then the records file's fields


def sweep(sweep_file, *, threads=None, journal=None, resume=False, allow_other_build=False, shard=None, progress=True):
    """Flies every point of a sweep file (a path, or a dict whose base campaign path is relative to the
    working directory) on the same encounters, as saa sweep does: its report and every point's records.

    Ctrl-C stops it as it stops campaign(): every finished block is in the journal.
    """
    r = _saa.sweep(_source(sweep_file), _threads(threads), os.fspath(journal) if journal else "", bool(resume),
                   bool(allow_other_build), shard or "", _progress(progress, "sweep"), _warn)
    if r["interrupted"]:
        raise KeyboardInterrupt("sweep stopped: every finished block is in the journal" if journal else
                                "sweep stopped (give journal= to make a sweep resumable)")
    return Sweep(json.loads(r["report"]), _array(r["records"]))


def estimate(config=None, avoider=None, *, method="mc", relative_error=0.2, max_runs=100000, seed=None, perception=None,
             threads=None, journal=None, resume=False, allow_other_build=False, keep=10, ce_samples=1000, particles=200,
             kill=20, moves=5, mixture_samples=400, defensive=0.2, min_elites=5, max_components=12, progress=False):
    """P(collision) per encounter under the campaign's encounter model (saa estimate): the saa.estimate report."""
    if not avoider:
        raise InputError("estimate: give the avoider")
    o = _saa.EstimateOptions()
    o.relative_error, o.max_runs, o.keep_worst = float(relative_error), int(max_runs), int(keep)
    o.ce_samples, o.ams_particles, o.ams_kill, o.ams_moves = int(ce_samples), int(particles), int(kill), int(moves)
    o.mixture_samples, o.mixture_defensive = int(mixture_samples), float(defensive)
    o.mixture_min_elites, o.mixture_max_components = int(min_elites), int(max_components)
    if progress is True:
        def progress(line):
            print(f"estimate: {line}", file=sys.stderr)
    r = _saa.estimate(_source(config), _overrides(seed=seed, perception=perception), avoider, method, o, _threads(threads),
                      os.fspath(journal) if journal else "", bool(resume), bool(allow_other_build),
                      progress if callable(progress) else None, _warn)
    if r["interrupted"]:
        raise KeyboardInterrupt("estimate stopped before it finished: no report; every scored batch is in the journal"
                                if journal else "estimate stopped before it finished: no report")
    return json.loads(r["report"])


def falsify(config=None, *, avoider=None, differential=None, method="crs2", budget=2000, starts=4, keep=10,
            min_log_density=-float("inf"), density_penalty=0.5, seed=None, perception=None, threads=None):
    """The worst encounters of an avoider (or where A collides and B passes, differential="A,B"): saa.falsify."""
    o = _saa.FalsifyOptions()
    o.budget, o.starts, o.keep = int(budget), int(starts), int(keep)
    o.min_log_density, o.density_penalty = float(min_log_density), float(density_penalty)
    if differential is not None and not isinstance(differential, str):
        differential = ",".join(differential)
    names = _names(differential) if differential else [avoider or ""]
    return json.loads(_saa.falsify(_source(config), _overrides(seed=seed, perception=perception), avoider or "",
                                   differential or "", names, method, o, _threads(threads)))


def avoiders():
    """Every registered avoider: the built-ins, then plugins' and Python's in registration order."""
    return _saa.avoiders()


def load_plugin(path):
    """Loads an avoider plugin (as --plugin does); the names of the avoiders it registered."""
    return _saa.load_plugin(os.fspath(path))


_python_classes = {}


def register_avoider(cls):
    """Registers a Python avoider class under `cls.name` (usable as a decorator; returns cls).

    The class is called with no arguments for each run; `command(input)` receives an
    AvoiderInput and returns the desired horizontal velocity (vx, vy) in m/s; `reset()` (if
    defined) forgets state between encounters. Every call takes the GIL: with several threads,
    runs fly in parallel and take turns in Python. A Python avoider takes no config section.
    """
    _saa.register_avoider(cls)
    _python_classes[cls.name] = cls
    return cls


def _fresh_process(name):
    """Feeds lists of calls to `name` in a new Python process (check_avoider's `deterministic`)."""
    args = [sys.executable, "-m", "saa._feed", name]
    cls = _python_classes.get(name)
    if cls is not None:
        if cls.__module__ == "__main__" or "<locals>" in cls.__qualname__:
            return None  # a new process could not import it
        args += ["--class", f"{cls.__module__}:{cls.__qualname__}"]
    for path in _saa.plugin_paths():
        args += ["--plugin", path]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(p for p in sys.path if p))

    def run(lists):
        r = subprocess.run(args, input=lists, capture_output=True, text=True, env=env)
        if r.returncode != 0:
            raise OutputError(f"check_avoider: the second process failed (exit {r.returncode}): {r.stderr.strip()[-2000:]}")
        return r.stdout

    return run


def check_avoider(name, config=None, *, seed=1, cases=1000, shrink_budget=2000, fresh_process=True):
    """The avoider contract check (saa check-avoider NAME --json): the saa.check_avoider document.

    Each failing property's counterexample is included as the saa.avoider_case it would be
    written to. The `deterministic` property also compares with a fresh Python process when
    the avoider's class can be imported there (not one defined in __main__ or in a function).
    """
    feed = _fresh_process(name) if fresh_process else None
    return json.loads(_saa.check_avoider(name, _source(config), int(seed), int(cases), int(shrink_budget), feed))
