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


def _convert(node, path: tuple, lines: dict[tuple, int], file: str | None):
    import yaml

    lines[path] = node.start_mark.line + 1
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Any] = {}
        for key_node, value_node in node.value:
            key = _plain_scalar(key_node)
            if not isinstance(key, str):
                key = str(key)
            if key in out:
                raise InputError(
                    f"key '{key}' appears twice; keep one",
                    file=file,
                    line=key_node.start_mark.line + 1,
                    path=path + (key,),
                )
            out[key] = _convert(value_node, path + (key,), lines, file)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, path + (i,), lines, file) for i, item in enumerate(node.value)]
    return _plain_scalar(node)


def _plain_scalar(node):
    import yaml

    if not isinstance(node, yaml.ScalarNode):
        raise InputError("a mapping key must be a plain name", line=node.start_mark.line + 1)
    constructor = yaml.SafeLoader(" ")
    return constructor.construct_object(node, deep=True)


def parse_text(text: str, file: str | None = None) -> Document:
    import yaml

    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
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
    data = _convert(node, (), lines, file)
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
    raw = path.read_bytes()
    if b"\x00" in raw:
        raise InputError("is a binary file, not a YAML text file", file=shown)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("is not UTF-8 text; save it as UTF-8", file=shown) from None
    return parse_text(text, shown)
