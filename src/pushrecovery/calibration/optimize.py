"""Calibrate model parameters on measured trials: PSO (the reference's) or CMA-ES.

:func:`calibrate` minimises :func:`pushrecovery.calibration.cost.particle_costs` over the
named parameters, the others keeping the values of ``base_params``.

PSO
---
pyswarms' ``GlobalBestPSO`` with the reference's options (c1 = c2 = 0.4, w = 0.9; star
topology, periodic boundary handling, unclamped velocities), bounds from
:func:`pushrecovery.params.bounds_of` (or ``bounds``), initial positions uniform in the
bounds from ``numpy.random.default_rng(seed)``. The optimizer is driven one iteration at
a time through its own backend (``compute_pbest``, ``Star.compute_gbest``,
``compute_velocity``, ``compute_position``), in the order of ``GlobalBestPSO.optimize``.
Calling ``optimize(f, iters=1)`` in a loop would not do: every call resets the personal
best costs to infinity, so the swarm would forget its personal bests between iterations.

After every iteration a checkpoint (JSON: positions, velocities, personal and global
bests, cost history, iteration count, RNG state and a fingerprint of the problem) is
written atomically (temporary file, then ``os.replace``); ``resume=True`` continues from
an existing checkpoint, refusing one written for another problem. The fingerprint (a
hash) decides; beside it the checkpoint keeps a summary of the problem (``problem``:
trial labels, names, bounds, seed, ..., the parameter and weight values), from which the
refusal names what differs (``seed 0 there, 3 now``).

Determinism. pyswarms draws its random numbers from numpy's *global* legacy RNG
(``np.random.uniform`` for r1 and r2 in ``compute_velocity``, ``np.random.random_sample``
for the initial velocities). The calibration keeps its own ``RandomState(seed)`` state
and swaps it into the global RNG only while pyswarms code runs, then takes the advanced
state back and restores the caller's: nothing else (the simulations, other code in the
process) can shift the sequence, and the caller's global RNG is left as it was. That
state goes into every checkpoint, so a run stopped after k iterations and resumed ends
exactly as an uninterrupted run with the same seed (the cost is deterministic).

Logging. pyswarms configures the root logger whenever one of its objects is created,
with a file handler writing ``report.log`` into the current folder. Its objects are only
created here with ``$LOG_CFG`` pointing to a temporary, incremental (no-op) logging
configuration, so that no file is written and the application's logging is untouched;
pyswarms' messages go to its module loggers (``pyswarms.*``) like any library's.

CMA-ES
------
``cma.CMAEvolutionStrategy`` ask/tell in coordinates scaled to [0, 1] per parameter
(bounds [0, 1], start at ``base_params``, ``sigma0`` 0.3 unless ``options`` gives
another), population ``n_particles``: the same budget as the PSO per iteration.
``CMAOptions(seed=seed + 1)`` (cma reads a seed of 0 as "from the clock"); cma also draws
from numpy's global RNG, which is handled as for PSO. The checkpoint (JSON) holds every
generation asked so far, in scaled coordinates, with its costs: a resume builds the
strategy afresh from the same seed and replays those generations through ``ask`` and
``tell`` without simulating, checking that each generation asked again is the stored one
to the last bit (and that the stored best point, best cost and history are those of the
generations), then goes on. A checkpoint over :data:`CHECKPOINT_MAX_BYTES` or not a regular
file is refused unread. The strategy's state is thereby never serialised (no
pickle, which can run code when it is loaded), and a checkpoint written by another
version of cma or numpy whose generations differ is refused, not followed. (What replay
cannot check is the stored costs themselves: an edited cost of the last generation, not
its best, leads the resumed run elsewhere; only re-simulating would tell.) The cma
package's bound handling needs two or more dimensions: one parameter is searched with a
second, ignored coordinate (a flat direction of the cost, which CMA-ES leaves alone).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import reprlib
import stat
import tempfile
from collections.abc import Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pushrecovery.calibration.cost import CostWeights, JointStageWeights, LocalEvaluator, particle_costs, vector_params
from pushrecovery.data.trials import Trial, check_trials
from pushrecovery.errors import PushRecoveryError, check_instance, check_int, differences, short_repr
from pushrecovery.params import BOUNDS, ModelParams, bounds_of, default_params

#: PSO options of the reference implementation (PySwarms GlobalBestPSO).
REFERENCE_PSO_OPTIONS = {"c1": 0.4, "c2": 0.4, "w": 0.9}
CMA_SIGMA0 = 0.3  #: initial CMA-ES step size, in bound-scaled [0, 1] coordinates
OPTIMIZERS = ("pso", "cma")
_PSO_FORMAT = "pushrecovery-calibration-pso/1"
_CMA_FORMAT = "pushrecovery-calibration-cma/2"


@dataclass(frozen=True)
class CalibrationResult:
    """Outcome of :func:`calibrate`.

    Attributes:
        params: the best parameter set found (``base_params`` with ``names`` replaced).
        cost: its cost.
        history: best cost so far after each iteration (length = iterations run).
        names: the calibrated parameters, in vector order.
        vector: the best values of ``names``.
        optimizer: ``"pso"`` or ``"cma"``.
    """

    params: ModelParams
    cost: float
    history: tuple[float, ...]
    names: tuple[str, ...]
    vector: tuple[float, ...] = ()
    optimizer: str = "pso"

    @property
    def iterations(self) -> int:
        return len(self.history)


# ---------------------------------------------------------------- helpers


class _GlobalRNG:
    """A private legacy-RNG state, swapped into ``numpy.random`` inside ``with``."""

    def __init__(self, seed: int | None = None, state: tuple | None = None) -> None:
        self.state = state if state is not None else np.random.RandomState(seed).get_state()

    def __enter__(self) -> _GlobalRNG:
        self._saved = np.random.get_state()
        np.random.set_state(self.state)
        return self

    def __exit__(self, *exc) -> None:
        self.state = np.random.get_state()
        np.random.set_state(self._saved)

    def to_json(self) -> dict:
        name, keys, pos, has_gauss, cached = self.state
        return {
            "name": name,
            "keys": [int(k) for k in keys],
            "pos": int(pos),
            "has_gauss": int(has_gauss),
            "cached": cached,
        }

    @classmethod
    def from_json(cls, d: dict) -> _GlobalRNG:
        keys = np.array(d["keys"], dtype=np.uint32)
        return cls(state=(d["name"], keys, int(d["pos"]), int(d["has_gauss"]), float(d["cached"])))


@contextmanager
def _pyswarms_logging():
    """Create pyswarms objects without it configuring logging (no ``report.log``)."""
    fd, cfg = tempfile.mkstemp(prefix="pushrecovery-pyswarms-log-", suffix=".yml")
    with os.fdopen(fd, "w") as fh:
        fh.write("version: 1\nincremental: true\n")
    old = os.environ.get("LOG_CFG")
    os.environ["LOG_CFG"] = cfg
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("LOG_CFG", None)
        else:
            os.environ["LOG_CFG"] = old
        os.unlink(cfg)


def _atomic_write(path: Path, data: bytes) -> None:
    """Replace the checkpoint ``path`` in one step: a failed write leaves the previous
    checkpoint whole (a resume starts from it)."""
    from pushrecovery.io.run_folder import write_file_atomic

    write_file_atomic(path, data, "checkpoint")


def _fingerprint(**parts) -> str:
    """A hash of everything that defines the optimisation problem and run."""
    text = json.dumps({k: repr(v) for k, v in sorted(parts.items())}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _problem(*, trials, names, lo, hi, options, **parts) -> dict:
    """What a checkpoint records of its problem, besides the fingerprint, so that a refused
    resume can name what differs: the parts of :func:`_fingerprint` as JSON, each trial as
    its label and a short hash of its values (``BAB0597A/PH90_2/SC0 #3f2a9c1d``: the
    trials' data would make the checkpoint large), the bounds by parameter."""

    def plain(v):
        if dataclasses.is_dataclass(v) and not isinstance(v, type):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, dict):
            return {str(k): plain(x) for k, x in v.items()}
        if isinstance(v, list | tuple | np.ndarray):
            return [plain(x) for x in v]
        if isinstance(v, np.generic):
            return v.item()
        return v if v is None or isinstance(v, bool | int | float | str) else repr(v)

    labels = [
        f"{t.subject}/{t.push_name}/SC{t.sc_index} #{hashlib.sha256(repr(t).encode()).hexdigest()[:8]}" for t in trials
    ]
    bounds = {n: [a, b] for n, a, b in zip(names, lo, hi, strict=True)}
    return {"trials": labels, "names": list(names), "bounds": plain(bounds), "options": plain(options)} | {
        k: plain(v) for k, v in parts.items()
    }


def _checkpoint_differs(path: Path, state: dict, problem: dict) -> PushRecoveryError:
    """The refusal of checkpoint ``path`` (``state``), whose fingerprint is not this
    problem's: it names what differs from ``problem`` where the checkpoint records its own
    summary (those of earlier versions do not), and how to go on."""
    fix = "start afresh with --no-resume (resume=False in Python), or give another --out (another checkpoint file)"
    old = state.get("problem")
    if not isinstance(old, dict):  # written before checkpoints kept a summary
        why = (
            " (trials, parameters, bounds, seed, swarm size, options, weights or simulation settings differ, or "
            "another version of pushrecovery wrote it): "
        )
    else:
        what = differences(old, json.loads(json.dumps(problem)))
        # nothing in the summary differs: the reprs that the fingerprint hashes changed
        why = f": {what}; " if what else " (another version of pushrecovery wrote it): "
    return PushRecoveryError(f"checkpoint {path} belongs to another calibration{why}{fix}")


def check_bounds(names: tuple[str, ...], bounds) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) search bounds of ``names``: ``bounds`` ((lo...), (hi...)), each pair
    increasing and within the parameter's own range, or the parameters' own ranges."""
    if not names:
        raise PushRecoveryError("calibrate: give at least one parameter name")
    unknown = [n for n in names if n not in BOUNDS]
    if unknown:
        raise PushRecoveryError(f"calibrate: unknown parameter(s) {', '.join(unknown)}; known: {', '.join(BOUNDS)}")
    if len(set(names)) != len(names):
        raise PushRecoveryError(f"calibrate: parameter names repeat: {', '.join(names)}")
    glo, ghi = bounds_of(names)
    if bounds is None:
        return glo, ghi
    try:
        lo, hi = (np.array(b, float).reshape(len(names)) for b in bounds)
    except (TypeError, ValueError):
        raise PushRecoveryError(
            f"calibrate: bounds must be (lower, upper), each {len(names)} numbers (one per name), got "
            f"{short_repr(bounds)}"
        ) from None
    for n, a, b, ga, gb in zip(names, lo, hi, glo, ghi, strict=True):
        if not (math.isfinite(a) and math.isfinite(b) and ga <= a < b <= gb):
            u = f" {BOUNDS[n].message_unit}" if BOUNDS[n].message_unit else ""
            raise PushRecoveryError(
                f"calibrate: bounds of {n} [{a:g}, {b:g}]{u} must be increasing and within [{ga:g}, {gb:g}]{u}"
            )
    return lo, hi


def _result(x, cost, history, names, base_params, optimizer) -> CalibrationResult:
    x = np.asarray(x, float)
    return CalibrationResult(
        params=vector_params(x, names, base_params),
        cost=float(cost),
        history=tuple(float(h) for h in history),
        names=tuple(names),
        vector=tuple(float(v) for v in x),
        optimizer=optimizer,
    )


# ---------------------------------------------------------------- calibrate


def calibrate(
    trials: Sequence[Trial],
    names: Sequence[str],
    base_params: ModelParams | None = None,
    n_particles: int = 20,
    iters: int = 50,
    seed: int = 0,
    evaluator=None,
    checkpoint: str | Path | None = None,
    resume: bool = True,
    optimizer: str = "cma",
    options: dict | None = None,
    progress: bool = False,
    *,
    bounds: tuple[Sequence[float], Sequence[float]] | None = None,
    weights: CostWeights | None = None,
    sim=None,
) -> CalibrationResult:
    """Calibrate ``names`` on ``trials``; see the module docstring.

    Args:
        trials: the measured trials the cost compares with.
        names: the parameters to calibrate (fields of :class:`ModelParams`).
        base_params: values of all other parameters (default: the package defaults).
        n_particles: PSO swarm size / CMA-ES population (evaluations per iteration).
        iters: total number of iterations (a resumed run counts those already done).
        seed: seeds the initial positions and the optimizer's random numbers.
        evaluator: :class:`~pushrecovery.calibration.cost.LocalEvaluator` (default, one
            process) or :class:`~pushrecovery.calibration.cost.DaskEvaluator`.
        checkpoint: JSON file written after every iteration.
        resume: continue from ``checkpoint`` if it exists (it must be of the same
            problem: trials, names, bounds, seed, swarm size, options, weights, sim);
            ``False`` starts afresh and overwrites it.
        optimizer: ``"cma"`` (CMA-ES, the default: lower held-out error than PSO at the
            paper's budget, BENCHMARKS.md) or ``"pso"`` (PySwarms, the paper's).
        options: PSO options (``c1``, ``c2``, ``w``) over :data:`REFERENCE_PSO_OPTIONS`;
            for CMA-ES ``sigma0`` and any ``cma.CMAOptions`` key.
        progress: show a progress bar (tqdm) over the iterations.
        bounds: ``(lower, upper)`` search bounds, within :data:`pushrecovery.params.BOUNDS`
            (default :func:`pushrecovery.params.bounds_of`).
        weights: cost weights (default :class:`~pushrecovery.calibration.cost.CostWeights`).
        sim: :class:`~pushrecovery.sim.config.SimConfig` of the trial simulations.
    """
    from pushrecovery.sim.config import SimConfig

    names = tuple(names)
    lo, hi = check_bounds(names, bounds)
    if optimizer not in OPTIMIZERS:
        raise PushRecoveryError(f"calibrate: optimizer {optimizer!r} is not one of {', '.join(OPTIMIZERS)}")
    min_particles = 2 if optimizer == "cma" else 1
    n_particles = check_int(f"calibrate: n_particles = {n_particles!r}", n_particles, min_particles)
    iters = check_int(f"calibrate: iters = {iters!r}", iters, 1)
    seed = check_int(f"calibrate: seed = {seed!r}", seed, 0)
    trials = check_trials("calibrate", trials)
    if not trials:
        raise PushRecoveryError("calibrate: no trials to calibrate on")
    base_params = base_params or default_params()
    weights = weights or CostWeights()
    sim = sim if sim is not None else SimConfig()
    evaluator = evaluator or LocalEvaluator(1)
    check_instance("calibrate's base_params", base_params, ModelParams)
    if not isinstance(weights, JointStageWeights):  # the joint stage's, or the model stage's
        check_instance("calibrate's weights", weights, CostWeights, "or JointStageWeights for the joint stage")
    check_instance("calibrate's sim", sim, SimConfig)
    if not callable(getattr(evaluator, "map", None)):
        raise PushRecoveryError(
            f"calibrate's evaluator must be a LocalEvaluator or DaskEvaluator, got {short_repr(evaluator)}"
        )
    if not isinstance(options, dict | None):
        raise PushRecoveryError(f"calibrate's options must be a dict, got {short_repr(options)}")
    options = dict(options or {})
    parts = dict(
        optimizer=optimizer,
        names=names,
        lo=lo.tolist(),
        hi=hi.tolist(),
        n_particles=n_particles,
        seed=seed,
        options=sorted(options.items()),
        trials=trials,
        base_params=base_params,
        weights=weights,
        sim=sim,
    )
    # The model stage's cost reads steps, displacements and speeds only: its simulations
    # skip the per-step means of the torques and ground forces (the same simulation to
    # the last bit, about a tenth faster); the joint stage's effort reads the torques.
    run_sim = sim if isinstance(weights, JointStageWeights) else dataclasses.replace(sim, tick_means=False)
    # what every checkpoint carries of its problem: the fingerprint decides, the summary explains
    ident = {"fingerprint": _fingerprint(**parts), "problem": _problem(**{**parts, "options": options})}
    ckpt = Path(checkpoint) if checkpoint is not None else None
    state = None
    if ckpt is not None and resume and ckpt.exists():
        state = _load_checkpoint(ckpt, optimizer, ident)
        n = state["iteration"]
        if n > iters:
            raise PushRecoveryError(
                f"checkpoint {ckpt} has already run {n} iterations, more than iters = {iters}: give --iters {n} or "
                "more to continue it (iters in Python), or --no-resume to start over (resume=False in Python)"
            )

    def cost(X: np.ndarray) -> np.ndarray:
        return particle_costs(X, names, base_params, trials, evaluator, weights=weights, sim=run_sim)

    run = _run_pso if optimizer == "pso" else _run_cma
    x, best, history = run(
        cost, lo, hi, n_particles, iters, seed, options, base_params, names, ckpt, ident, state, progress
    )
    return _result(x, best, history, names, base_params, optimizer)


#: a larger checkpoint is refused unread (a CMA-ES one grows by ~25 bytes per particle and
#: coordinate each iteration: 1000 iterations of 100 particles in 20 dimensions are ~50 MB)
CHECKPOINT_MAX_BYTES = 100_000_000


def _load_checkpoint(path: Path, optimizer: str, ident: dict) -> dict:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))  # a FIFO does not block the open
        with os.fdopen(fd, "rb") as fh:
            st = os.fstat(fh.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise PushRecoveryError(f"checkpoint {path} is not a regular file")
            if st.st_size > CHECKPOINT_MAX_BYTES:
                raise PushRecoveryError(
                    f"checkpoint {path} is {st.st_size} bytes, more than a checkpoint's {CHECKPOINT_MAX_BYTES}"
                )
            raw = fh.read(CHECKPOINT_MAX_BYTES + 1)
    except OSError as exc:
        raise PushRecoveryError(f"cannot read checkpoint {path}: {exc.strerror or exc}") from None
    if raw[:1] == b"\x80":  # a pickle (protocol 2+): the CMA-ES checkpoint of earlier versions
        raise PushRecoveryError(
            f"checkpoint {path} is a pickle written by an older pushrecovery; it is not loaded (a pickle can run "
            "code): start afresh (--no-resume; resume=False in Python) or use another file"
        )
    try:
        state = json.loads(raw)
    except (ValueError, RecursionError) as exc:
        raise PushRecoveryError(f"checkpoint {path} is not a {optimizer} checkpoint (JSON: {exc})") from None
    fmt = _PSO_FORMAT if optimizer == "pso" else _CMA_FORMAT
    if not isinstance(state, dict) or state.get("format") != fmt:
        raise PushRecoveryError(f"checkpoint {path} is not a {optimizer} calibration checkpoint")
    if state.get("fingerprint") != ident["fingerprint"]:
        raise _checkpoint_differs(path, state, ident["problem"])
    n = state.get("iteration")
    if type(n) is not int or n < 1:  # bool is not an iteration count
        raise PushRecoveryError(
            f"checkpoint {path} is malformed: its iteration count {reprlib.repr(n)} is not an integer >= 1"
        )
    state["path"] = path
    return state


def _bar(progress: bool, start: int, iters: int, desc: str):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=iters, initial=start, desc=desc, unit="iter")


# ---------------------------------------------------------------- PSO


def _run_pso(cost, lo, hi, n_particles, iters, seed, options, base_params, names, ckpt, ident, state, progress):
    opts = {**REFERENCE_PSO_OPTIONS, **options}
    unknown = set(opts) - set(REFERENCE_PSO_OPTIONS)
    if unknown:
        raise PushRecoveryError(f"calibrate: unknown PSO option(s) {', '.join(sorted(unknown))} (known: c1, c2, w)")
    dims = len(names)
    with _pyswarms_logging():
        from pyswarms.backend.operators import compute_pbest
        from pyswarms.single.global_best import GlobalBestPSO

        if state is None:
            rng = _GlobalRNG(seed)
            x0 = lo + np.random.default_rng(seed).random((n_particles, dims)) * (hi - lo)
            with rng:  # the initial velocities come from np.random
                pso = GlobalBestPSO(n_particles, dims, options=opts, bounds=(lo, hi), init_pos=x0)
            swarm = pso.swarm
            swarm.pbest_cost = np.full(n_particles, np.inf)
            start, history = 0, []
        else:
            saved = _pso_state(state, n_particles, dims)
            with _GlobalRNG(seed):  # construction draws velocities; they are replaced below
                pso = GlobalBestPSO(n_particles, dims, options=opts, bounds=(lo, hi), init_pos=saved["position"])
            swarm = pso.swarm
            for name in ("position", "velocity", "pbest_pos", "pbest_cost", "best_pos"):
                setattr(swarm, name, saved[name])
            swarm.best_cost = float(saved["best_cost"])
            rng = _GlobalRNG.from_json(state["rng"])
            start, history = state["iteration"], saved["history"].tolist()
    bar = _bar(progress, start, iters, "calibrate (pso)")
    try:
        for i in range(start, iters):
            # the body of GlobalBestPSO.optimize, one iteration
            swarm.current_cost = np.asarray(cost(swarm.position), float)
            swarm.pbest_pos, swarm.pbest_cost = compute_pbest(swarm)
            swarm.best_pos, swarm.best_cost = pso.top.compute_gbest(swarm)
            swarm.best_pos = np.array(swarm.best_pos, float)
            history.append(float(swarm.best_cost))
            swarm.options = pso.oh(pso.options, iternow=i, itermax=iters)
            with rng:
                swarm.velocity = pso.top.compute_velocity(swarm, pso.velocity_clamp, pso.vh, pso.bounds)
                swarm.position = pso.top.compute_position(swarm, pso.bounds, pso.bh)
            if ckpt is not None:
                doc = {
                    "format": _PSO_FORMAT,
                    **ident,
                    "names": list(names),
                    "iteration": i + 1,
                    "position": swarm.position.tolist(),
                    "velocity": swarm.velocity.tolist(),
                    "pbest_pos": swarm.pbest_pos.tolist(),
                    "pbest_cost": swarm.pbest_cost.tolist(),
                    "best_pos": swarm.best_pos.tolist(),
                    "best_cost": float(swarm.best_cost),
                    "history": history,
                    "rng": rng.to_json(),
                }
                _atomic_write(ckpt, (json.dumps(doc) + "\n").encode())
            if bar is not None:
                bar.update(1)
                bar.set_postfix(best=f"{swarm.best_cost:.4g}")
    finally:
        if bar is not None:
            bar.close()
    return swarm.best_pos, float(swarm.best_cost), history


def _pso_state(state: dict, n_particles: int, dims: int) -> dict[str, np.ndarray]:
    """The swarm arrays of a PSO checkpoint, each JSON numbers of its shape, and its RNG
    state that of a legacy Mersenne twister; anything else is a one-line error."""
    n = state["iteration"]
    shapes = {
        "position": (n_particles, dims),
        "velocity": (n_particles, dims),
        "pbest_pos": (n_particles, dims),
        "pbest_cost": (n_particles,),
        "best_pos": (dims,),
        "best_cost": (),
        "history": (n,),
    }
    out = {name: _numbers(state.get(name), shape) for name, shape in shapes.items()}
    r = state.get("rng")
    rng_ok = (
        isinstance(r, dict)
        and r.get("name") == "MT19937"
        and _numbers(r.get("keys"), (624,)) is not None
        and all(type(k) is int and 0 <= k < 2**32 for k in r["keys"])
        and type(r.get("pos")) is int
        and 0 <= r["pos"] <= 624
        and r.get("has_gauss") in (0, 1)
        and _numbers(r.get("cached"), ()) is not None
    )
    bad = [name for name, v in out.items() if v is None] + ([] if rng_ok else ["rng"])
    if bad:
        raise PushRecoveryError(
            f"checkpoint {state['path']} is malformed: {', '.join(bad)} do not fit the calibration "
            f"({n_particles} particles, {dims} parameters, {n} iterations)"
        )
    return out


# ---------------------------------------------------------------- CMA-ES


def _run_cma(cost, lo, hi, n_particles, iters, seed, options, base_params, names, ckpt, ident, state, progress):
    import cma

    span = hi - lo
    dim = max(len(names), 2)  # cma's bounds need >= 2 dimensions: pad one parameter
    opts = dict(options)
    try:
        sigma0 = float(opts.pop("sigma0", CMA_SIGMA0))
    except (TypeError, ValueError):
        raise PushRecoveryError(f"calibrate: CMA-ES option sigma0 = {options['sigma0']!r}: must be a number") from None
    if not (math.isfinite(sigma0) and sigma0 > 0.0):
        raise PushRecoveryError(f"calibrate: CMA-ES option sigma0 = {sigma0!r}: must be a number > 0")
    copts = cma.CMAOptions()
    unknown = sorted(k for k in opts if k not in copts)
    if unknown:
        raise PushRecoveryError(
            f"calibrate: unknown CMA-ES option(s) {', '.join(map(repr, unknown))} (sigma0 or a cma.CMAOptions key)"
        )
    copts.set({"verbose": -9, "verb_disp": 0, "verb_log": 0, "verb_time": False})
    copts.set(opts)
    copts.set({"seed": seed + 1, "bounds": [[0.0] * dim, [1.0] * dim], "popsize": n_particles})
    z0 = np.clip((base_params.as_vector(names) - lo) / span, 0.0, 1.0)
    z0 = np.concatenate([z0, np.full(dim - len(names), 0.5)])
    rng = _GlobalRNG(seed)
    with rng:  # cma seeds and draws from np.random
        es = cma.CMAEvolutionStrategy(z0.tolist(), sigma0, copts)
    asked: list[list[list[float]]] = []
    costs: list[list[float]] = []
    history: list[float] = []
    best_x, best = None, math.inf
    if state is not None:
        asked, costs, best_x, best, history = _replay_cma(es, rng, state, n_particles, dim, lo, span, len(names))
        start = len(asked)
    else:
        start = 0
    bar = _bar(progress, start, iters, "calibrate (cma)")
    try:
        for i in range(start, iters):
            Z = _ask(es, rng)
            X = lo + Z[:, : len(names)] * span
            c = np.asarray(cost(X), float)
            best, best_x = _tell(es, rng, Z, X, c, best, best_x)
            history.append(best)
            asked.append(Z.tolist())
            costs.append(c.tolist())
            if ckpt is not None:
                doc = {
                    "format": _CMA_FORMAT,
                    **ident,
                    "names": list(names),
                    "iteration": i + 1,
                    "asked": asked,  # each generation in [0, 1]-scaled coordinates (a padding column for one name)
                    "costs": costs,
                    "best_x": best_x.tolist(),
                    "best_cost": best,
                    "history": history,
                }
                _atomic_write(ckpt, (json.dumps(doc) + "\n").encode())
            if bar is not None:
                bar.update(1)
                bar.set_postfix(best=f"{best:.4g}")
    finally:
        if bar is not None:
            bar.close()
    return best_x, best, history


def _ask(es, rng: _GlobalRNG) -> np.ndarray:
    """The strategy's next generation, clipped to its [0, 1] bounds, drawn with the
    calibration's own RNG state in numpy's global RNG."""
    with rng:
        return np.clip(np.array(es.ask(), float), 0.0, 1.0)


def _tell(es, rng: _GlobalRNG, Z: np.ndarray, X: np.ndarray, c: np.ndarray, best: float, best_x):
    """Tell the strategy the costs ``c`` of generation ``Z`` (parameter values ``X``);
    return the best cost and point so far. A run and a checkpoint's replay both go through
    here, so that the replay derives the same best as the run did."""
    with rng:
        es.tell(list(Z), c.tolist())
    k = int(np.argmin(c))
    return (float(c[k]), X[k].copy()) if c[k] < best else (best, best_x)


def _numbers(v, shape: tuple[int, ...]) -> np.ndarray | None:
    """``v`` (parsed JSON) as a float array of ``shape``, or None: only JSON numbers (not
    strings, booleans or null, which numpy would turn into numbers or NaN)."""

    def flat(x, depth):
        if depth == len(shape):
            return [x] if type(x) in (int, float) else None
        if not isinstance(x, list) or len(x) != shape[depth]:
            return None
        out = []
        for y in x:
            f = flat(y, depth + 1)
            if f is None:
                return None
            out += f
        return out

    f = flat(v, 0)
    return None if f is None else np.array(f, float).reshape(shape)


def _replay_cma(es, rng, state: dict, n_particles: int, dim: int, lo, span, n_names: int) -> tuple:
    """Bring a fresh strategy to where the checkpoint ``state`` left off: every stored
    generation is asked again (it must be the stored one, bit for bit) and told its stored
    costs. The best point, its cost and the history are derived from the generations as
    :func:`_run_cma` does, and must equal the stored ones. Returns (generations, costs,
    best_x, best_cost, history)."""
    path = state["path"]
    asked, costs, n = state.get("asked"), state.get("costs"), state["iteration"]
    A = C = None
    if isinstance(asked, list) and isinstance(costs, list) and len(asked) == len(costs) == n:
        A = [_numbers(z, (n_particles, dim)) for z in asked]
        C = [_numbers(c, (n_particles,)) for c in costs]
    if A is None or any(a is None for a in A) or any(c is None for c in C):
        raise PushRecoveryError(f"checkpoint {path} is malformed: its generations and costs do not fit the calibration")
    best_x, best, history = None, math.inf, []
    for i, (z_old, c) in enumerate(zip(A, C, strict=True)):
        Z = _ask(es, rng)
        if not np.array_equal(Z, z_old):
            raise PushRecoveryError(
                f"checkpoint {path} does not replay: generation {i + 1} asked again differs from the stored one "
                "(another version of cma or numpy?): start afresh (--no-resume; resume=False in Python)"
            )
        best, best_x = _tell(es, rng, Z, lo + Z[:, :n_names] * span, c, best, best_x)
        history.append(best)
    stored = (state.get("best_x"), state.get("best_cost"), state.get("history"))
    if best_x is None or json.dumps(stored) != json.dumps((best_x.tolist(), best, history)):
        raise PushRecoveryError(
            f"checkpoint {path} is malformed: its best point, best cost or history is not that of its generations"
        )
    return [a.tolist() for a in A], [c.tolist() for c in C], best_x, best, history


# ---------------------------------------------------------------- outputs


def write_history_plot(result: CalibrationResult, png: str | Path) -> Path:
    """Best cost against iteration, as a PNG (matplotlib, Agg canvas)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    it = np.arange(1, len(result.history) + 1)
    ax.plot(it, result.history, marker="o", ms=3)
    ax.set_xlabel("iteration")
    ax.set_ylabel("best cost")
    import textwrap

    names = textwrap.fill(", ".join(result.names), 70)
    ax.set_title(f"calibration ({result.optimizer}, {len(result.names)} parameters):\n{names}", fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    png = Path(png)
    from pushrecovery.io.run_folder import save_figure

    save_figure(fig, png, dpi=100)  # matplotlib's default resolution
    return png


__all__ = ["CalibrationResult", "REFERENCE_PSO_OPTIONS", "calibrate", "write_history_plot"]
