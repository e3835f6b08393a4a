"""Ray as the distributed engine: a run's shards as Ray tasks, then the merge; and a
pool of Ray actors for work that repeats (the tuner's population, ``ActorPool``).

``python -m jaxcr.experiment CONFIG --backend ray [--address ADDR]`` calls ``run``: it
connects to the Ray cluster at ``ADDR`` (``auto`` for the one this node belongs to) or,
without an address, starts a local Ray instance on this machine (``connect``); launches
one task per shard (``jaxcr.shards``; by default as many shards as the cluster's CPUs
over ``distributed.cpus_per_shard``, at most one per round), each a fresh JAX process
(``max_calls=1``) asking for the config's ``distributed.cpus_per_shard`` /
``gpus_per_shard`` and splitting its CPUs into that many JAX devices
(``worker_config``), so the shards run side by side, each on its own share of the
CPUs; restarts a failed task up to ``distributed.retries`` times (a restarted shard
resumes from its finished parts); prints a line per finished shard; and merges the
folder. The result is row for row the unsharded run's.

A local instance is started by a small helper process (``LocalRay``) that has never
imported JAX, and the driver joins it. Ray starts its services (GCS, raylet, ...) with
``subprocess.Popen(preexec_fn=...)``, which runs the ``os.register_at_fork`` hooks of
the starting process: in a driver whose JAX backends had started (the preflight checks
run JAX before the shards), JAX's hook warned "os.fork() was called ... JAX is
multithreaded, so this will likely lead to a deadlock" (the child runs Python between
fork and exec in a process full of XLA threads). The helper forks with no JAX in it, and
it starts the instance with ``XLA_FLAGS`` less the driver's CPU device count
(``runtime.CPU_DEVICES_FLAG``): the workers inherit the helper's environment, and with
the driver's count each shard split the whole machine into devices instead of its own
``cpus_per_shard``, so the shards competed for every core.

Ray is an optional dependency (``pip install -e '.[ray]'``). Every node must have jaxcr
installed and see the output folder (a shared file system) at the same path.
"""

from __future__ import annotations

import os
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

from jaxcr import config as cfg
from jaxcr import runtime, shards
from jaxcr.errors import BackendError


def _ray():
    try:
        import ray  # noqa: PLC0415 (optional dependency)
    except ImportError:
        raise BackendError("--backend ray: the optional package ray is not installed "
                           "(pip install -e '.[ray]')") from None
    return ray


def worker_config(config_data: dict, model: type[cfg.Config] = cfg.Config) -> cfg.Resolved:
    """In a Ray worker process: validate ``config_data`` as ``model``, set JAX up on the
    worker's own CPUs (``engine.cpu_devices``, else ``distributed.cpus_per_shard``) and
    resolve. Shard tasks and the tuner's actors both start here."""
    config = cfg.validate_data(config_data, model=model)
    own = max(1, int(config.distributed.cpus_per_shard))  # its CPUs only
    runtime.configure_engine(config.precision, config.engine, cpu_devices=own)
    return cfg.resolve(config)


def _shard_task(config_data: dict, out: str, index: int, count: int) -> int:
    """One shard in a Ray worker process: set JAX up, resolve, run (resuming)."""
    resolved = worker_config(config_data)
    return shards.run_shard(resolved, out, shards.Shard(index, count), resume=True,
                            progress=False)


def shard_count(resolved: cfg.Resolved, cluster_cpus: float) -> int:
    """``distributed.shards``, or the cluster's CPUs over ``cpus_per_shard``; never more
    than the run's rounds (with fewer parts than shards the shards split the rounds:
    ``shards.split_by_rounds``), at least 1."""
    d = resolved.config.distributed
    n = d.shards if d.shards is not None else int(cluster_cpus // d.cpus_per_shard)
    return max(1, min(n, resolved.n_rounds))


#: The helper that starts a local Ray instance for the driver (``LocalRay``): it never
#: imports JAX, prints the instance's address, and shuts it down when its stdin closes
#: (the driver closes it, or dies).
_HEAD = """
import sys
import ray
ray.init(include_dashboard=False, log_to_driver=False)
print(ray.get_runtime_context().gcs_address, flush=True)
sys.stdin.read()
ray.shutdown()
"""
#: Seconds the helper may take to start the local instance.
START_TIMEOUT_S = 180


def _worker_env() -> dict[str, str]:
    """This process's environment for the local instance's workers: ``XLA_FLAGS`` less
    the CPU device count (each worker sets its own: ``worker_config``)."""
    env = dict(os.environ)
    flags = [f for f in env.get("XLA_FLAGS", "").split()
             if f.split("=")[0] != runtime.CPU_DEVICES_FLAG]
    if flags:
        env["XLA_FLAGS"] = " ".join(flags)
    else:
        env.pop("XLA_FLAGS", None)
    return env


class LocalRay:
    """A local Ray instance started by a helper process without JAX (module docstring:
    why not by the driver); ``address`` is its GCS address; ``close`` shuts it down
    (the helper's stdin closed: it calls ``ray.shutdown``; ended by its pid if it does
    not within 60 s)."""

    def __init__(self):
        self.log = tempfile.TemporaryFile(mode="w+")
        # no preexec_fn: no fork hooks run; a session of its own: a Ctrl-C reaches the
        # driver, which then closes the helper's stdin
        self.proc = subprocess.Popen([sys.executable, "-c", _HEAD], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.log, text=True,
                                     env=_worker_env(), start_new_session=True)
        ready, _, _ = select.select([self.proc.stdout], [], [], START_TIMEOUT_S)
        self.address = self.proc.stdout.readline().strip() if ready else ""
        if not self.address:
            self.close(keep_log=True)
            self.log.seek(0)
            tail = " ".join(self.log.read().split())[-300:]
            self.log.close()
            raise BackendError(f"--backend ray: cannot start a local Ray instance: "
                               f"{tail or 'no address within %d s' % START_TIMEOUT_S}")

    def close(self, keep_log: bool = False) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.close()
                self.proc.wait(timeout=60)
            except (OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait()
        if not keep_log:
            self.log.close()


_local: list[LocalRay] = []  # the local instance this process started (``connect``)


def connect(address: str | None):
    """Start (no ``address``) or join (``address``, ``auto``) a Ray instance; the module.
    Without an address the driver joins the cluster ``RAY_ADDRESS`` names, else a local
    instance that a helper process starts (``LocalRay``), so this process forks nothing,
    whether or not its JAX has started. ``disconnect`` leaves it (and ends the helper)."""
    ray = _ray()
    if not address and not os.environ.get("RAY_ADDRESS"):
        _local.append(LocalRay())
        target = _local[-1].address
    else:
        target = address
    try:
        if target:
            ray.init(address=target, log_to_driver=False)
        else:
            ray.init(include_dashboard=False, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        disconnect(ray)
        raise BackendError(f"--address: cannot connect to Ray at {target!r}: "
                           f"{' '.join(str(exc).split())[:200]}") from None
    return ray


def disconnect(ray) -> None:
    """``ray.shutdown`` and the end of the local instance ``connect`` started, if any."""
    try:
        ray.shutdown()
    finally:
        while _local:
            _local.pop().close()


class _Holder:
    """A Ray actor's state: the object ``factory(*args)`` built once in the worker."""

    def __init__(self, factory, args):
        self.obj = factory(*args)

    def call(self, method: str, *args):
        return getattr(self.obj, method)(*args)


class ActorPool:
    """``n`` Ray actors, each holding ``factory(*args)`` built once in its own process
    (so a compiled planner is compiled once per actor, not once per call).

    ``ray`` is the connected module (``connect``). ``map(method, chunks, *args)`` calls
    ``obj.method(chunk, *args)`` on the actors, one chunk each (``len(chunks) <= n``), and
    returns the results in chunk order. Each actor asks for ``cpus`` CPUs and ``gpus``
    GPUs; ``close`` ends them and the Ray connection.
    """

    def __init__(self, ray, factory, args: tuple, n: int, cpus: float, gpus: float):
        self.ray = ray
        holder = self.ray.remote(num_cpus=cpus, num_gpus=gpus)(_Holder)
        self.actors = [holder.remote(factory, args) for _ in range(n)]

    def map(self, method: str, chunks: list, *args) -> list:
        refs = [a.call.remote(method, c, *args) for a, c in zip(self.actors, chunks)]
        try:
            return self.ray.get(refs)
        except self.ray.exceptions.RayError as exc:
            cause = " ".join(str(exc).split())[-300:]
            raise BackendError(f"--backend ray: a worker failed: {cause}") from None

    def close(self) -> None:
        disconnect(self.ray)


def run(resolved: cfg.Resolved, out_dir: str | Path, address: str | None = None,
        progress: bool = True) -> pd.DataFrame:
    """Run ``resolved`` as Ray tasks into ``out_dir`` and merge; returns runs.parquet's
    rows. A folder holding shards of this run continues them (the tasks resume)."""
    d = resolved.config.distributed
    ray = connect(address)
    try:
        count = shard_count(resolved, ray.cluster_resources().get("CPU", 1.0))
        task = ray.remote(num_cpus=d.cpus_per_shard, num_gpus=d.gpus_per_shard, max_calls=1,
                          max_retries=d.retries, retry_exceptions=True)(_shard_task)
        data = resolved.config.model_dump(mode="python")
        out = str(Path(out_dir).resolve())
        Path(out).mkdir(parents=True, exist_ok=True)
        pending = {task.remote(data, out, i, count): i for i in range(count)}
        t0 = time.perf_counter()
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                index = pending.pop(ref)
                try:
                    ray.get(ref)
                except ray.exceptions.RayError as exc:
                    cause = " ".join(str(exc).split())[-300:]
                    raise BackendError(f"--backend ray: shard {index}/{count} failed after "
                                       f"{d.retries} retries: {cause}") from None
                done += 1
                if progress:
                    print(f"shard {index}/{count} done ({done} of {count}, "
                          f"{time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)
    finally:
        disconnect(ray)
    return shards.merge(out_dir)
