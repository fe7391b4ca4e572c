"""Typed, path-aware reading of YAML mappings.

Every value read from a user file goes through a :class:`Node`, which knows the
file and the key path it came from, so that each error is one line naming
both (``scenario.yaml: obstacles[2].size: expected 3 positive numbers``).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Literal, overload

import yaml

from vfplan_pin.errors import InputError

__all__ = ["Node", "load_yaml", "MAX_FILE_BYTES", "MAX_YAML_NODES"]


#: Largest YAML file read [bytes]: at most this plus one byte is ever read (a device or a pipe too).
MAX_FILE_BYTES = 16 * 1024 * 1024
#: Most nodes of a YAML document once its aliases are expanded (each alias counted as the whole
#: value it names).  A 16 MB file without aliases has at most about 8 million nodes; a file of
#: aliases of aliases (an "alias bomb") can stand for billions in a few hundred bytes.
MAX_YAML_NODES = 4_000_000


class _TooLarge(yaml.YAMLError):
    """A document whose aliases expand to more than :data:`MAX_YAML_NODES` nodes, or refer to themselves."""

    def __init__(self, problem: str, mark=None):
        super().__init__(problem)
        self.problem = problem
        self.problem_mark = mark


def expanded_size(root: yaml.Node, limit: int = MAX_YAML_NODES) -> int:
    """How many nodes ``root`` stands for with every alias expanded (counted once per use), up to ``limit``.

    Linear in the number of distinct nodes (each is sized once); iterative (no recursion limit).

    Raises:
        _TooLarge: more than ``limit`` nodes, or an alias inside the value it names (a cycle).
    """
    size: dict[int, int] = {}
    on_path: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if isinstance(node, yaml.SequenceNode):
            children: list = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [x for pair in node.value for x in pair]
        else:
            children = []
        if done:
            on_path.discard(key)
            n = 1 + sum(size[id(c)] for c in children)
            if n > limit:
                raise _TooLarge(f"a document of at most {limit:,} values with its aliases expanded", node.start_mark)
            size[key] = n
            continue
        if key in size:
            continue
        on_path.add(key)
        stack.append((node, True))
        for c in children:
            if id(c) in on_path:
                raise _TooLarge("no alias inside the value it names (a recursive document)", c.start_mark)
            if id(c) not in size:
                stack.append((c, False))
    return size[id(root)]


class _UniqueKeyLoader(yaml.SafeLoader):
    """Safe YAML loader that rejects duplicate keys and alias bombs.

    Duplicate keys are refused instead of silently overwritten, and so are documents whose aliases expand
    to more than :data:`MAX_YAML_NODES` nodes.
    """

    def compose_document(self):
        node = super().compose_document()
        if node is not None:
            expanded_size(node)
        return node


def _construct_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode, deep: bool = False):
    loader.flatten_mapping(node)
    out: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, "found an unhashable key", key_node.start_mark
            ) from None
        if key in out:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r}", key_node.start_mark
            )
        out[key] = loader.construct_object(value_node, deep=deep)
    return out


_UniqueKeyLoader.add_constructor(
    yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping
)


def load_yaml(path: str | Path, error: type[InputError] = InputError) -> Any:
    """Read a YAML file with safe loading only.

    At most :data:`MAX_FILE_BYTES` + 1 bytes are read, whatever the file is (``/dev/zero``, a pipe).

    Raises:
        InputError: unreadable file, too large a file, malformed YAML, duplicate keys, a document
            whose aliases expand to more than :data:`MAX_YAML_NODES` nodes.
    """
    p = Path(path)
    too_big = error(str(p), "", f"a YAML file of at most {MAX_FILE_BYTES} bytes")
    try:
        if p.is_file() and p.stat().st_size > MAX_FILE_BYTES:
            raise too_big
        with open(p, "rb") as fh:
            raw = fh.read(MAX_FILE_BYTES + 1)
        if len(raw) > MAX_FILE_BYTES:
            raise too_big
        text = raw.decode("utf-8")
    except InputError:
        raise
    except (OSError, UnicodeDecodeError) as exc:
        raise error(str(p), "", f"a readable UTF-8 YAML file ({exc.__class__.__name__}: {exc})") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        if isinstance(exc, _TooLarge):
            raise error(str(p), "", f"{problem} (at {where})") from None
        raise error(str(p), "", f"well-formed YAML; {problem} at {where}") from None
    except RecursionError:
        raise error(str(p), "", "YAML nested less deeply") from None


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class Node:
    """A value from a user file, with the file name and its key path."""

    def __init__(self, value: Any, file: str, path: str = "", error: type[InputError] = InputError):
        self.value = value
        self.file = file
        self.path = path
        self.error = error

    # -- errors ---------------------------------------------------------
    def fail(self, expected: str, got: object = None) -> InputError:
        """The error of this value: the file, the key path, what was expected and what was found."""
        return self.error(self.file, self.path, expected, got)

    def _child_path(self, key: str | int) -> str:
        if isinstance(key, int):
            return f"{self.path}[{key}]"
        return f"{self.path}.{key}" if self.path else str(key)

    # -- mappings -------------------------------------------------------
    def mapping(self, allowed: set[str] | None = None) -> Node:
        """This value as a mapping with string keys (only ``allowed`` ones, when given)."""
        if not isinstance(self.value, Mapping):
            raise self.fail("a mapping", _typename(self.value))
        for k in self.value:
            if not isinstance(k, str):
                raise self.fail("string keys", k)
        if allowed is not None:
            unknown = sorted(set(self.value) - allowed)
            if unknown:
                bad = self.error(
                    self.file,
                    self._child_path(unknown[0]),
                    f"a known key; known keys here: {', '.join(sorted(allowed))}",
                )
                raise bad
        return self

    def has(self, key: str) -> bool:
        """Does this mapping have ``key``?"""
        return isinstance(self.value, Mapping) and key in self.value

    def __getitem__(self, key: str) -> Node:
        self.mapping()
        if key not in self.value:
            raise self.error(self.file, self._child_path(key), "a required key, missing")
        return Node(self.value[key], self.file, self._child_path(key), self.error)

    def get(self, key: str) -> Node | None:
        """The value at ``key``, or ``None`` if it is absent or empty."""
        self.mapping()
        if key not in self.value or self.value[key] is None:
            return None
        return Node(self.value[key], self.file, self._child_path(key), self.error)

    def items(self) -> Iterator[tuple[str, Node]]:
        """The mapping's keys and values, each value as a node."""
        self.mapping()
        for k, v in self.value.items():
            yield k, Node(v, self.file, self._child_path(k), self.error)

    # -- sequences ------------------------------------------------------
    def sequence(self, min_len: int = 0, max_len: int | None = None) -> list[Node]:
        """This value as a list of nodes, of ``min_len`` to ``max_len`` items."""
        if not isinstance(self.value, (list, tuple)):
            raise self.fail("a list", _typename(self.value))
        if len(self.value) < min_len:
            raise self.fail(f"a list of at least {min_len} item(s)", len(self.value))
        if max_len is not None and len(self.value) > max_len:
            raise self.fail(f"a list of at most {max_len} items", len(self.value))
        return [Node(v, self.file, self._child_path(i), self.error) for i, v in enumerate(self.value)]

    # -- scalars --------------------------------------------------------
    def string(self, choices: tuple[str, ...] | None = None) -> str:
        """This value as a non-empty string (one of ``choices``, when given)."""
        if not isinstance(self.value, str) or not self.value:
            raise self.fail("a non-empty string", _typename(self.value))
        if choices is not None and self.value not in choices:
            raise self.fail(f"one of: {', '.join(choices)}", self.value)
        return self.value

    def boolean(self) -> bool:
        """This value as a boolean."""
        if not isinstance(self.value, bool):
            raise self.fail("true or false", _typename(self.value))
        return self.value

    def number(
        self,
        *,
        min_value: float | None = None,
        max_value: float | None = None,
        positive: bool = False,
        what: str = "a finite number",
    ) -> float:
        """This value as a finite number, within the bounds given."""
        v = self.value
        if not _is_number(v) or not math.isfinite(float(v)):
            raise self.fail(what, v if _is_number(v) else _typename(v))
        v = float(v)
        if positive and v <= 0:
            raise self.fail(f"{what} > 0", v)
        if min_value is not None and v < min_value:
            raise self.fail(f"{what} >= {min_value:g}", v)
        if max_value is not None and v > max_value:
            raise self.fail(f"{what} <= {max_value:g}", v)
        return v

    def integer(self, *, min_value: int | None = None, max_value: int | None = None) -> int:
        """This value as an integer, within the bounds given."""
        v = self.value
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.fail("an integer", v if _is_number(v) else _typename(v))
        if min_value is not None and v < min_value:
            raise self.fail(f"an integer >= {min_value}", v)
        if max_value is not None and v > max_value:
            raise self.fail(f"an integer <= {max_value}", v)
        return int(v)

    @overload
    def vector(self, n: Literal[2], *, positive: bool = ..., nonnegative: bool = ...,
               max_abs: float | None = ..., min_len: int = ...) -> tuple[float, float]: ...

    @overload
    def vector(self, n: Literal[3], *, positive: bool = ..., nonnegative: bool = ...,
               max_abs: float | None = ..., min_len: int = ...) -> tuple[float, float, float]: ...

    @overload
    def vector(self, n: Literal[4], *, positive: bool = ..., nonnegative: bool = ...,
               max_abs: float | None = ..., min_len: int = ...) -> tuple[float, float, float, float]: ...

    @overload
    def vector(self, n: int | None = ..., *, positive: bool = ..., nonnegative: bool = ...,
               max_abs: float | None = ..., min_len: int = ...) -> tuple[float, ...]: ...

    def vector(
        self,
        n: int | None = None,
        *,
        positive: bool = False,
        nonnegative: bool = False,
        max_abs: float | None = None,
        min_len: int = 1,
    ) -> tuple[float, ...]:
        """``n`` (or any number of, at least ``min_len``) finite numbers, as floats."""
        want = f"{n} finite numbers" if n is not None else "a list of finite numbers"
        if positive:
            want = want.replace("finite", "positive finite")
        elif nonnegative:
            want = want.replace("finite", "non-negative finite")
        if not isinstance(self.value, (list, tuple)):
            raise self.fail(want, _typename(self.value))
        if n is not None and len(self.value) != n:
            raise self.fail(want, f"{len(self.value)} items")
        if len(self.value) < min_len:
            raise self.fail(want, "an empty list")
        out = []
        for x in self.value:
            if not _is_number(x) or not math.isfinite(float(x)):
                raise self.fail(want, self.value)
            x = float(x)
            if (positive and x <= 0) or (nonnegative and x < 0):
                raise self.fail(want, self.value)
            if max_abs is not None and abs(x) > max_abs:
                raise self.fail(f"{want}, each within +-{max_abs:g}", self.value)
            out.append(x)
        return tuple(out)


def _typename(v: Any) -> str:
    if v is None:
        return "nothing"
    if isinstance(v, Mapping):
        return "a mapping"
    if isinstance(v, (list, tuple)):
        return "a list"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, str):
        return "a string" if v else "an empty string"
    if _is_number(v):
        return "a number"
    return type(v).__name__
