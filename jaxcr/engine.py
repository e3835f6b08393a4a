"""The batch driver: plan many lanes with one ``planner.Planner`` in a fixed number of slots.

``run(planner, q0, targets, params)`` puts every plan in a queue on the device(s) and runs
one compiled loop over ``slots`` lanes per device: every ``chunk_steps`` steps each slot
whose plan has stopped writes its final state to the result buffer and takes the next
queued plan (a *refill*), so finished plans stop costing lane-steps without a host round
trip or a second compiled batch shape. The host only polls between calls of
``poll_steps`` steps (progress, Ctrl-C); the final metrics (``Planner.lane.outcome``) are
computed on the device at the end. ``record`` runs the same loop and also writes every
step's record (``planner.Trajectory``).

With several devices (``jax.devices()``; on CPU ``runtime.configure`` makes one per
core) the queue is dealt round-robin over them (plan ``i`` to device ``i % D``) and each
device runs its own loop on its own slots (``jax.shard_map``; no communication).

Only the one-lane functions of ``Planner.lane`` are vectorised here (``jax.vmap``), so
any ``physics`` runs unchanged. The ``vmap`` over the lanes stepped together is named
``GROUP_AXIS`` and ``Lane.step`` gets the name (``group``), so a step may skip work that
no running lane of the batch needs (the escape steps of ``stepping.backtrack``). A
plan's result does not depend on the slot count, the refill cadence, the device count
or the other plans (bitwise, with the CLI's no-FMA flag: every plan's arithmetic is the
same whatever batch it runs in).

What compiles is said as it happens: ``on_compile`` (per program: the CLI's lines) and
``compile_notice`` (one line when a call really compiles: ``jaxcr.plan``). ``prepare``
compiles a call's programs ahead, beside other work (the CLI's first-step checks), and
the call that then uses them hears how they were got.

Length: one module because the loop, its compiled programs and what a caller hears of
their compilation (``on_compile``, the cache hits, ``compile_watch``) are one contract.
"""

from __future__ import annotations

import contextlib
import functools
import logging
import math
import os
import sys
import threading
import time
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxcr import planner as pl
from jaxcr import target as tg
from jaxcr import warmstart
from jaxcr.params import Params

#: Status of a slot that holds no plan (engine-internal; never in a result).
EMPTY = -1

#: The ``axis_name`` of the ``jax.vmap`` over the lanes stepped together (a group, or
#: all of a device's slots): ``Lane.step`` gets it as ``group`` and may skip work that
#: no running lane of the batch needs (``planner.observed_step``).
GROUP_AXIS = "lanes"


#: Default slots per device by platform (``benchmarks/planner_speed.py --slots``: on CPU
#: the cost per lane-step is flat from 64 slots up, and fewer slots leave fewer idle
#: lanes at the end of a queue; a GPU needs thousands of lanes to fill).
DEFAULT_SLOTS = {"cpu": 64}
DEFAULT_SLOTS_OTHER = 4096


def default_slots(platform: str | None = None) -> int:
    """Slots per device for ``platform`` (default: JAX's default backend)."""
    platform = jax.default_backend() if platform is None else platform
    return DEFAULT_SLOTS.get(platform, DEFAULT_SLOTS_OTHER)


#: Lanes stepped together by platform (``Settings.group``; ``benchmarks/enveloping_speed.py
#: --groups 64,32``: on 2 CPU cores groups of 32 made ``enveloping``'s Table 3 1.33x
#: faster in parts of 250 rounds and 1.05x in one part, ``paper_best``'s 1.01x / 0.97x).
#: Elsewhere (a GPU) every slot is stepped at once: not measured.
DEFAULT_GROUP = {"cpu": 32}


def default_group(platform: str | None = None) -> int | None:
    """``Settings.group`` for ``platform`` (``None``: all slots at once)."""
    platform = jax.default_backend() if platform is None else platform
    return DEFAULT_GROUP.get(platform)


def group_size(slots: int, group: int | None) -> int:
    """The lanes stepped together: the largest divisor of ``slots`` that is at most
    ``group`` (``None``: ``slots``)."""
    if group is None or group >= slots:
        return slots
    return max(d for d in range(1, group + 1) if slots % d == 0)


class Settings(NamedTuple):
    """How ``run`` schedules lanes (speed only: results do not depend on them).

    Attributes:
      slots: lanes computed at once per device (fewer if the queue is shorter);
        ``None``: ``default_slots`` of the devices' platform.
      chunk_steps: steps between refills of finished slots.
      poll_steps: about this many steps per compiled call between host polls (progress).
      group: the slots are stepped in groups of this many lanes (the largest divisor of
        the slot count that is at most ``group``); each refill packs the running plans
        into the first slots and a step skips the groups behind the last running plan,
        so the end of a queue, where a few long plans run on, costs what those plans
        cost. ``None``: ``default_group`` of the devices' platform.
    """

    slots: int | None = None
    chunk_steps: int = 8
    poll_steps: int = 1024
    group: int | None = None

    def check(self) -> "Settings":
        for name in self._fields:
            value = getattr(self, name)
            if name in ("slots", "group") and value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ValueError(f"{name}: expected an integer >= 1, got {value!r}")
        return self


def tile(tree, times: int):
    """Every leaf repeated ``times`` along its leading (lane) axis, block-wise (host)."""
    return jax.tree.map(lambda a: np.tile(np.asarray(a), (times,) + (1,) * (np.ndim(a) - 1)),
                        tree)


def queue_size(n: int, settings: Settings = Settings(), n_devices: int = 1,
               platform: str | None = None) -> tuple[int, int]:
    """``(queue, slots)`` per device for ``n`` plans: the queue is the next power of two
    >= ``ceil(n / n_devices)`` (so few shapes are ever compiled), the slots at most that."""
    per = max(1, math.ceil(n / n_devices))
    queue = 1 << (per - 1).bit_length()
    slots = default_slots(platform) if settings.slots is None else settings.slots
    return queue, min(slots, queue)


# ------------------------------------------------------------------ the compiled loop


class _Carry(NamedTuple):
    """The loop's state on one device (``slots`` lanes, a queue of ``Q`` plans)."""

    state: pl.PlanState  # (slots,) the plans in the slots
    target: tg.Target  # (slots,)
    params: Params  # (slots,)
    index: jnp.ndarray  # (slots,) int32 queue position of each slot's plan
    next: jnp.ndarray  # (1,) int32 first queue position not taken yet
    done: jnp.ndarray  # (1,) int32 plans whose final state is written
    results: pl.PlanState  # (Q,) final states by queue position
    records: pl.Trajectory | None  # (Q, T) per-step records (``record`` only)


def _take(tree, i):
    return jax.tree.map(lambda a: a[i], tree)


def _select(mask, a_tree, b_tree):
    def sel(a, b):
        return jnp.where(mask.reshape(mask.shape + (1,) * (a.ndim - 1)), a, b)

    return jax.tree.map(sel, a_tree, b_tree)


def _device_loop(lane: pl.Lane, chunk_steps: int, recording: bool, group: int | None = None):
    """``advance(carry, queue, n_valid, n_chunks)`` and ``finish(results, targets)`` of one
    device (local shapes). ``group``: lanes stepped together (it divides the slot count;
    ``None``: all of them)."""
    init = jax.vmap(lane.init)
    step = jax.vmap(functools.partial(lane.step, group=GROUP_AXIS), axis_name=GROUP_AXIS)
    row = jax.vmap(lane.record)

    def refill(c: _Carry, queue, n_valid) -> _Carry:
        q0, targets, params = queue
        size = q0.shape[0]
        free = c.state.status != pl.RUNNING
        finished = free & (c.state.status != EMPTY)
        where = jnp.where(finished, c.index, size)  # out of range: dropped
        results = jax.tree.map(lambda r, s: r.at[where].set(s, mode="drop"), c.results, c.state)
        new_index = c.next[0] + jnp.cumsum(free, dtype=jnp.int32) - 1
        fresh = free & (new_index < n_valid)
        at = jnp.clip(new_index, 0, size - 1)
        t_new, p_new = _take(targets, at), _take(params, at)
        s_new = init(_take(q0, at), t_new)
        s_new = s_new.replace(status=jnp.where(fresh, s_new.status, EMPTY))
        n_free = jnp.sum(free, dtype=jnp.int32)
        state = _select(free, s_new, c.state)
        # with groups, the running plans first (a stable order), so a step skips the
        # groups behind them; without, the slots stay where they are
        order = (jnp.arange(state.status.shape[0]) if group is None
                 else jnp.argsort(state.status != pl.RUNNING, stable=True))
        return c._replace(
            state=_take(state, order),
            target=_take(_select(free, t_new, c.target), order),
            params=_take(_select(free, p_new, c.params), order),
            index=jnp.where(free, new_index, c.index)[order],
            next=jnp.minimum(c.next + n_free, n_valid),
            done=c.done + jnp.sum(finished, dtype=jnp.int32),
            results=results,
        )

    def front_step(c: _Carry) -> _Carry:
        """One step of the first ``size`` lanes (all of them without groups)."""
        size = c.index.shape[0] if group is None else group

        def part(a):
            return a[:size]

        state = jax.tree.map(part, c.state)
        new, obs = step(state, jax.tree.map(part, c.target), jax.tree.map(part, c.params))
        c = c._replace(state=jax.tree.map(lambda a, x: a.at[:size].set(x), c.state, new))
        if not recording:
            return c
        n_queue = c.results.step.shape[0]
        where = jnp.where(state.status == pl.RUNNING, part(c.index), n_queue)
        rec = row(state, obs)
        records = jax.tree.map(lambda r, x: r.at[where, state.step].set(x, mode="drop"),
                               c.records, rec)
        return c._replace(records=records)

    def rotate(c: _Carry) -> _Carry:
        """The slots moved ``group`` places towards the front (the first group last)."""
        def roll(a):
            return jnp.concatenate([a[group:], a[:group]], 0)

        return c._replace(state=jax.tree.map(roll, c.state),
                          target=jax.tree.map(roll, c.target),
                          params=jax.tree.map(roll, c.params), index=roll(c.index))

    def one_step(_, c: _Carry) -> _Carry:
        slots = c.index.shape[0]
        if group is None or group == slots:
            return front_step(c)
        # each group in turn is brought to the front, stepped if it is at or before the
        # group of the last running plan, and moved to the back: a step always runs at
        # static offsets (XLA:CPU runs one at a dynamic offset 1.5x slower:
        # benchmarks/group_step.py)
        running = c.state.status == pl.RUNNING
        last = jnp.max(jnp.where(running, jnp.arange(slots, dtype=jnp.int32), -1))
        n_groups = (last + group) // group

        def body(g, c):
            return rotate(jax.lax.cond(g < n_groups, front_step, lambda c: c, c))

        return jax.lax.fori_loop(0, slots // group, body, c)

    def advance(c: _Carry, queue, n_valid, n_chunks) -> _Carry:
        n_valid = n_valid[0]
        c = refill(c, queue, n_valid)

        def cond(kc):
            k, c = kc
            return (k < n_chunks) & jnp.any(c.state.status == pl.RUNNING)

        def body(kc):
            k, c = kc
            c = jax.lax.fori_loop(0, chunk_steps, one_step, c)
            return k + 1, refill(c, queue, n_valid)

        return jax.lax.while_loop(cond, body, (jnp.zeros((), jnp.int32), c))[1]

    def finish(results: pl.PlanState, targets: tg.Target) -> pl.Outcome:
        return jax.vmap(lane.outcome)(results, targets)

    return advance, finish


#: Compiled loops ``_programs`` keeps (least recently used dropped first): a run and a
#: recording loop for each planner ``planner.make`` keeps (``planner.CACHE_SIZE``), so a
#: run's planners never recompile between its parts, while a long session that sweeps
#: many options does not hold every program for the process's life.
PROGRAM_CACHE_SIZE = 2 * pl.CACHE_SIZE


@functools.lru_cache(maxsize=PROGRAM_CACHE_SIZE)
def _programs(lane: pl.Lane, chunk_steps: int, devices: tuple, recording: bool,
              static=None, group: int | None = None):
    """The ``advance`` and ``finish`` programs of one (lane functions, cadence, devices,
    group size). ``static``: what determines ``lane`` (``(robot, options)`` of
    ``planner.make``), the key of their traced form on disk (``warmstart``); ``None``:
    traced in every process."""
    advance = _device_loop(lane, chunk_steps, recording, group)[0]
    if len(devices) > 1:
        mesh = jax.sharding.Mesh(np.array(devices), ("lanes",))
        spec = jax.sharding.PartitionSpec("lanes")
        advance = jax.shard_map(advance, mesh=mesh,
                                in_specs=(spec, spec, spec, jax.sharding.PartitionSpec()),
                                out_specs=spec, check_vma=False)
    what = " (recording)" if recording else ""
    settings = None if static is None else (static, chunk_steps, recording, group)
    return (_Compiled(advance, "planner loop" + what, settings, donate_argnums=(0,)),
            _outcome(lane, devices, static))


@functools.lru_cache(maxsize=pl.CACHE_SIZE)
def _outcome(lane: pl.Lane, devices: tuple, static=None):
    """The jitted ``finish`` (recording or not: one program; one per planner that
    ``planner.make`` keeps, ``planner.CACHE_SIZE``)."""
    finish = _device_loop(lane, 1, False)[1]
    if len(devices) > 1:
        mesh = jax.sharding.Mesh(np.array(devices), ("lanes",))
        spec = jax.sharding.PartitionSpec("lanes")
        finish = jax.shard_map(finish, mesh=mesh, in_specs=(spec, spec), out_specs=spec,
                               check_vma=False)
    return _Compiled(finish, "outcome", static)


class _Compiled:
    """A function compiled ahead of time once per argument signature, so a run can say
    when it compiles (``on_compile``) -- or loads a program from the persistent
    compilation cache instead. It is lowered through ``warmstart.lower``: with
    ``static`` settings, a later process reads the traced program from disk instead of
    tracing it again."""

    def __init__(self, fn, name: str, static=None, donate_argnums: tuple[int, ...] = ()):
        self.fn, self.name, self.programs = fn, name, {}
        self.static, self.donate = static, donate_argnums
        self.untold: dict = {}  # signature -> how ``prepare`` got its program, not yet said

    def __call__(self, *args, on_compile=None):
        return self.ready(*args, on_compile=on_compile)(*args)

    def ready(self, *args, on_compile=None, tell: bool = True) -> Callable:
        """The compiled program for these arguments' signature (compiled, or loaded,
        now if this object has not compiled it yet). ``tell=False`` (``prepare``) keeps
        what ``on_compile`` would hear for the first call that tells, so a run's lines
        come where it uses the program (an input refused meanwhile is one line)."""
        leaves, tree = jax.tree.flatten(args)
        key = (tree, tuple((np.shape(a), a.dtype if hasattr(a, "dtype") else type(a),
                            getattr(a, "sharding", None)) for a in leaves))
        program = self.programs.get(key)
        if program is None:
            if on_compile is not None and tell:
                on_compile(self.name, None)
            with _cache_hits() as hits:
                t0 = time.perf_counter()
                lowered, _, stored = warmstart.lower(self.fn, args, self.name, self.static,
                                                     self.donate)  # tracing, or its file
                t1 = time.perf_counter()
                program = lowered.compile()
            done = (time.perf_counter() - t0, hits[0] > 0, t1 - t0, stored)
            self.programs[key] = program
            if not tell:
                self.untold[key] = done
            elif on_compile is not None:
                on_compile(self.name, done)
        elif tell and key in self.untold:
            done = self.untold.pop(key)
            if on_compile is not None:
                on_compile(self.name, None)
                on_compile(self.name, done)
        return program


#: The event ``jax.monitoring`` records when a program is loaded from the persistent
#: compilation cache.
CACHE_HIT_EVENT = "/jax/compilation_cache/cache_hits"


@contextlib.contextmanager
def _cache_hits():
    """Count the programs loaded from the persistent compilation cache inside the block:
    yields a one-element list that the count goes to. The ``jax.monitoring`` listener is
    registered on entry and unregistered on exit (nothing is registered at import), and
    counts this thread's loads only (JAX records them in the thread that compiles;
    ``prepare`` compiles beside other work)."""
    hits, here = [0], threading.get_ident()

    def count(event: str, **_) -> None:
        if event == CACHE_HIT_EVENT and threading.get_ident() == here:
            hits[0] += 1

    jax.monitoring.register_event_listener(count)
    try:
        yield hits
    finally:
        jax.monitoring.unregister_event_listener(count)


#: The event ``jax.monitoring`` records (a duration) when a program has been lowered: its
#: XLA compilation, or its load from the persistent compilation cache, follows.
LOWERED_EVENT = "/jax/core/compile/jaxpr_to_mlir_module_duration"
#: JAX's logger and record (DEBUG) of a persistent-cache miss, just before XLA compiles.
MISS_LOGGER, MISS_RECORD = "jax._src.compiler", "PERSISTENT COMPILATION CACHE MISS"
QUIET_ENV = "JAXCR_QUIET"  #: ``1`` silences ``compile_notice``


class _Misses(logging.Filter):
    """On ``MISS_LOGGER``: calls ``on_miss`` for a miss record of thread ``thread``;
    passes only the records at or above ``level`` (the logger's level before
    ``compile_watch`` lowered it)."""

    def __init__(self, on_miss: Callable[[], None], level: int, thread: int):
        super().__init__()
        self.on_miss, self.level, self.thread = on_miss, level, thread

    def filter(self, record: logging.LogRecord) -> bool:
        if str(record.msg).startswith(MISS_RECORD) and record.thread == self.thread:
            self.on_miss()
        return record.levelno >= self.level


@contextlib.contextmanager
def compile_watch(notice: Callable[[], None]):
    """Call ``notice()`` at most once if this process is about to compile an XLA program
    inside the block: one it has not compiled before that the persistent compilation
    cache does not hold (JAX's ``MISS_RECORD``, logged before XLA starts; with the cache
    off, once a program is lowered: ``LOWERED_EVENT``). A program loaded from the cache
    calls nothing (its ``CACHE_HIT_EVENT`` comes only once it is loaded, so the miss,
    not the hit, says beforehand). JAX's compiler logger is set to DEBUG inside the
    block, its records below its former level dropped as before. Only this thread's
    compilations count (JAX logs and records them in the thread that compiles)."""
    spent, here = [False], threading.get_ident()

    def fire() -> None:
        spent[0], was = True, spent[0]
        if not was:
            notice()

    def lowered(event: str, *_, **__) -> None:
        if (event == LOWERED_EVENT and not jax.config.jax_compilation_cache_dir
                and threading.get_ident() == here):
            fire()

    log = logging.getLogger(MISS_LOGGER)
    level, misses = log.level, _Misses(fire, log.getEffectiveLevel(), here)
    log.addFilter(misses)
    log.setLevel(logging.DEBUG)
    jax.monitoring.register_event_duration_secs_listener(lowered)
    try:
        yield
    finally:
        jax.monitoring.unregister_event_duration_listener(lowered)
        log.removeFilter(misses)
        log.setLevel(level)


def compile_notice(name: str, options, lanes: int, quiet: bool = False):
    """``compile_watch`` printing one line to stderr, ``jaxcr: compiling the <name> planner
    for N lanes (...)`` (``options``: the planner's, for the time it may take); nothing
    with ``quiet`` or ``JAXCR_QUIET=1``. A line, not a ``logging`` record: without a
    handler an INFO record shows nowhere, and a library that installs one overrides the
    application's logging."""
    if quiet or os.environ.get(QUIET_ENV, "").strip().lower() in ("1", "true", "yes", "on"):
        return contextlib.nullcontext()
    eta = "~1-3 min" if options.objective != "none" or options.base == "free" else "~10-60 s"
    kept = "cached afterwards" if jax.config.jax_compilation_cache_dir else "kept for now"
    line = (f"jaxcr: compiling the {name} planner for {lanes} lane{'s' * (lanes != 1)} "
            f"(first call with these shapes; {eta} on a 2-core CPU, {kept}; quiet=True or "
            f"{QUIET_ENV}=1 silences this)")
    return compile_watch(lambda: print(line, file=sys.stderr, flush=True))


def _placer(devices: tuple) -> Callable:
    """Put a pytree on the device(s), sharded on the leading axis if more than one."""
    if len(devices) == 1:
        return lambda tree: jax.device_put(tree, devices[0])
    mesh = jax.sharding.Mesh(np.array(devices), ("lanes",))
    sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("lanes"))
    return lambda tree: jax.device_put(tree, sharding)


def _zeros(shapes, n: int, lead: int):
    """Host zeros of ``shapes`` (a pytree of per-``n``-lane shape structs), ``lead`` blocks."""
    return jax.tree.map(
        lambda s: np.zeros((lead * n,) + tuple(s.shape[1:]), s.dtype), shapes)


class _Setup(NamedTuple):
    """A call's programs and its first arguments, on the device(s) (``_setup``)."""

    advance: _Compiled
    finish: _Compiled
    carry: _Carry
    queue: tuple
    n_valid: jax.Array
    n_chunks: jax.Array
    order: np.ndarray  # (B,) the queue position of each plan


def _setup(planner: pl.Planner, q0, targets, params, settings: Settings, devices,
           recording: bool) -> _Setup:
    settings = Settings(*settings).check()
    q0 = np.asarray(q0)
    n = q0.shape[0]
    devices = tuple(devices) if devices is not None else tuple(jax.devices())
    n_dev = len(devices)
    size, slots = queue_size(n, settings, n_dev, devices[0].platform)
    # plan i goes to device i % D at position i // D; pads repeat plan 0 and never run
    pos = np.arange(size * n_dev)
    plan = (pos % size) * n_dev + pos // size
    n_valid = np.array([len(range(d, n, n_dev)) for d in range(n_dev)], np.int32)
    real = plan < n
    take = np.where(real, plan, 0)
    host_p = params.broadcast(n, q0.dtype)
    queue = jax.tree.map(lambda a: np.asarray(a)[take],
                         (q0, jax.tree.map(np.asarray, targets), host_p))
    lane = planner.lane
    first = np.arange(slots)
    shapes = jax.eval_shape(jax.vmap(lane.init), queue[0][first], _take(queue[1], first))
    state = _zeros(shapes, slots, n_dev)
    state = state.replace(status=np.full_like(state.status, EMPTY))
    records = None
    if recording:
        t_len = pl.n_records(planner.options)
        one = jax.eval_shape(jax.vmap(lambda s, t, p: lane.record(s, lane.step(s, t, p)[1])),
                             shapes, _take(queue[1], first), _take(queue[2], first))
        records = jax.tree.map(
            lambda s: np.zeros((n_dev * size, t_len) + tuple(s.shape[1:]), s.dtype), one)
    carry = _Carry(
        state=state,
        target=jax.tree.map(lambda a: np.repeat(a[:1], slots * n_dev, 0), queue[1]),
        params=jax.tree.map(lambda a: np.repeat(a[:1], slots * n_dev, 0), queue[2]),
        index=np.zeros(slots * n_dev, np.int32),
        next=np.zeros(n_dev, np.int32),
        done=np.zeros(n_dev, np.int32),
        results=_zeros(shapes, size, n_dev),
        records=records,
    )
    put = _placer(devices)
    static = (planner.robot, planner.options)  # what the lane is made of, when it is
    static = static if pl.make(*static).lane is lane else None  # planner.make's lane
    platform = devices[0].platform
    group = group_size(slots, default_group(platform) if settings.group is None
                       else settings.group)
    advance, finish = _programs(lane, settings.chunk_steps, devices, recording, static,
                                None if group == slots else group)
    n_chunks = jnp.asarray(max(1, settings.poll_steps // settings.chunk_steps), jnp.int32)
    order = np.argsort(np.where(real, plan, n + pos))[:n]  # queue position of each plan
    return _Setup(advance, finish, put(carry), put(queue), put(n_valid), n_chunks, order)


def _drive(planner: pl.Planner, q0, targets, params, settings: Settings, devices,
           on_chunk, on_compile, recording: bool):
    got = _setup(planner, q0, targets, params, settings, devices, recording)
    n = len(got.order)
    carry, done = got.carry, 0
    while done < n:
        carry = got.advance(carry, got.queue, got.n_valid, got.n_chunks,
                            on_compile=on_compile)
        done = int(np.sum(np.asarray(carry.done)))
        if on_chunk is not None:
            on_chunk(done, n)
    out = got.finish(carry.results, got.queue[1], on_compile=on_compile)
    recs = carry.records
    out = pl.Outcome(*(np.asarray(v)[got.order] for v in out))
    if recs is not None:
        recs = pl.Trajectory(*(np.asarray(v)[got.order] for v in recs))
    return out, recs


def prepare(planner: pl.Planner, q0: np.ndarray, targets: tg.Target, params: Params,
            settings: Settings = Settings(), devices: list | None = None,
            recording: bool = False) -> None:
    """Compile (or load) the programs ``run`` (``record`` with ``recording``) would for
    these arguments, the loop and the outcome side by side, without planning: a later
    call of the same shapes, planner, settings and devices starts at once, and its
    ``on_compile`` hears then how each program was got (compiled or loaded, in how
    many seconds). Safe beside other JAX work in other threads: the CLI compiles a
    run's programs this way while its first-step checks compile theirs
    (``runner.compiling``). Arguments as ``run``; only their shapes and dtypes matter."""
    got = _setup(planner, q0, targets, params, settings, devices, recording)
    with beside(lambda: got.finish.ready(got.carry.results, got.queue[1], tell=False)):
        got.advance.ready(got.carry, got.queue, got.n_valid, got.n_chunks, tell=False)


@contextlib.contextmanager
def beside(work: Callable[[], object]):
    """Run ``work()`` in a thread while the block runs (XLA compiles outside Python's
    lock, so two compilations share the cores). On leaving, the thread is waited for,
    on Ctrl-C too, saying so on stderr: a process that exits while XLA compiles in
    another thread aborts. An error of the block wins, else ``work``'s is raised here."""
    failed: list[BaseException] = []

    def run() -> None:
        try:
            work()
        except BaseException as exc:  # noqa: BLE001 -- raised in the caller's thread
            failed.append(exc)

    thread = threading.Thread(target=run, name="jaxcr-compile", daemon=True)
    thread.start()
    try:
        yield
    finally:
        if thread.is_alive() and sys.exc_info()[0] is KeyboardInterrupt:
            print("interrupted: waiting for the compilation under way to end",
                  file=sys.stderr, flush=True)
        thread.join()
    if failed:
        raise failed[0]


def run(
    planner: pl.Planner,
    q0: np.ndarray,
    targets: tg.Target,
    params: Params,
    settings: Settings = Settings(),
    devices: list | None = None,
    on_chunk: Callable[[int, int], None] | None = None,
    on_compile: Callable[[str, tuple | None], None] | None = None,
) -> pl.Outcome:
    """Plan all lanes; returns the ``Outcome`` as numpy arrays, leading axis B.

    Args:
      planner: ``planner.make(robot, options)``.
      q0: ``(B, 2S)`` start configurations (rad).
      targets: ``Target`` with leaves of leading axis B.
      params: ``Params`` with scalar or ``(B,)`` leaves (scalars are broadcast).
      settings: scheduling (speed only).
      devices: devices to deal the lanes over (default ``jax.devices()``).
      on_chunk: called on the host between compiled calls as ``on_chunk(n_done, B)``.
      on_compile: called as ``on_compile(name, None)`` before a program is compiled and
        ``on_compile(name, (seconds, from_cache, trace_seconds, from_store))`` after
        (``from_cache``: loaded from the persistent compilation cache; ``trace_seconds``
        of ``seconds`` went to tracing and lowering, or with ``from_store`` to reading
        the traced program from ``warmstart``'s store instead).
    """
    return _drive(planner, q0, targets, params, settings, devices, on_chunk, on_compile,
                  False)[0]


def record(planner: pl.Planner, q0: np.ndarray, targets: tg.Target, params: Params,
           settings: Settings = Settings(), devices: list | None = None,
           on_compile: Callable[[str, tuple | None], None] | None = None,
           ) -> tuple[pl.Outcome, pl.Trajectory]:
    """``run`` that also records every step: ``(Outcome (B), Trajectory (B, T))``, numpy,
    ``T = planner.n_records(options)``, the same records as ``planner.rollout`` (after a plan stops,
    its last configuration repeats with the final status)."""
    out, rec = _drive(planner, q0, targets, params, settings, devices, None, on_compile, True)
    steps, status = np.asarray(out.steps), np.asarray(out.status)
    t = np.arange(rec.status.shape[1])
    after = t[None, :] > steps[:, None]  # records after the stop repeat the last one
    last = steps[:, None]
    filled = []
    for name, a in zip(pl.Trajectory._fields, rec):
        a = np.array(a)
        rep = np.take_along_axis(a, last.reshape(last.shape + (1,) * (a.ndim - 2)), 1)
        a = np.where(after.reshape(after.shape + (1,) * (a.ndim - 2)), rep, a)
        filled.append(a)
    rec = pl.Trajectory(*filled)
    rec = rec._replace(status=np.where(after, status[:, None], rec.status))
    return out, rec
