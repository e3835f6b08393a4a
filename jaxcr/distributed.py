"""Ray as the distributed engine: a run's shards as Ray tasks, then the merge; and a
pool of Ray actors for work that repeats (the tuner's population, ``ActorPool``).

``python -m jaxcr.experiment CONFIG --backend ray [--address ADDR]`` calls ``run``: it
connects to the Ray cluster at ``ADDR`` (``auto`` for the one this node belongs to) or,
without an address, starts a local Ray instance on this machine; launches one task per
shard (``jaxcr.shards``), each a fresh JAX process (``max_calls=1``) asking for the
config's ``distributed.cpus_per_shard`` / ``gpus_per_shard``; restarts a failed task up to
``distributed.retries`` times (a restarted shard resumes from its finished parts); prints
a line per finished shard; and merges the folder. The result is row for row the
unsharded run's.

Ray is an optional dependency (``pip install -e '.[ray]'``). Every node must have jaxcr
installed and see the output folder (a shared file system) at the same path.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pandas as pd

from jaxcr import config as cfg
from jaxcr import runner, runtime, shards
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
    than the run's parts, at least 1."""
    d = resolved.config.distributed
    n = d.shards if d.shards is not None else int(cluster_cpus // d.cpus_per_shard)
    return max(1, min(n, runner.n_parts(resolved)))


def connect(address: str | None):
    """Start (no ``address``) or join (``address``, ``auto``) a Ray instance; the module."""
    ray = _ray()
    try:
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            ray.init(include_dashboard=False, log_to_driver=False)
    except (ConnectionError, RuntimeError, ValueError) as exc:
        raise BackendError(f"--address: cannot connect to Ray at {address!r}: "
                           f"{' '.join(str(exc).split())[:200]}") from None
    return ray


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
        self.ray.shutdown()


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
        ray.shutdown()
    return shards.merge(out_dir)
