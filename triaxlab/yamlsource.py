"""YAML documents loaded together with the line of every value, for error messages."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from .errors import InputError


@dataclass
class Document:
    """Plain Python data plus a map from document path to 1-based line number."""

    data: Any
    file: str | None = None
    lines: dict[tuple, int] = field(default_factory=dict)
    #: paths set from the command line (--set), with the option that set them
    origins: dict[tuple, str] = field(default_factory=dict)

    def origin_of(self, path: tuple) -> str | None:
        for n in range(len(path), -1, -1):
            if path[:n] in self.origins:
                return self.origins[path[:n]]
        return None

    def line_of(self, path: tuple) -> int | None:
        # Fall back to the nearest enclosing node that has a line.
        while True:
            if path in self.lines:
                return self.lines[path]
            if not path:
                return None
            path = path[:-1]

    def error(self, message: str, path: tuple) -> InputError:
        origin = self.origin_of(path)
        if origin is not None:
            return InputError(message, file=origin, path=path)
        return InputError(message, file=self.file, line=self.line_of(path), path=path)


#: bounds on what one YAML document may hold: a few kB of protocol must not become gigabytes
MAX_BYTES = 10 * 2**20
MAX_VALUES = 200_000
MAX_DEPTH = 64
_STANDARD_TAG = "tag:yaml.org,2002:"


class _Budget:
    def __init__(self, file: str | None):
        self.file = file
        self.values = 0

    def count(self, node) -> None:
        self.values += 1
        if self.values > MAX_VALUES:
            raise InputError(
                f"the document expands to more than {MAX_VALUES:,} values (YAML aliases repeating lists?); write it out plainly",
                file=self.file,
                line=node.start_mark.line + 1,
            )


@lru_cache(maxsize=1)
def _loader():
    """SafeLoader with YAML 1.2 numbers: 0x10, 0b11, 0o17 and 1:30 stay text instead of becoming integers."""
    import re

    import yaml

    class Loader(yaml.SafeLoader):
        pass

    Loader.yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers if tag not in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float")]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
    }
    Loader.add_implicit_resolver("tag:yaml.org,2002:int", re.compile(r"^[-+]?[0-9]+$"), list("-+0123456789"))
    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^(?:[-+]?(?:[0-9][0-9_]*)?\.?[0-9]+(?:[eE][-+]?[0-9]+)?|[-+]?[0-9]+\.(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"),
        list("-+0123456789."),
    )
    return Loader


@lru_cache(maxsize=1)
def _constructor():
    return _loader()(" ")


def _convert(node, path: tuple, lines: dict[tuple, int], file: str | None, budget: _Budget | None = None):
    import yaml

    budget = budget or _Budget(file)
    budget.count(node)
    if len(path) > MAX_DEPTH:
        raise InputError(f"nested more than {MAX_DEPTH} levels deep; a protocol needs a few", file=file, line=node.start_mark.line + 1)
    if not node.tag.startswith(_STANDARD_TAG):
        raise InputError(
            f"YAML tags such as '{node.tag}' are not read; write the plain value (e.g. '50 kPa')", file=file, line=node.start_mark.line + 1, path=path
        )
    lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for key_node, value_node in node.value:
            if key_node.tag == _STANDARD_TAG + "merge":
                raise InputError("merge keys (<<) are not read; write the keys out", file=file, line=key_node.start_mark.line + 1, path=path)
            key = _plain_scalar(key_node, file)
            if not isinstance(key, str):
                key = str(key)
            if key in out:
                raise InputError(
                    f"key '{key}' appears twice; keep one",
                    file=file,
                    line=key_node.start_mark.line + 1,
                    path=path + (key,),
                )
            out[key] = _convert(value_node, path + (key,), lines, file, budget)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, path + (i,), lines, file, budget) for i, item in enumerate(node.value)]
    return _plain_scalar(node, file, path)


def _plain_scalar(node, file: str | None = None, path: tuple = ()):
    import yaml

    line = node.start_mark.line + 1
    if not isinstance(node, yaml.ScalarNode):
        raise InputError("a mapping key must be a plain name", file=file, line=line)
    if not node.tag.startswith(_STANDARD_TAG):
        raise InputError(f"YAML tags such as '{node.tag}' are not read; write the plain value", file=file, line=line, path=path)
    try:
        value = _constructor().construct_object(node, deep=True)
    except (ValueError, TypeError, yaml.YAMLError) as exc:
        raise InputError(f"cannot read {node.value!r} as {node.tag[len(_STANDARD_TAG):]}: {str(exc).splitlines()[0]}", file=file, line=line, path=path) from None
    if isinstance(value, str) and ("\x00" in value or any(0xD800 <= ord(c) <= 0xDFFF for c in value)):
        raise InputError("contains a NUL or an unpaired surrogate character, which no file can store; remove it", file=file, line=line, path=path)
    return value


def parse_text(text: str, file: str | None = None) -> Document:
    import yaml

    if len(text) > MAX_BYTES:
        raise InputError(f"is larger than {MAX_BYTES // 2**20} MiB; a protocol is a few kB", file=file)
    try:
        node = yaml.compose(text, Loader=_loader())
    except RecursionError:
        raise InputError("nested too deeply to read; a protocol needs a few levels, not hundreds", file=file) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(
            f"YAML syntax error: {problem}; check indentation, colons and quotes",
            file=file,
            line=mark.line + 1 if mark else None,
        ) from None
    if node is None:
        raise InputError("the file is empty; a protocol starts with 'triaxlab: 1'", file=file)
    lines: dict[tuple, int] = {}
    try:
        data = _convert(node, (), lines, file)
    except RecursionError:
        raise InputError("nested too deeply to read; a protocol needs a few levels, not hundreds", file=file) from None
    return Document(data, file, lines)


def load_file(path: str | Path) -> Document:
    """Parse a YAML file. Callers treat the Document as read-only (overrides work on a copy)."""
    path = Path(path)
    shown = str(path)
    try:
        stat = path.stat()
    except OSError:
        stat = None
    if stat is not None and path.is_file():
        # A sweep loads the same protocol and material files for every case.
        return _load_cached(shown, stat.st_mtime_ns, stat.st_size)
    return _load(path, shown)


@lru_cache(maxsize=64)
def _load_cached(shown: str, mtime_ns: int, size: int) -> Document:
    return _load(Path(shown), shown)


def _load(path: Path, shown: str) -> Document:
    if not path.exists():
        raise InputError("file not found; check the path", file=shown)
    if path.is_dir():
        raise InputError("is a directory, not a YAML file", file=shown)
    if not path.is_file():
        # A FIFO would block for ever, /dev/zero would never end.
        raise InputError("is not a regular file (a device, a pipe or a socket); give a YAML file", file=shown)
    if path.stat().st_size > MAX_BYTES:
        raise InputError(f"is larger than {MAX_BYTES // 2**20} MiB; a protocol is a few kB", file=shown)
    try:
        raw = path.read_bytes()
    except PermissionError:
        raise InputError("cannot be read (permission denied)", file=shown) from None
    if b"\x00" in raw:
        raise InputError("is a binary file, not a YAML text file", file=shown)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("is not UTF-8 text; save it as UTF-8", file=shown) from None
    return parse_text(text, shown)
