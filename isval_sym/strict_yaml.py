"""Strict YAML reading shared by specs (``spec``) and manifests (``manifest``).

``yaml.safe_load`` lets a repeated key silently win (``points: 10`` then ``points: 1e6``:
the second is used) and expands merge keys (``<<: *defaults``), so what is checked need
not be what the author reads.  Here:

- a repeated key in any mapping (top level, nested, flow style, quoted or not) and a
  merge key ``<<`` are refused;
- anchors and aliases are refused (a document is read as written: no shared or
  exponentially expanded nodes);
- any YAML error becomes one :class:`SpecError` ``<file>: yaml: line L, column C: problem``
  (exit 2, never a traceback), as does a document nested too deeply.

:class:`StrictLoader` keeps YAML's scalar types (manifests need ``points: 4096`` as an
int); :class:`NumberTextLoader` keeps numbers as their text (a spec reads ``0.1`` as the
exact decimal it writes, see ``exprparse``).
"""
from __future__ import annotations

from typing import Any

import yaml

from .errors import SpecError


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses repeated keys and merge keys."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                raise yaml.constructor.ConstructorError(None, None, "merge keys (<<) are not allowed",
                                                        key_node.start_mark)
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
                seen.add(key)
            except TypeError:
                continue   # unhashable: the base constructor reports it
            if duplicate:
                raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}",
                                                        key_node.start_mark)
        return super().construct_mapping(node, deep=deep)


class NumberTextLoader(StrictLoader):
    """StrictLoader that keeps int and float scalars as their text."""

    def construct_number_text(self, node: yaml.ScalarNode) -> str:
        return str(self.construct_scalar(node))


NumberTextLoader.add_constructor("tag:yaml.org,2002:int", NumberTextLoader.construct_number_text)
NumberTextLoader.add_constructor("tag:yaml.org,2002:float", NumberTextLoader.construct_number_text)


def load(text: str, path: str, loader: type[StrictLoader] = StrictLoader) -> Any:
    """The document in ``text`` read with ``loader``; bad YAML raises a one-line SpecError
    naming ``path`` and the field ``yaml``."""
    try:
        for token in yaml.scan(text, Loader=yaml.SafeLoader):
            if isinstance(token, (yaml.AliasToken, yaml.AnchorToken)):
                mark = token.start_mark
                raise SpecError(path, "yaml", f"line {mark.line + 1}: anchors and aliases are not allowed")
        return yaml.load(text, Loader=loader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark else ""
        problem = getattr(err, "problem", None) or str(err).splitlines()[0]
        raise SpecError(path, "yaml", f"{where}{problem}") from None
    except RecursionError:
        raise SpecError(path, "yaml", "nested too deeply") from None
