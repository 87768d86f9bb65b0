"""Run folders that lose nothing: atomic checkpoints, resume from the newest complete one, logs
appended across sessions, and vectorised envs that close even after a Ctrl-C.

A checkpoint is the folder ``checkpoints/rl_model_<steps>_steps/`` holding ``policy.pt``,
``optimizer.pt`` (Adam's state, tensors), ``normalization.npz`` (when normalised), ``state.json``
(environment steps, PPO's update count, the curriculum state) and, written last,
``complete.json``: the run's ``env_id``, ``seed``, ``wheelleg_version``, the steps and the sha256
of every file. Each file is written to a temporary name, fsynced and renamed, so a checkpoint
without ``complete.json``, or whose files do not match its hashes, was cut short (kill -9, power
loss) and is skipped. Nothing in a checkpoint is read with pickle.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any, Callable, NoReturn

from wheelleg.training.policy_io import (NORMALIZATION, WEIGHTS, PickleNotTrusted, PolicyFormatError,
                                         atomic_write, fsync_dir, sha256, tensor_bytes, write_policy)
from wheelleg.training.validation import ConfigError

CHECKPOINT_PREFIX = "rl_model"
OPTIMIZER = "optimizer.pt"
STATE = "state.json"
COMPLETE = "complete.json"
CHECKPOINT_DIR = re.compile(rf"{CHECKPOINT_PREFIX}_(\d+)_steps")
IDENTITY = ("env_id", "seed")
"""What a checkpoint must share with the run that resumes from it."""


class CheckpointError(ValueError):
    """No usable checkpoint, or one that belongs to another run."""


class RunFolderExists(FileExistsError):
    """A run folder already holds a run, and neither resume nor overwrite was asked for."""


USER_ERRORS = (ConfigError, CheckpointError, RunFolderExists, PickleNotTrusted, PolicyFormatError)
"""What the command lines report as a usage error (exit code 2) instead of a traceback."""


# ------------------------------------------------------------------------------ run folders
def prepare(run_dir: Path, resume: bool, overwrite: bool) -> None:
    """Refuse to write a new run into a folder holding anything, unless ``overwrite`` (which empties
    it first, and only if it is a run folder: a mistyped ``--run-dir ~`` must not erase a home)."""
    if resume:
        if not (run_dir / "config.yml").is_file():
            raise CheckpointError(f"--resume {run_dir}: not a run folder (no config.yml)")
        return
    if run_dir.is_dir() and any(run_dir.iterdir()):
        if not overwrite:
            raise RunFolderExists(f"run folder {run_dir} already holds a run; continue it with --resume {run_dir}, "
                                  f"replace it with --overwrite, or choose another --run-dir")
        if not (run_dir / "config.yml").is_file():
            raise RunFolderExists(f"--overwrite: {run_dir} is not a run folder (no config.yml); not emptying it")
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)


# ------------------------------------------------------------------------------ checkpoints
def checkpoint_dir(checkpoints: Path, steps: int) -> Path:
    return checkpoints / f"{CHECKPOINT_PREFIX}_{steps}_steps"


def write_checkpoint(checkpoints: Path, steps: int, policy, stats, state: dict[str, Any],
                     identity: dict[str, Any]) -> Path:
    """The checkpoint of ``steps`` (see the module docstring); ``complete.json`` goes last. A stop
    signal that arrives meanwhile waits for the write to end (:func:`deferred_stop`)."""
    with deferred_stop():
        folder = checkpoint_dir(checkpoints, steps)
        folder.mkdir(parents=True, exist_ok=True)
        # rewriting the same steps (Ctrl-C right at a checkpoint): incomplete until the marker is back
        (folder / COMPLETE).unlink(missing_ok=True)
        for stale in folder.glob(".*.tmp-*"):  # left by a write that was killed
            stale.unlink()
        hashes = write_policy(folder, policy, stats)
        hashes[OPTIMIZER] = atomic_write(folder / OPTIMIZER, tensor_bytes(policy.optimizer.state_dict()))
        hashes[STATE] = atomic_write(folder / STATE, json.dumps(state).encode())
        marker = {**identity, "num_timesteps": steps, "files": hashes}
        atomic_write(folder / COMPLETE, json.dumps(marker, indent=1).encode())
        fsync_dir(checkpoints)
        return folder


def incomplete_reason(folder: Path, required: str = WEIGHTS) -> str | None:
    """Why the checkpoint ``folder`` is not whole, or None if it is; ``required``: the file its
    ``complete.json`` must list (an RLlib checkpoint's is its state)."""
    try:
        marker = json.loads((folder / COMPLETE).read_text())
    except FileNotFoundError:
        return f"no {COMPLETE} (its write was cut short)"
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        return f"{COMPLETE} is damaged ({exc})"
    files = marker.get("files") or {}
    for name, digest in files.items():
        if not (folder / name).is_file():
            return f"{name} is missing"
        if sha256(folder / name) != digest:
            return f"{name} does not match its sha256 in {COMPLETE} (truncated or changed)"
    if required not in files:
        return f"{COMPLETE} lists no {required}"
    return None


def checkpoints_newest_first(checkpoints: Path, prefix: str = CHECKPOINT_PREFIX) -> list[Path]:
    """The checkpoint folders ``<prefix>_<steps>_steps`` under ``checkpoints``, most steps first."""
    pattern = re.compile(rf"{re.escape(prefix)}_(\d+)_steps")
    found = [(int(m.group(1)), p) for p in checkpoints.glob(f"{prefix}_*_steps")
             if p.is_dir() and (m := pattern.fullmatch(p.name))]
    return [p for _, p in sorted(found, reverse=True)]


def newest_complete(checkpoints: Path, say: Callable[[str], None] | None = None, prefix: str = CHECKPOINT_PREFIX,
                    required: str = WEIGHTS, what: str = "") -> tuple[Path, dict[str, Any]]:
    """(folder, ``complete.json``) of the checkpoint with the most steps that is whole; the ones
    skipped on the way are told to ``say`` (default: stderr). ``prefix``, ``required``: as for
    :func:`checkpoints_newest_first` and :func:`incomplete_reason`; ``what`` names the kind in the error."""
    say = say or (lambda text: print(text, file=sys.stderr, flush=True))
    for folder in checkpoints_newest_first(checkpoints, prefix):
        reason = incomplete_reason(folder, required)
        if reason is None:
            return folder, json.loads((folder / COMPLETE).read_text())
        say(f"skipping checkpoint {folder.name}: {reason}")
    raise CheckpointError(f"no complete {what + ' ' if what else ''}checkpoint under {checkpoints}")


def check_identity(folder: Path, marker: dict[str, Any], run: dict[str, Any]) -> None:
    """Refuse a checkpoint written by another run (another env id or seed) into this folder."""
    for key in IDENTITY:
        if marker.get(key) != run.get(key):
            raise CheckpointError(f"checkpoint {folder} was written by a run with {key} = {marker.get(key)!r}, "
                                  f"this run has {key} = {run.get(key)!r}; refusing to mix runs")


def read_checkpoint(folder: Path, model, with_normalization: bool) -> dict[str, Any]:
    """Load the checkpoint ``folder`` into ``model`` (weights, optimizer, steps); its ``state.json``."""
    from wheelleg.training.policy_io import load_tensors, load_weights

    load_weights(model.policy, folder / WEIGHTS)
    model.policy.optimizer.load_state_dict(load_tensors(folder / OPTIMIZER))
    state = json.loads((folder / STATE).read_text())
    model.num_timesteps = int(state["num_timesteps"])
    model._n_updates = int(state.get("n_updates", 0))
    if with_normalization and not (folder / NORMALIZATION).is_file():
        raise PolicyFormatError(f"checkpoint {folder} has no {NORMALIZATION}, but the run normalises")
    return state


# ------------------------------------------------------------------------------ logs
def appending_csv(path: Path):
    """SB3's CSV log writer, continuing ``path`` instead of emptying it (SB3 opens it with ``w+``).

    A last line without its newline is a row cut short by a kill: it is dropped, the rest kept.
    """
    from stable_baselines3.common.logger import CSVOutputFormat

    class AppendingCSV(CSVOutputFormat):
        def __init__(self, filename: Path):  # noqa: D107 - SB3's fields, another open mode
            text = filename.read_text() if filename.exists() else ""
            if text and not text.endswith("\n"):
                text = text[:text.rfind("\n") + 1]
                filename.write_text(text)
            # r+: SB3 rewrites the file from the start when a new column appears
            self.file = open(filename, "r+" if text else "w+")
            self.file.seek(0, os.SEEK_END)
            header = text.split("\n", 1)[0]
            self.keys = header.split(",") if header else []
            self.separator, self.quotechar = ",", '"'

    return AppendingCSV(path)


# ------------------------------------------------------------------------------ stopping
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""What stops a training with a checkpoint: Ctrl-C, and ``kill`` or a cluster scheduler's preemption."""


_deferred: list[int] | None = None
"""Inside :func:`deferred_stop`: the stop signals received there, raised at its end; else None."""


def _raise_interrupt(signum, frame):
    if _deferred is not None:
        _deferred.append(signum)
        return
    raise KeyboardInterrupt(signal.Signals(signum).name)


@contextlib.contextmanager
def deferred_stop():
    """A stop signal inside the block is raised (as ``KeyboardInterrupt``) when the block ends, not
    in the middle of it: raised inside ``np.savez`` during a periodic checkpoint, it left zipfile
    unable to close and came out as a ``ValueError`` that the trainer's handler did not catch
    (exit status 1, no checkpoint; ``test_a_background_run_stopped_by_kill_saves_and_exits_130``)."""
    global _deferred
    if _deferred is not None:  # nested: the outer block raises
        yield
        return
    _deferred = []
    try:
        yield
    finally:
        received, _deferred = _deferred, None
    if received:
        raise KeyboardInterrupt(signal.Signals(received[0]).name)


@contextlib.contextmanager
def stop_signals():
    """SIGINT and SIGTERM raise ``KeyboardInterrupt`` inside the block, so that the trainer's
    handler saves a checkpoint. SIGINT too because a run started as ``nohup ... &`` inherits it
    ignored, and Python then never raises on Ctrl-C. Send it to the trainer's process, not its
    group: SB3's worker processes must stay up to answer the checkpoint's queries."""
    previous = {s: signal.signal(s, _raise_interrupt) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def save_interrupted(save: Callable[[], Path], run_dir: Path) -> NoReturn:
    """After a stop signal: ``save()`` a checkpoint with further stop signals ignored (a second
    Ctrl-C must not cut the save short), say how to resume, and exit with status 130."""
    previous = {s: signal.signal(s, signal.SIG_IGN) for s in STOP_SIGNALS}
    try:
        path = save()
        print(f"\ninterrupted: checkpoint saved to {path}; continue with --resume {run_dir}", flush=True)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
    raise SystemExit(130) from None


# ------------------------------------------------------------------------------ workers
def ignoring_sigint(env_fn):
    """``env_fn`` for a worker process that leaves Ctrl-C to the main process: SIGINT sent to the
    process group would otherwise kill the workers mid-message and break the main one's pipes."""

    def init():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        return env_fn()

    return init


def close_env(venv, timeout: float = 10.0) -> None:
    """Close ``venv``; a ``SubprocVecEnv``'s workers are asked to stop, waited for ``timeout`` s and
    killed if they do not. SB3's own ``close`` first waits for an answer from every worker when a
    step was under way, which deadlocks when a Ctrl-C landed between its ``recv()`` calls."""
    from stable_baselines3.common.vec_env import SubprocVecEnv

    inner = venv.unwrapped
    if not isinstance(inner, SubprocVecEnv):
        venv.close()
        return
    if inner.closed:
        return
    for remote in inner.remotes:
        try:
            remote.send(("close", None))
        except OSError:  # the worker is gone already
            pass
    deadline = time.monotonic() + timeout
    for process in inner.processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
            process.join(1.0)
    for remote in inner.remotes:
        remote.close()
    inner.closed = True
