"""`--set KEY=VALUE` overrides: dotted paths into a protocol document, applied before validation."""

from __future__ import annotations

import copy
import re
from typing import Any

from .errors import InputError
from .yamlsource import Document

_PART = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def parse_path(key: str) -> tuple:
    """'stages[2].until.q' -> ('stages', 2, 'until', 'q')."""
    if not key:
        raise ValueError("empty key")
    path: list = []
    for part in key.split("."):
        match = _PART.match(part)
        if not match:
            raise ValueError(f"'{part}' is not a field name (letters, digits, _ and [index])")
        path.append(match.group(1))
        path.extend(int(i) for i in re.findall(r"\[(\d+)\]", match.group(2)))
    return tuple(path)


def parse_assignment(text: str) -> tuple[tuple, Any]:
    import yaml

    origin = f"--set {text}"
    if "=" not in text:
        raise InputError("expected KEY=VALUE, for example initial.cell_pressure='20 kPa'", file=origin)
    key, _, raw_value = text.partition("=")
    try:
        path = parse_path(key.strip())
    except ValueError as exc:
        raise InputError(f"bad key: {exc}", file=origin) from None
    if raw_value.strip() == "":
        raise InputError("the value is empty; write KEY=VALUE", file=origin)
    if "\x00" in text or any(0xD800 <= ord(c) <= 0xDFFF for c in text):
        # Refused before anything runs, as the same value in a file is.
        raise InputError("contains a NUL or an unpaired surrogate character, which no file can store; remove it", file=origin.replace("\x00", "\\0"))
    try:
        value = yaml.safe_load(raw_value)
    except yaml.YAMLError:
        value = raw_value
    return path, value


def apply_overrides(doc: Document, assignments: list[str]) -> Document:
    """A new Document with every assignment applied; paths it touched remember their origin."""
    data = copy.deepcopy(doc.data)
    origins = dict(doc.origins)
    for text in assignments:
        path, value = parse_assignment(text)
        origin = f"--set {text}"
        data = _assign(data, path, value, origin)
        origins[path] = origin
    return Document(data, doc.file, doc.lines, origins)


def with_values(doc: Document, values: list[tuple[tuple, Any, str]]) -> Document:
    """A new Document with each (path, value, origin) set; only the nodes on the paths are copied,
    so many variants of one document cost little (the rest is shared, and never changed)."""
    data = doc.data
    origins = dict(doc.origins)
    for path, value, origin in values:
        data = _assign(_copy_along(data, path), path, value, origin)
        origins[path] = origin
    return Document(data, doc.file, doc.lines, origins)


def _copy_along(data: Any, path: tuple) -> Any:
    """data with every container on `path` copied (shallowly), ready for _assign to change."""
    if not isinstance(data, (dict, list)):
        return data
    top = copy.copy(data)
    node = top
    for part in path[:-1]:
        if isinstance(node, dict) and part in node and isinstance(node[part], (dict, list)):
            node[part] = copy.copy(node[part])
        elif isinstance(node, list) and isinstance(part, int) and part < len(node) and isinstance(node[part], (dict, list)):
            node[part] = copy.copy(node[part])
        else:
            break
        node = node[part]
    return top


def _assign(data: Any, path: tuple, value: Any, origin: str) -> Any:
    if not isinstance(data, dict):
        raise InputError("the protocol is not a mapping; cannot apply overrides", file=origin)
    node = data
    for i, part in enumerate(path[:-1]):
        nxt = path[i + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                raise InputError(f"index [{part}] is out of range", file=origin)
            child = node[part]
        else:
            if not isinstance(node, dict):
                raise InputError(f"'{part}' cannot be set inside a value that is not a mapping", file=origin)
            child = node.get(part)
            if part == "material" and i == 0 and isinstance(child, str):
                # A named material becomes {base: name} so single fields can be overridden.
                child = {"base": child}
            if child is None:
                child = [] if isinstance(nxt, int) else {}
            node[part] = child
        node = child
    last = path[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or last >= len(node):
            raise InputError(f"index [{last}] is out of range", file=origin)
        node[last] = value
    else:
        if not isinstance(node, dict):
            raise InputError(f"'{last}' cannot be set inside a value that is not a mapping", file=origin)
        node[last] = value
    return data
