"""The strict JSON the core reads."""

import json
import math
from typing import Any, Collection

from ._errors import invalid_at


def strict_dumps(obj: Any, field: str, unbounded: Collection[str] = ()) -> str:
    """``obj`` as JSON without NaN or infinity literals, unset (``None``) dict entries left out.

    Under a key in ``unbounded`` (a limit such as ``max_time``) ``None`` and
    ``+inf`` are written as ``null``, the core's "no limit". A non-finite
    number elsewhere raises :class:`vmc.InvalidInputError` about ``field``.
    """

    def fix(v: Any) -> Any:
        if isinstance(v, dict):
            kept = {}
            for k, x in v.items():
                if k in unbounded and (x is None or (isinstance(x, float) and math.isinf(x) and x > 0)):
                    kept[k] = None
                elif x is not None:
                    kept[k] = fix(x)
            return kept
        if isinstance(v, (list, tuple)):
            return [fix(x) for x in v]
        return v

    try:
        return json.dumps(fix(obj), allow_nan=False)
    except ValueError as exc:
        raise invalid_at(field, f"every number must be finite ({exc})", expected="finite") from exc
