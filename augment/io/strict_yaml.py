"""``yaml.SafeLoader`` made strict for hand-written configs: duplicate keys are errors, and a document
may not expand, through its aliases, past ``MAX_NODES`` values (a "billion laughs" document is a few
hundred bytes that expand to billions of values).

The expanded size is counted on the composed node graph before any Python object is built: each
node's size is computed once (memoised), so the check takes time and memory linear in the file.
"""

from __future__ import annotations

from typing import Any

import yaml

from ..errors import InputError, quoted

MAX_NODES = 100_000
"""Values a document may expand to, each alias counted at every place it is used (a recipe has a few
hundred; the largest shipped config well under a thousand)."""

_MERGE = "tag:yaml.org,2002:merge"


class _Refused(Exception):
    """A document this loader will not construct; the message says why and where."""


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    return []


def _expanded_size(node: yaml.Node, memo: dict[int, int], active: set[int]) -> int:
    """Values under ``node`` with every alias expanded; _Refused past MAX_NODES or for a cycle."""
    key = id(node)
    if key in memo:
        return memo[key]
    if key in active:
        raise _Refused(f"line {node.start_mark.line + 1}: an alias refers to a node that contains it")
    active.add(key)
    total = 1
    for child in _children(node):
        total += _expanded_size(child, memo, active)
        if total > MAX_NODES:
            raise _Refused(f"expands to more than {MAX_NODES:,} values through its aliases (*name), from line "
                           f"{node.start_mark.line + 1}; a config needs far fewer (a 'billion laughs' document?)")
    active.discard(key)
    memo[key] = total
    return total


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate mapping keys and documents too large once aliases expand."""

    def construct_document(self, node: yaml.Node) -> Any:
        _expanded_size(node, {}, set())
        return super().construct_document(node)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[tuple[str, str], int] = {}
        for key_node, _ in node.value:
            if key_node.tag == _MERGE or not isinstance(key_node, yaml.ScalarNode):
                continue  # '<<' merges may be overridden by explicit keys, as YAML defines
            line, key = key_node.start_mark.line + 1, (key_node.tag, key_node.value)
            if key in seen:
                raise _Refused(f"line {line}: duplicate key {quoted(key_node.value)} (first on line {seen[key]})")
            seen[key] = line
        return super().construct_mapping(node, deep=deep)


def load(text: str, where: str) -> Any:
    """The one document in ``text``; InputError (prefixed with ``where``) for a duplicate key, an alias
    expansion past MAX_NODES or nesting too deep to read; ``yaml.YAMLError`` for bad syntax."""
    loader = StrictLoader(text)
    try:
        return loader.get_single_data()
    except _Refused as exc:
        raise InputError(f"{where}: {exc}") from None
    except RecursionError:
        raise InputError(f"{where}: nested too deeply to read") from None
    finally:
        loader.dispose()
