"""JSON that every parser reads: a value that is not a finite number is null, numpy values are plain."""

from __future__ import annotations

import json
import math
from typing import Any


def plain(value: Any) -> Any:
    """numpy scalars and arrays, tuples and non-finite floats as plain JSON values (NaN and inf as None)."""
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return plain(value.tolist())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps(value: Any, **kwargs: Any) -> str:
    """Strict JSON text: NaN and infinities are written as null, never as bare tokens."""
    return json.dumps(plain(value), allow_nan=False, **kwargs)
