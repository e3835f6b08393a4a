"""The hardened YAML reader of config files and ``--set`` values.

A safe loader that reads ``1e-3`` as a float (YAML 1.2) and refuses duplicate keys,
over-long texts and alias bombs; every problem is one ``ConfigError`` line naming the
file (or ``--set`` key) and the position.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from jaxcr.errors import ConfigError, show

_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


class _Loader(yaml.SafeLoader):
    """Safe YAML loader that also reads ``1e-3`` as a float (YAML 1.2) and rejects
    duplicate mapping keys."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=True)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep)


_Loader.yaml_implicit_resolvers = {
    k: [r for r in v if r[0] != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT, list("-+0123456789."))


#: The largest config text read (characters): configs are a few kB.
MAX_YAML_CHARS = 1_000_000
#: The most nodes a YAML document may expand to, counting every alias use in full:
#: bounds "billion laughs" documents, whose aliases expand exponentially.
MAX_YAML_NODES = 100_000


def _expanded_nodes(node: yaml.Node, limit: int) -> int:
    """Nodes of ``node`` with every alias counted in full (stops past ``limit``)."""
    memo: dict[int, int] = {}

    def count(n: yaml.Node) -> int:
        key = id(n)
        if key in memo:
            return memo[key]
        memo[key] = 1  # a recursive alias counts once (construction rejects nothing here)
        if isinstance(n, yaml.SequenceNode):
            total = 1 + sum(count(c) for c in n.value)
        elif isinstance(n, yaml.MappingNode):
            total = 1 + sum(count(k) + count(v) for k, v in n.value)
        else:
            total = 1
        memo[key] = min(total, limit + 1)
        return memo[key]

    return count(node)


def parse_yaml(text: str, where: str) -> Any:
    """YAML text -> Python data (``ConfigError`` naming ``where`` and the position).

    Refuses texts over ``MAX_YAML_CHARS`` characters and documents that expand to more
    than ``MAX_YAML_NODES`` nodes (aliases counted in full) before building them.
    """
    if len(text) > MAX_YAML_CHARS:
        raise ConfigError(where, f"expected at most {MAX_YAML_CHARS} characters of YAML, "
                                 f"got {len(text)}")
    loader = _Loader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        if _expanded_nodes(node, MAX_YAML_NODES) > MAX_YAML_NODES:
            raise ConfigError(where, f"expected YAML of at most {MAX_YAML_NODES} nodes with "
                                     "aliases expanded, got more (an alias bomb?)")
        return loader.construct_document(node)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        pos = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigError(where, f"invalid YAML{pos}: {' '.join(str(problem).split())}") from None
    except RecursionError:
        raise ConfigError(where, "expected YAML nested less deeply") from None
    finally:
        loader.dispose()


def read_mapping(path: str | Path) -> dict:
    """The YAML file at ``path`` as a dict (``ConfigError`` if missing, unreadable or not
    a mapping; an empty file is ``{}``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ConfigError("config", f"cannot read {str(p)!r}: {reason}") from None
    data = parse_yaml(text, str(p))
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(p), f"expected a mapping at the top level, got {show(data)}")
    return data
