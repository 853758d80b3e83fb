"""Small numpy helpers: a vector whose entries also have names, and flat metric dicts."""

from __future__ import annotations

from typing import Any, Dict, Iterable, Mapping, Sequence, Tuple

import numpy as np


class NamedVector(np.ndarray):
    """A 1-D float array whose entries are also attributes: ``u.theta1`` is ``u[0]`` when
    ``u.names[0] == "theta1"``. Arithmetic gives plain arrays back."""

    names: Tuple[str, ...]

    def __new__(cls, values: Iterable[float], names: Sequence[str]) -> "NamedVector":
        array = np.asarray(list(values), dtype=np.float64)
        if array.shape != (len(names),):
            raise ValueError(f"{len(names)} names for an array of shape {array.shape}")
        obj = array.view(cls)
        obj.names = tuple(names)
        return obj

    def __array_finalize__(self, obj: Any) -> None:
        self.names = getattr(obj, "names", ())

    def __array_wrap__(self, out_arr: Any, context: Any = None, return_scalar: bool = False) -> Any:
        # Results of arithmetic and ufuncs are plain arrays (names would no longer fit).
        result = np.asarray(out_arr)
        return result[()] if return_scalar else result

    def __getattr__(self, name: str) -> float:
        names = self.__dict__.get("names", ())
        if name in names and self.shape == (len(names),):
            return float(self[names.index(name)])
        raise AttributeError(f"no field {name!r} (fields: {', '.join(names)})")

    def as_dict(self) -> Dict[str, float]:
        """``{name: value}`` in order."""
        return {n: float(v) for n, v in zip(self.names, np.asarray(self))}

    def __reduce__(self) -> Any:
        return (NamedVector, (list(np.asarray(self)), self.names))


def flat_floats(tree: Any, prefix: str = "") -> Dict[str, float]:
    """Every number of a nested dict/list as ``{"a.b.0": value}`` (booleans and text left out)."""
    out: Dict[str, float] = {}
    items: Iterable[Tuple[str, Any]]
    if isinstance(tree, Mapping):
        items = ((str(k), v) for k, v in tree.items())
    elif isinstance(tree, (list, tuple)):
        items = ((str(i), v) for i, v in enumerate(tree))
    else:
        return out
    for key, value in items:
        name = f"{prefix}{key}"
        if isinstance(value, bool) or value is None or isinstance(value, str):
            continue
        if isinstance(value, (int, float)):
            out[name] = float(value)
        else:
            out.update(flat_floats(value, name + "."))
    return out
