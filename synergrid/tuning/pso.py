"""The dissertation's particle swarm optimiser: appendix E ``psomax``, faithfully.

:func:`psomax` is the appendix-E algorithm (docs/theory.md §6, the code is
authoritative): it MAXIMISES a fitness.  Its rules, each kept on purpose:

* constriction factor K = 2 / |2 - phi - sqrt(phi^2 - 4 phi)| with phi = c1 + c2 > 4;
* initial positions uniform in the bounds; velocity limit per parameter vk = (spread of
  the INITIAL swarm) / n, initial velocities uniform in [-vk, vk];
* ONE pair (r1, r2) per iteration, shared by every particle and parameter;
* a velocity update outside [-vk, vk] and a position update outside the bounds are
  REJECTED coordinate by coordinate (the old value is kept), not clipped;
* personal and global bests change only on a strictly larger fitness; the global best is
  the first particle holding the largest personal best;
* the run stops after ``tmax`` iterations (the initial swarm is iteration 1) or when the
  global best has not improved for more than ``M`` consecutive iterations.

The random numbers are drawn in the order of the MATLAB code (all positions parameter by
parameter, then all velocities, then r1, r2 per iteration) from a seeded
``numpy.random.Generator``.  Options beyond the dissertation, off by default:
``random="particle"`` (r1, r2 drawn per particle and parameter) and ``limit="clip"``
(out-of-range updates clipped to the range instead of rejected).

:func:`pso` is the minimisation API: it minimises a cost J by running psomax on the
fitness -J (docs/theory.md §S C8: any strictly decreasing transform gives the same swarm).  The
objective receives the whole swarm, an (n, p) array, and returns n costs, so that a
swarm is one batched simulation; an :class:`~synergrid.tuning.executors.Executor`
decides where it runs.  With ``checkpoint=DIR`` the full state is written atomically
after every iteration and :func:`resume` continues it to the same result.
"""

from __future__ import annotations

import math
import sys
import time
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

if TYPE_CHECKING:  # scipy.optimize costs ~0.4 s to import; every CLI command loads this module
    from scipy.optimize import OptimizeResult

from synergrid.tuning import checkpoint as ckpt
from synergrid.tuning.errors import TuningError
from synergrid.tuning.executors import Executor, make_executor

#: Hyper-parameters proposed in docs/theory.md §6 [A]: c1 = c2 = 2.05, n = 20, tmax = 50, M = 15.
C1 = C2 = 2.05
PARTICLES = 20
TMAX = 50
STALL = 15

#: The negated fitness of :func:`pso` (J minimised as psomax maximises -J).
_NEGATE = "negate"


def constriction(c1: float, c2: float) -> float:
    """Clerc's constriction factor K = 2 / |2 - phi - sqrt(phi^2 - 4 phi)|, phi = c1 + c2 > 4."""
    phi = float(c1) + float(c2)
    if not phi > 4.0:
        raise TuningError(f"the constriction factor needs c1 + c2 > 4, got {phi:g}")
    return 2.0 / abs(2.0 - phi - math.sqrt(phi * phi - 4.0 * phi))


def pso(objective: Callable[[np.ndarray], np.ndarray], bounds, *, particles: int = PARTICLES,
        tmax: int = TMAX, stall: int = STALL, c1: float = C1, c2: float = C2,
        seed: int | np.random.Generator | None = None, random: str = "shared",
        limit: str = "reject", executor: Executor | str | None = None,
        checkpoint: str | None = None, progress: bool | None = None,
        callback: Callable[[dict], None] | None = None,
        names: Sequence[str] | None = None) -> OptimizeResult:
    """Minimise ``objective`` over the box ``bounds`` with the appendix-E PSO.

    Parameters
    ----------
    objective : maps an (n, p) array of parameter vectors to n costs J (no NaN).
    bounds : (p, 2) array of [min, max] per parameter.
    particles, tmax, stall, c1, c2 : n, tmax, M, c1, c2 of psomax (docs/theory.md §6 defaults).
    seed : seed (or Generator) of the random stream; the same seed gives the same run.
    random : ``"shared"`` (one r1, r2 per iteration, psomax) or ``"particle"``.
    limit : ``"reject"`` (psomax) or ``"clip"`` for out-of-range updates.
    executor : where the swarm is evaluated (an Executor, or ``"serial"``,
        ``"processes"``, ``"dask"``, ``"dask:ADDRESS"``); default serial.
    checkpoint : directory to write the full state into after every iteration.
    progress : tqdm bar on stderr (iteration, best J, evaluations/s); None = on a terminal.
    callback : called after every iteration with a snapshot of the state (see
        :func:`state_snapshot`: arrays ``x``, ``v``, ``x_best``, ``J_best``, ...).
    names : parameter names, kept in the result and the checkpoint.

    Returns
    -------
    OptimizeResult with ``x`` (the global-best position), ``fun`` (its J), ``history``
    (best J after each iteration, the initial swarm first), ``nit`` (iterations, counting
    the initial swarm), ``nfev`` (cost evaluations), ``stop`` (``"tmax"`` or
    ``"stall"``), ``message``, ``success``, ``swarm`` and ``swarm_J`` (final personal
    bests and their costs), ``names``.
    """
    settings = _settings(bounds, particles, tmax, stall, c1, c2, random, limit, names, _NEGATE)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return _drive(objective, settings, None, rng, executor, checkpoint, progress, callback)


def psomax(fitness: Callable[[np.ndarray], np.ndarray], bounds, *, particles: int = PARTICLES,
           tmax: int = TMAX, stall: int = STALL, c1: float = C1, c2: float = C2,
           seed: int | np.random.Generator | None = None, random: str = "shared",
           limit: str = "reject", executor: Executor | str | None = None,
           callback: Callable[[dict], None] | None = None) -> OptimizeResult:
    """Maximise ``fitness`` exactly as appendix E's ``psomax`` (arguments as :func:`pso`).

    The result's ``fun`` and ``history`` are fitness values (larger is better).
    """
    settings = _settings(bounds, particles, tmax, stall, c1, c2, random, limit, None, None)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    return _drive(fitness, settings, None, rng, executor, None, False, callback)


def resume(directory: str, objective: Callable[[np.ndarray], np.ndarray], *,
           executor: Executor | str | None = None, progress: bool | None = None,
           callback: Callable[[dict], None] | None = None) -> OptimizeResult:
    """Continue the :func:`pso` run checkpointed in ``directory`` with the same ``objective``.

    The settings, swarm and random stream come from the checkpoint, so the run ends
    exactly as the uninterrupted one would have (for a deterministic objective); it keeps
    writing its checkpoint into ``directory``.
    """
    saved = ckpt.read_state(directory)
    try:
        settings = saved["settings"]
        state = {k: (np.asarray(v, dtype=float) if k in _ARRAYS else v)
                 for k, v in saved["state"].items()}
        rng = np.random.Generator(getattr(np.random, saved["rng"]["bit_generator"])())
        rng.bit_generator.state = saved["rng"]
    except (KeyError, TypeError, AttributeError, ValueError) as exc:
        raise TuningError(f"{ckpt.state_path(directory)}: incomplete checkpoint ({exc})") from None
    settings = _settings(settings["bounds"], settings["particles"], settings["tmax"],
                         settings["stall"], settings["c1"], settings["c2"], settings["random"],
                         settings["limit"], settings["names"], settings["fitness"])
    return _drive(objective, settings, state, rng, executor, directory, progress, callback)


def state_snapshot(state: dict) -> dict:
    """A copy of the run state as plain arrays: positions ``x`` (n, p), velocities ``v``,
    personal bests ``x_best``/``F_best`` (fitness, larger is better), global best
    ``g``/``G``, stall counter ``m``, iteration ``t``, ``history``, ``nfev``."""
    return {k: (np.array(v) if isinstance(v, np.ndarray) else
                list(v) if isinstance(v, list) else v) for k, v in state.items()}


# ---------------------------------------------------------------------- the algorithm
_ARRAYS = ("x", "v", "vk", "x_best", "F_best", "g")


def _settings(bounds, particles, tmax, stall, c1, c2, random, limit, names, fitness) -> dict:
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] == 0:
        raise TuningError(f"bounds must be a (p, 2) array of [min, max] rows, got shape {b.shape}")
    bad = np.flatnonzero(~(np.isfinite(b).all(axis=1) & (b[:, 0] < b[:, 1])))
    if bad.size:
        label = names[bad[0]] if names is not None and len(names) == len(b) else f"row {bad[0] + 1}"
        raise TuningError(f"bounds of {label} must be finite with min < max, "
                          f"got {b[bad[0]].tolist()}")
    for value, name, least in ((particles, "particles", 2), (tmax, "tmax", 1), (stall, "stall", 0)):
        if int(value) != value or value < least:
            raise TuningError(f"{name} must be an integer >= {least}, got {value!r}")
    constriction(c1, c2)
    if random not in ("shared", "particle"):
        raise TuningError(f"random must be 'shared' (psomax) or 'particle', got {random!r}")
    if limit not in ("reject", "clip"):
        raise TuningError(f"limit must be 'reject' (psomax) or 'clip', got {limit!r}")
    if names is not None and len(names) != len(b):
        raise TuningError(f"{len(names)} parameter names for {len(b)} bounds")
    return {"bounds": b.tolist(), "particles": int(particles), "tmax": int(tmax),
            "stall": int(stall), "c1": float(c1), "c2": float(c2), "random": random,
            "limit": limit, "names": list(names) if names is not None else None,
            "fitness": fitness}


def _initial(settings: dict, rng: np.random.Generator, fitness: Callable) -> dict:
    """Iteration 1 of psomax: random swarm, velocity limits, first evaluation and bests."""
    b = np.asarray(settings["bounds"])
    lo, hi = b[:, 0], b[:, 1]
    p, n = b.shape[0], settings["particles"]
    x = (lo[:, None] + (hi - lo)[:, None] * rng.random((p, n))).T
    vk = (x.max(axis=0) - x.min(axis=0)) / n
    v = (-vk[:, None] + 2.0 * vk[:, None] * rng.random((p, n))).T
    F = fitness(x)
    k = int(np.argmax(F))
    return {"t": 1, "m": 0, "x": x, "v": v, "vk": vk, "x_best": x.copy(), "F_best": F.copy(),
            "g": x[k].copy(), "G": float(F[k]), "history": [float(F[k])], "nfev": n,
            "stop": None}


def _step(settings: dict, state: dict, rng: np.random.Generator, fitness: Callable) -> None:
    """One psomax iteration, in place: velocities, positions, evaluation, bests, stall."""
    b = np.asarray(settings["bounds"])
    lo, hi = b[:, 0], b[:, 1]
    K = constriction(settings["c1"], settings["c2"])
    c1, c2 = settings["c1"], settings["c2"]
    x, v, vk, xs = state["x"], state["v"], state["vk"], state["x_best"]
    state["t"] += 1
    if settings["random"] == "shared":
        r1, r2 = rng.random(), rng.random()
    else:
        r1, r2 = rng.random((2,) + x.shape)
    v_new = K * (v + c1 * r1 * (xs - x) + c2 * r2 * (state["g"] - x))
    if settings["limit"] == "reject":
        v = np.where((v_new >= -vk) & (v_new <= vk), v_new, v)
        x_new = x + v
        x = np.where((x_new >= lo) & (x_new <= hi), x_new, x)
    else:
        v = np.clip(v_new, -vk, vk)
        x = np.clip(x + v, lo, hi)
    F = fitness(x)
    state["nfev"] += x.shape[0]
    better = F > state["F_best"]
    state["F_best"] = np.where(better, F, state["F_best"])
    state["x_best"] = np.where(better[:, None], x, xs)
    state["x"], state["v"] = x, v
    best = float(state["F_best"].max())
    if best > state["G"]:
        state["m"] = 0
        state["G"] = best
        state["g"] = state["x_best"][int(np.argmax(state["F_best"]))].copy()
    else:
        state["m"] += 1
    state["history"].append(state["G"])


def _drive(objective, settings, state, rng, executor, directory, progress,
           callback) -> OptimizeResult:
    """Run (or continue) psomax to its stop, evaluating through ``executor``."""
    negate = settings["fitness"] == _NEGATE
    own = not isinstance(executor, Executor)
    runner = make_executor(executor)
    counter = {"evals": 0, "seconds": 0.0}

    def fitness(X: np.ndarray) -> np.ndarray:
        started = time.perf_counter()
        J = runner.evaluate(objective, X)
        counter["evals"] += X.shape[0]
        counter["seconds"] += time.perf_counter() - started
        return -J if negate else J

    bar = _progress_bar(progress, settings["tmax"], 0 if state is None else state["t"])
    try:
        if state is None:
            state = _initial(settings, rng, fitness)
            _after_iteration(settings, state, rng, directory, callback)
        _show(bar, state, counter, negate)
        while state["stop"] is None:
            if state["t"] >= settings["tmax"]:
                state["stop"] = "tmax"
            elif state["m"] > settings["stall"]:
                state["stop"] = "stall"
            else:
                _step(settings, state, rng, fitness)
                _show(bar, state, counter, negate)
            _after_iteration(settings, state, rng, directory,
                             callback if state["stop"] is None else None)
    finally:
        if bar is not None:
            bar.close()
        if own:
            runner.close()
    return _result(settings, state, negate)


def _after_iteration(settings, state, rng, directory, callback) -> None:
    if directory is not None:
        ckpt.write_state(directory, {
            "settings": settings,
            "state": {k: (v.tolist() if isinstance(v, np.ndarray) else v)
                      for k, v in state.items()},
            "rng": rng.bit_generator.state})
    if callback is not None:
        callback(state_snapshot(state))


def _progress_bar(progress: bool | None, total: int, done: int):
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm
    return tqdm(total=total, initial=done, unit="it", desc="pso", file=sys.stderr, leave=False)


def _show(bar, state: dict, counter: dict, negate: bool) -> None:
    if bar is None:
        return
    bar.n = state["t"]
    rate = counter["evals"] / counter["seconds"] if counter["seconds"] > 0 else float("nan")
    best = -state["G"] if negate else state["G"]
    bar.set_postfix_str(f"best J {best:.6g}, {rate:.0f} eval/s", refresh=True)


def _result(settings: dict, state: dict, negate: bool) -> OptimizeResult:
    from scipy.optimize import OptimizeResult

    sign = -1.0 if negate else 1.0
    stop = state["stop"]
    message = (f"stopped after tmax = {settings['tmax']} iterations" if stop == "tmax" else
               f"the best value did not improve for more than {settings['stall']} iterations")
    order = np.argsort(-np.asarray(state["F_best"]), kind="stable")
    return OptimizeResult(
        x=np.array(state["g"]), fun=sign * state["G"],
        history=sign * np.asarray(state["history"]), nit=state["t"], nfev=state["nfev"],
        stop=stop, message=message, success=True, names=settings["names"],
        swarm=np.asarray(state["x_best"])[order], swarm_J=sign * np.asarray(state["F_best"])[order])
