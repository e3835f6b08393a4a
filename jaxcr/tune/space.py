"""The ``tune:`` section of a tune config and the searched space ``u in [0, 1]^D``.

``TuneConfig`` is an experiment config (``jaxcr.config``) plus ``tune:`` (the package
docstring lists its keys); ``check`` validates what pydantic cannot and returns the
``Space`` that maps search coordinates to each variant's ``Params``.
"""

from __future__ import annotations

import dataclasses
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, create_model

from jaxcr import config as cfg
from jaxcr import objectives
from jaxcr.errors import ConfigError, show, suggest
from jaxcr.params import Params

ParamName = Literal[tuple(f.name for f in dataclasses.fields(Params))]  # type: ignore[valid-type]


class SearchParam(cfg.Strict):
    """One searched ``Params`` leaf: ``[low, high]``, in log space if ``log``; shared by
    every variant, or only by ``variants``."""

    name: ParamName
    low: cfg.PosFloat
    high: cfg.PosFloat
    log: bool = True
    variants: list[str] = []


class Evaluation(cfg.Strict):
    """The final evaluation of start versus tuned values (a held-out seed)."""

    seed: Annotated[int, Field(ge=0, lt=2**31)] = 1
    rounds: cfg.PosInt = 1000


def _weights_model() -> type[cfg.Strict]:
    """The ``tune.weights`` model: one field per ``objectives.PlannerWeights`` field, with
    its default (so the weights and their defaults are written once, there); weights
    >= 0, ``steps_scale`` > 0."""
    fields = {}
    for name, default in objectives.PlannerWeights._field_defaults.items():
        bound = (Field(gt=0, allow_inf_nan=False) if name == "steps_scale"
                 else Field(ge=0, allow_inf_nan=False))
        fields[name] = (Annotated[float, bound], default)
    return create_model("Weights", __base__=cfg.Strict, __doc__=_WEIGHTS_DOC, **fields)


_WEIGHTS_DOC = "``objectives.PlannerWeights`` (the ``planner`` objective)."
Weights = _weights_model()


class Tune(cfg.Strict):
    """The ``tune:`` section (module docstring)."""

    objective: Literal["planner", "paper_match"] = "planner"
    iterations: cfg.PosInt = 50
    population: Annotated[int, Field(ge=2)] = 32
    rounds: cfg.PosInt = 256
    seed: Annotated[int, Field(ge=0, lt=2**31)] = 100
    learning_rate: cfg.PosFloat = 0.05
    learning_rate_decay: Annotated[float, Field(ge=0, le=1)] = 0.1
    sigma: cfg.PosFloat = 0.1
    sigma_learning_rate: Annotated[float, Field(ge=0, allow_inf_nan=False)] = 0.1
    search: Annotated[list[SearchParam], Field(min_length=1)]
    weights: Weights = Weights()
    evaluation: Evaluation = Evaluation()


class TuneConfig(cfg.Config):
    """An experiment config with a ``tune:`` section (``rounds``, unused by the tuning,
    defaults to ``tune.evaluation.rounds``)."""

    tune: Tune

    def model_post_init(self, _context) -> None:
        if self.rounds is None:
            object.__setattr__(self, "rounds", self.tune.evaluation.rounds)


@dataclasses.dataclass(frozen=True)
class Space:
    """The searched coordinates: ``u in [0, 1]^D`` <-> ``Params`` values per variant.

    Attributes:
      names: ``(D,)`` the searched leaves. keys: ``(D,)`` their history names
        (``k_rot`` or ``k_atto@with_posture``).
      low, high: ``(D,)`` bounds. log: ``(D,)`` log-space interpolation.
      applies: ``(D, V)`` bool, which variants each coordinate sets.
      u0: ``(D,)`` the start values' coordinates.
    """

    names: tuple[str, ...]
    keys: tuple[str, ...]
    low: np.ndarray
    high: np.ndarray
    log: np.ndarray
    applies: np.ndarray
    u0: np.ndarray

    def values(self, u: np.ndarray) -> np.ndarray:
        """``(..., D)`` Params values of coordinates ``u``."""
        u = np.clip(np.asarray(u, np.float64), 0.0, 1.0)
        lin = self.low + u * (self.high - self.low)
        lg = np.exp(np.log(self.low) + u * (np.log(self.high) - np.log(self.low)))
        return np.where(self.log, lg, lin)

    def coordinates(self, values: np.ndarray) -> np.ndarray:
        """Inverse of ``values``."""
        v = np.asarray(values, np.float64)
        lin = (v - self.low) / (self.high - self.low)
        lg = (np.log(v) - np.log(self.low)) / (np.log(self.high) - np.log(self.low))
        return np.where(self.log, lg, lin)

    def params(self, variants, value: np.ndarray) -> list[Params]:
        """Each variant's ``Params`` with the searched values ``(D,)`` applied."""
        out = []
        for j, v in enumerate(variants):
            changes = {n: float(x) for n, x, a in zip(self.names, value, self.applies[:, j]) if a}
            out.append(v.params.replace(**changes))
        return out


def make_space(resolved: cfg.Resolved) -> Space:
    """The ``Space`` of ``tune.search`` (``ConfigError`` on a bad entry)."""
    tune = resolved.config.tune
    names_v = resolved.variant_names
    names, keys, lows, highs, logs, applies, starts = [], [], [], [], [], [], []
    for i, sp in enumerate(tune.search):
        where = f"tune.search.{i}"
        for k, vn in enumerate(sp.variants):
            if vn not in names_v:
                raise ConfigError(f"{where}.variants.{k}",
                                  f"unknown variant {vn!r}{suggest(vn, names_v)}")
        if not sp.low < sp.high:
            raise ConfigError(where, f"expected low < high, got [{sp.low}, {sp.high}]")
        mask = np.array([not sp.variants or n in sp.variants for n in names_v])
        key = sp.name if not sp.variants else f"{sp.name}@{'+'.join(sp.variants)}"
        if key in keys:
            raise ConfigError(where, f"duplicate search entry {key!r}")
        for j in np.flatnonzero(mask):
            for other in range(len(names)):
                if names[other] == sp.name and applies[other][j]:
                    raise ConfigError(where, f"{sp.name} of variant {names_v[j]!r} is searched "
                                      f"twice (also tune.search.{other})")
        start = {float(getattr(resolved.variants[j].params, sp.name)) for j in np.flatnonzero(mask)}
        if len(start) != 1:
            raise ConfigError(where, f"expected one start value of {sp.name} for the variants it "
                              f"sets, got {sorted(start)}")
        x0 = start.pop()
        if not sp.low <= x0 <= sp.high:
            raise ConfigError(where, f"expected the start value {sp.name} = {x0} within "
                              f"[{sp.low}, {sp.high}]")
        names.append(sp.name)
        keys.append(key)
        lows.append(sp.low)
        highs.append(sp.high)
        logs.append(sp.log)
        applies.append(mask)
        starts.append(x0)
    space = Space(tuple(names), tuple(keys), np.array(lows), np.array(highs), np.array(logs),
                  np.array(applies), np.zeros(len(names)))
    return dataclasses.replace(space, u0=space.coordinates(np.array(starts)))


def check(resolved: cfg.Resolved) -> Space:
    """Tune-specific cross-field checks; returns the search space."""
    config = resolved.config
    tune = config.tune
    if config.scenario.kind != "box":
        raise ConfigError("scenario.kind", "expected 'box' for tuning (fresh random targets "
                          f"every iteration), got {config.scenario.kind!r}")
    if tune.population % 2:
        raise ConfigError("tune.population", f"expected an even number (antithetic pairs), "
                          f"got {tune.population}")
    if tune.evaluation.seed == tune.seed:
        raise ConfigError("tune.evaluation.seed", f"expected a seed other than tune.seed "
                          f"(held out from tuning), got {tune.evaluation.seed}")
    if tune.objective == "paper_match":
        missing = [n for n in resolved.variant_names if n not in config.paper]
        if missing:
            raise ConfigError("paper", f"expected the paper's numbers for every variant of "
                              f"objective paper_match, missing {show(missing)}")
    return make_space(resolved)
