"""Plain data <-> values, on the grader's side of the sandbox.

The worker (:mod:`grader.engine.worker`) sends tagged plain data; :func:`decode` turns it
back into numbers, lists, dicts, tuples and numpy arrays -- and nothing else: a
tag it does not know, a dtype outside :data:`DTYPES` or a shape that does not fit
the data becomes a :class:`WrongType`, never an object built from the student's
say-so.  :func:`encode_arg` is the inverse for the arguments the grader sends.

Decoding runs in the grader's own process on data the student's process wrote,
so it is bounded (:class:`DecodeLimits`): items, nesting depth, array dimensions,
string length and integer size.  A value beyond a bound becomes a
:class:`WrongType` naming the bound (the case then fails with that message); it
never raises and never costs more than the bound.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

#: dtypes an array may come back with
DTYPES = frozenset(
    [
        "bool",
        "float16",
        "float32",
        "float64",
        "int8",
        "int16",
        "int32",
        "int64",
        "uint8",
        "uint16",
        "uint32",
        "uint64",
        "str",
        "object",
    ]
)


@dataclass(frozen=True)
class WrongType:
    """A value of a kind the grader does not accept (a generator, a custom object...)."""

    type_name: str

    def __repr__(self) -> str:
        return f"<{self.type_name}>"


@dataclass(frozen=True)
class DecodeLimits:
    """What one decoded value may hold; a correct answer stays far below each."""

    max_items: int = 2_000_000  #: numbers, strings and containers, all levels together
    max_depth: int = 40
    max_dims: int = 32
    max_str: int = 100_000  #: characters of one string
    max_int_digits: int = 30  #: an integer with more digits is not a count or an index


LIMITS = DecodeLimits()
MSG_TOO_MANY = "value with more than {n} items"
MSG_TOO_DEEP = "value nested deeper than {n} levels"
MSG_TOO_LONG = "string of more than {n} characters"
MSG_BIG_INT = "integer of more than {n} digits"
MSG_DIMS = "array of more than {n} dimensions"


class _Exceeded(Exception):
    def __init__(self, what: str):
        super().__init__(what)
        self.what = what


def _float_tag(name: Any) -> float | WrongType:
    if name in ("nan", "inf", "-inf"):
        return float(name)
    return WrongType("float tag")


def decode(x: Any, limits: DecodeLimits = LIMITS) -> Any:
    """Tagged plain data (from ``json.loads``) -> a plain value, within ``limits``."""
    decoder = _Decoder(limits)
    try:
        return decoder(x, 0)
    except _Exceeded as exc:
        return WrongType(exc.what)


class _Decoder:
    def __init__(self, limits: DecodeLimits):
        self.limits, self.items = limits, 0
        self.int_bound = 10**limits.max_int_digits

    def count(self, n: int = 1) -> None:
        self.items += n
        if self.items > self.limits.max_items:
            raise _Exceeded(MSG_TOO_MANY.format(n=self.limits.max_items))

    def scalar(self, x: Any) -> Any:
        if isinstance(x, str) and len(x) > self.limits.max_str:
            raise _Exceeded(MSG_TOO_LONG.format(n=self.limits.max_str))
        if isinstance(x, int) and not isinstance(x, bool) and abs(x) >= self.int_bound:
            raise _Exceeded(MSG_BIG_INT.format(n=self.limits.max_int_digits))
        return x

    def list_(self, x: list, depth: int) -> list:
        """A list, with plain numbers taken as they are (the fast path: a trace is
        hundreds of thousands of them), everything else decoded one by one."""
        if x and depth >= self.limits.max_depth:  # its items would be too deep
            raise _Exceeded(MSG_TOO_DEEP.format(n=self.limits.max_depth))
        bound, out = self.int_bound, []
        inner_ok = depth + 1 < self.limits.max_depth
        for v in x:
            t = type(v)
            if t is float or t is bool or v is None or t is int and -bound < v < bound:
                out.append(v)
            elif t is list and inner_ok and self._plain(v):
                out.append(v)  # a row of plain numbers (a trace's step): taken as it is
                self.items += len(v)
            else:
                out.append(self(v, depth + 1))
                continue
            self.items += 1
        if self.items > self.limits.max_items:
            raise _Exceeded(MSG_TOO_MANY.format(n=self.limits.max_items))
        return out

    def _plain(self, row: list) -> bool:
        """Every item a float, a bool, None or an int within bounds."""
        bound = self.int_bound
        for w in row:
            t = type(w)
            if not (t is float or t is bool or w is None or t is int and -bound < w < bound):
                return False
        return True

    def __call__(self, x: Any, depth: int) -> Any:
        if depth > self.limits.max_depth:
            raise _Exceeded(MSG_TOO_DEEP.format(n=self.limits.max_depth))
        self.count()
        if x is None or isinstance(x, bool | int | float | str):
            return self.scalar(x)
        if isinstance(x, list):
            return self.list_(x, depth)
        if not isinstance(x, dict):
            return WrongType(type(x).__name__)
        if "__float__" in x:
            return _float_tag(x["__float__"])
        if "__tuple__" in x:
            items = x["__tuple__"]
            if not isinstance(items, list):
                return WrongType("tuple")
            return tuple(self(v, depth + 1) for v in items)
        if "__ndarray__" in x:
            return self.array(x, depth)
        if "__dict__" in x:
            pairs = x["__dict__"]
            if not isinstance(pairs, list):
                return WrongType("dict")
            out = {}
            for pair in pairs:
                if not (isinstance(pair, list) and len(pair) == 2):
                    return WrongType("dict")
                key = _key(self(pair[0], depth + 1))
                out[key] = self(pair[1], depth + 1)
            return out
        if "__set__" in x:
            return WrongType("set")
        if "__wrongtype__" in x:
            name = x["__wrongtype__"]
            return WrongType(name[:60] if isinstance(name, str) else "object")
        return {str(k)[: self.limits.max_str]: self(v, depth + 1) for k, v in x.items()}

    def array(self, x: dict, depth: int) -> np.ndarray | WrongType:
        shape = x.get("shape")
        if isinstance(shape, list) and len(shape) > self.limits.max_dims:
            return WrongType(MSG_DIMS.format(n=self.limits.max_dims))
        flat = x.get("__ndarray__")
        if isinstance(flat, list):
            self.count(len(flat))
            for v in flat:
                if isinstance(v, str | int) and not isinstance(v, bool):
                    self.scalar(v)
        return _decode_array(x, lambda v: self(v, depth + 1))


def _key(k: Any) -> Any:
    try:
        hash(k)
        return k
    except TypeError:
        return WrongType(f"unhashable key {type(k).__name__}")


def _decode_array(x: dict, decode_item: Callable[[Any], Any]) -> np.ndarray | WrongType:
    flat, dtype, shape = x.get("__ndarray__"), x.get("dtype"), x.get("shape")
    if not (isinstance(flat, list) and isinstance(dtype, str) and dtype in DTYPES):
        return WrongType("ndarray")
    if not isinstance(shape, list):
        return WrongType("ndarray")
    if not all(type(n) is int and 0 <= n <= MAX_SIDE for n in shape):
        return WrongType("ndarray")  # an empty array's sides are bounded too: numpy's are
    try:
        return _build_array(flat, dtype, shape, decode_item)
    except (OverflowError, ValueError, MemoryError):  # numpy refuses the shape or values
        return WrongType("ndarray")


#: the longest side an array may have: an empty array's other sides may be anything
#: numpy accepts (``(0, 10**12)``), but not ``(0, 10**400)``; what numpy itself refuses
#: (``(0, 2**62, 2**62)``, "array is too big") is caught as it refuses
MAX_SIDE = 2**62


def _build_array(flat: list, dtype: str, shape: list, decode_item) -> np.ndarray | WrongType:
    if 0 in shape:  # empty: the product of the other sides may be anything
        if flat:
            return WrongType("ndarray")
    elif any(n > len(flat) for n in shape) or math.prod(shape) != len(flat):
        return WrongType("ndarray")
    if dtype == "object":
        arr = np.empty(len(flat), dtype=object)
        arr[:] = [decode_item(v) for v in flat]
        return arr.reshape(shape)
    if dtype in ("float64", "float32", "float16"):
        values = [decode_item(v) if isinstance(v, dict) else v for v in flat]
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in values):
            return WrongType("ndarray")
        with np.errstate(over="ignore"):  # 1e300 as float16 is inf, judged as such
            return np.array(values, dtype=np.float64).astype(dtype).reshape(shape)
    if dtype == "str":
        if not all(isinstance(v, str) for v in flat):
            return WrongType("ndarray")
        return np.array(flat, dtype=str).reshape(shape)
    if not all(isinstance(v, int | bool) for v in flat):
        return WrongType("ndarray")
    try:
        return np.array(flat, dtype=dtype).reshape(shape)
    except (OverflowError, ValueError):
        return WrongType("ndarray")


def encode_arg(x: Any) -> Any:
    """A Python value the grader passes to a function -> tagged plain data."""
    if isinstance(x, EnvArg):
        return {"__env__": {"id": x.env_id, "kwargs": dict(x.kwargs), "record": x.record}}
    if isinstance(x, RngArg):
        return {"__rng__": int(x.seed)}
    if isinstance(x, bool) or x is None or isinstance(x, str):
        return x
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        x = float(x)
        if math.isfinite(x):
            return x
        return {"__float__": "nan" if x != x else ("inf" if x > 0 else "-inf")}
    if isinstance(x, np.ndarray):
        if x.dtype.kind == "f":
            return {
                "__ndarray__": [encode_arg(v) for v in x.astype(float).ravel().tolist()],
                "dtype": "float64",
                "shape": list(x.shape),
            }
        name = "bool" if x.dtype.kind == "b" else x.dtype.name
        return {"__ndarray__": x.ravel().tolist(), "dtype": name, "shape": list(x.shape)}
    if isinstance(x, tuple):
        return {"__tuple__": [encode_arg(v) for v in x]}
    if isinstance(x, list):
        return [encode_arg(v) for v in x]
    if isinstance(x, dict):
        if all(isinstance(k, str) and not k.startswith("__") for k in x):
            return {k: encode_arg(v) for k, v in x.items()}
        return {"__dict__": [[encode_arg(k), encode_arg(v)] for k, v in x.items()]}
    raise TypeError(f"cannot send a {type(x).__name__} to the worker")


@dataclass(frozen=True)
class EnvArg:
    """An environment argument, built inside the worker with ``gymnasium.make``."""

    env_id: str
    kwargs: tuple[tuple[str, Any], ...] = ()
    record: bool = False

    @classmethod
    def of(cls, env_id: str, record: bool = False, **kwargs: Any) -> EnvArg:
        return cls(env_id, tuple(sorted(kwargs.items())), record)

    def make(self):
        """The same environment in the grader's process (for models and exact values)."""
        import gymnasium as gym

        import assignments  # noqa: F401

        return gym.make(self.env_id, **dict(self.kwargs))


@dataclass(frozen=True)
class RngArg:
    """A ``np.random.Generator`` argument, made in the worker from ``seed``."""

    seed: int
