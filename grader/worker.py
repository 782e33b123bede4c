"""The code that runs INSIDE the sandbox, on the student's behalf.

Standalone on purpose: it imports only the standard library, numpy, gymnasium and
``assignments`` (never ``grader`` or ``solutions``), so the sandbox can run it from
a directory that holds nothing else.  The grader also imports it, to run the
reference through exactly the same case plans (:func:`run_plan`).

Protocol (version :data:`PROTOCOL`)
-----------------------------------
* grader -> worker: one JSON request on stdin::

      {"protocol": 1, "sys_path": [...], "limits": {...}, "seed": int,
       "statements": [{"cell": int, "lineno": int, "source": str}, ...],
       "questions": [{"qid": str, "kind": "function" | "answer", "name": str,
                      "cases": [plan, ...]}, ...]}

* worker -> grader: length-prefixed frames (4-byte big-endian length, then UTF-8
  JSON) on the file descriptor named by ``--fd``; never on stdout, which belongs
  to the student.  Frames: ``{"t": "ready", "notes": [...]}`` once the student's
  definitions ran, ``{"t": "case", "q": qid, "i": index, ...}`` per case and
  ``{"t": "qdone", "q": qid}`` per question.

The grader trusts nothing in a frame but plain values: it decodes with
``json.loads`` and judges the values itself.

Values are encoded as tagged plain data (:func:`encode`): arrays as
``{"__ndarray__": flat list, "dtype": str, "shape": [...]}``, tuples as
``{"__tuple__": [...]}``, dicts with non-string keys as ``{"__dict__": [[k, v], ...]}``,
non-finite floats as ``{"__float__": "nan" | "inf" | "-inf"}`` and anything else as
``{"__wrongtype__": type name}``.  The encoder checks exact types and converts
through the base classes (``float.__float__``, never a subclass's methods), so a
student's object cannot decide how it is reported.

Case plans (:func:`run_plan`), arguments in the same tagged form plus
``{"__env__": {"id": ..., "kwargs": {...}, "record": bool}}`` (a Gymnasium
environment, optionally recording every reset and step) and ``{"__rng__": seed}``
(a generator from ``assignments.seeding.make_rng``):

* ``call``: ``f(*args, **kwargs)``; ``times`` > 1 repeats it with fresh inputs;
  ``check_unchanged`` reports which inputs the call mutated.
* ``repeat``: builds the arguments once (one generator) and calls ``f`` ``n``
  times with them, returning the list of results.
* ``sequence``: threads the first ``thread`` arguments through ``f`` over
  ``steps`` (each adding the remaining arguments), returning every snapshot.
* ``variable``: the value of a module-level name (a numeric answer).
"""

from __future__ import annotations

import contextlib
import importlib.machinery
import io
import json
import linecache
import math
import os
import struct
import sys
import time
import traceback
import types

PROTOCOL = 1

#: Limits of what one case may send back (the grader enforces its own as well).
DEFAULT_LIMITS = {
    "max_items": 2_000_000,  # numbers, strings and containers in one encoded value
    "max_depth": 40,
    "max_trace_steps": 100_000,
    "max_output_chars": 4_000,  # of the student's printed output kept per question
}

_JSON_DUMPS = json.dumps  # bound now: student code runs later and could patch the module
_FLOAT = float.__float__
_INT = int.__int__
_STR = str.__str__
_DICT_ITEMS = dict.items
_LIST_ITER = list.__iter__
_TUPLE_ITER = tuple.__iter__
_ISFINITE = math.isfinite


class ValueTooLarge(Exception):
    """An encoded value would exceed the item or depth limit."""


# --------------------------------------------------------------------------- encoding
_SCALAR_KINDS: dict | None = None


def _scalar_kinds() -> dict:
    """Exact numpy scalar type -> "float" | "int" | "bool" (computed once)."""
    global _SCALAR_KINDS
    if _SCALAR_KINDS is None:
        import numpy as np

        groups = {
            "float": (np.float16, np.float32, np.float64, np.longdouble),
            "int": (np.int8, np.int16, np.int32, np.int64)
            + (np.uint8, np.uint16, np.uint32, np.uint64),
            "bool": (np.bool_,),
        }
        _SCALAR_KINDS = {t: kind for kind, ts in groups.items() for t in ts}
    return _SCALAR_KINDS


class _Encoder:
    def __init__(self, max_items: int, max_depth: int):
        import numpy as np

        self.np = np
        self.max_items = max_items
        self.max_depth = max_depth
        self.items = 0
        self.scalar_types = _scalar_kinds()

    def count(self, n: int = 1) -> None:
        self.items += n
        if self.items > self.max_items:
            raise ValueTooLarge(f"more than {self.max_items} items")

    def float_(self, x: float):
        if _ISFINITE(x):
            return x
        return {"__float__": "nan" if x != x else ("inf" if x > 0 else "-inf")}

    def __call__(self, x, depth: int = 0):
        if depth > self.max_depth:
            raise ValueTooLarge(f"nested deeper than {self.max_depth} levels")
        self.count()
        t = type(x)
        if x is None or t is bool:
            return x
        if t in self.scalar_types:  # exact numpy scalar types only
            kind = self.scalar_types[t]
            value = x.item()
            if kind == "float":
                return self.float_(_FLOAT(float(value)))
            return bool(value) if kind == "bool" else _INT(value)
        if issubclass(t, bool):
            return bool(_INT(x))
        if issubclass(t, int):
            return _INT(x)
        if issubclass(t, float):
            return self.float_(_FLOAT(x))
        if issubclass(t, str):
            return _STR(x)
        if issubclass(t, self.np.ndarray):
            return self.array(x, depth)
        if issubclass(t, tuple):
            return {"__tuple__": [self(v, depth + 1) for v in _TUPLE_ITER(x)]}
        if issubclass(t, list):
            return [self(v, depth + 1) for v in _LIST_ITER(x)]
        if issubclass(t, dict):
            pairs = list(_DICT_ITEMS(x))
            if all(type(k) is str and not k.startswith("__") for k, _ in pairs):
                return {k: self(v, depth + 1) for k, v in pairs}
            return {"__dict__": [[self(k, depth + 1), self(v, depth + 1)] for k, v in pairs]}
        if issubclass(t, set | frozenset):
            return {
                "__set__": [
                    self(v, depth + 1)
                    for v in (set.__iter__(x) if issubclass(t, set) else frozenset.__iter__(x))
                ]
            }
        name = (
            _STR(str(getattr(t, "__name__", "object")))[:60]
            if isinstance(getattr(t, "__name__", None), str)
            else "object"
        )
        return {"__wrongtype__": name}

    def array(self, x, depth: int):
        np = self.np
        arr = np.ndarray.view(x, np.ndarray)
        shape = [int(n) for n in arr.shape]
        self.count(int(arr.size))
        dtype = arr.dtype
        if dtype.kind in "biuf":
            if dtype.kind == "f":
                arr = np.ndarray.astype(arr, np.float64)
                flat = np.ndarray.tolist(np.ndarray.ravel(arr))
                if not bool(np.isfinite(arr).all()):
                    flat = [self.float_(v) for v in flat]
                return {"__ndarray__": flat, "dtype": "float64", "shape": shape}
            flat = np.ndarray.tolist(np.ndarray.ravel(arr))
            name = "bool" if dtype.kind == "b" else str(dtype.name)
            return {"__ndarray__": flat, "dtype": name, "shape": shape}
        if dtype.kind == "U":
            flat = [str(v) for v in np.ndarray.tolist(np.ndarray.ravel(arr))]
            return {"__ndarray__": flat, "dtype": "str", "shape": shape}
        if dtype.kind == "O":
            flat = [self(v, depth + 1) for v in np.ndarray.tolist(np.ndarray.ravel(arr))]
            return {"__ndarray__": flat, "dtype": "object", "shape": shape}
        return {"__wrongtype__": f"ndarray of dtype {dtype.name}"}


def encode(x, limits: dict | None = None):
    """``x`` as tagged plain data (see the module docstring); raises ValueTooLarge."""
    lim = {**DEFAULT_LIMITS, **(limits or {})}
    return _Encoder(lim["max_items"], lim["max_depth"])(x)


# --------------------------------------------------------------------------- decoding
def decode_arg(x, ctx: _Context):
    """Tagged plain data -> Python objects, for the arguments of a call (trusted input)."""
    import numpy as np

    if isinstance(x, list):
        return [decode_arg(v, ctx) for v in x]
    if not isinstance(x, dict):
        return x
    if "__ndarray__" in x:
        return np.array(x["__ndarray__"], dtype=x["dtype"]).reshape(x["shape"])
    if "__tuple__" in x:
        return tuple(decode_arg(v, ctx) for v in x["__tuple__"])
    if "__dict__" in x:
        return {_hashable(decode_arg(k, ctx)): decode_arg(v, ctx) for k, v in x["__dict__"]}
    if "__float__" in x:
        return float(x["__float__"])
    if "__env__" in x:
        return ctx.make_env(x["__env__"])
    if "__rng__" in x:
        return ctx.make_rng(x["__rng__"])
    return {k: decode_arg(v, ctx) for k, v in x.items()}


def _hashable(k):
    return tuple(_hashable(v) for v in k) if isinstance(k, list) else k


class _Context:
    """Builds environments and generators for a case and collects their recordings."""

    def __init__(self, limits: dict):
        self.limits = limits
        self.recorders: list = []

    def make_rng(self, seed: int):
        from assignments.seeding import make_rng

        return make_rng(int(seed))

    def make_env(self, spec: dict):
        import gymnasium as gym

        import assignments  # noqa: F401  (registers the kit's environments)

        env = gym.make(spec["id"], **spec.get("kwargs", {}))
        if spec.get("record"):
            env = _recorder_class()(env, self.limits["max_trace_steps"])
            self.recorders.append(env)
        return env

    def traces(self) -> list:
        return [rec.trace() for rec in self.recorders]


_RECORDER = None


def _recorder_class():
    """A Gymnasium wrapper logging every reset and step (defined lazily: gymnasium import)."""
    global _RECORDER
    if _RECORDER is not None:
        return _RECORDER
    import gymnasium as gym

    class Recorder(gym.Wrapper):
        def __init__(self, env, cap: int):
            super().__init__(env)
            self._cap = cap
            self._steps: list = []
            self._resets: list = []
            self._s = None
            self._overflow = False

        def reset(self, *, seed=None, options=None):
            obs, info = self.env.reset(seed=seed, options=options)
            plain_seed = None if seed is None else encode(seed)
            self._resets.append([len(self._steps), _plain(obs), plain_seed])
            self._s = obs
            return obs, info

        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            if len(self._steps) >= self._cap:
                self._overflow = True
                raise RuntimeError(
                    f"the grader stopped this run after {self._cap} environment "
                    "steps, far more than a correct run takes (do episodes end?)"
                )
            self._steps.append(
                [
                    _plain(self._s),
                    _plain(action),
                    _plain(reward),
                    _plain(obs),
                    bool(terminated),
                    bool(truncated),
                ]
            )
            self._s = obs
            return obs, reward, terminated, truncated, info

        def trace(self) -> dict:
            return {"resets": self._resets, "steps": self._steps, "overflow": self._overflow}

    _RECORDER = Recorder
    return Recorder


def _plain(x):
    """Fast path of :func:`encode` for the ints and floats an environment step carries."""
    t = type(x)
    if t is int or (t is float and _ISFINITE(x)):
        return x
    return encode(x)


# --------------------------------------------------------------------------- plans
def run_plan(fn, plan: dict, limits: dict | None = None, namespace: dict | None = None) -> dict:
    """Run one case plan against ``fn``; the outcome as plain data.

    Returns ``{"ok": True, "value": ..., "extra": {...}}`` or ``{"ok": False,
    "error": {"type", "message", "where"}, "value": partial or None}``.  Used inside the
    sandbox for the student and in the grader's own process for the reference.
    """
    lim = {**DEFAULT_LIMITS, **(limits or {})}
    kind = plan["kind"]
    times = int(plan.get("times", 1))
    values, extras = [], []
    for _ in range(times):
        ctx = _Context(lim)
        extra: dict = {}
        try:
            if kind == "variable":
                value = encode((namespace or {})[plan["name"]], lim)
            elif kind == "call":
                value = _run_call(fn, plan, ctx, lim, extra)
            elif kind == "repeat":
                args = decode_arg(plan.get("args", []), ctx)
                kwargs = decode_arg(plan.get("kwargs", {}), ctx)
                value = []
                for _ in range(int(plan["n"])):
                    value.append(encode(fn(*args, **kwargs), lim))
            elif kind == "sequence":
                return _run_sequence(fn, plan, ctx, lim)
            else:
                raise ValueError(f"unknown plan kind {kind!r}")
        except ValueTooLarge as exc:
            return {
                "ok": False,
                "error": {"type": "ValueTooLarge", "message": str(exc), "where": ""},
                "value": None,
            }
        except BaseException as exc:  # noqa: BLE001 -- student code may raise anything
            return {
                "ok": False,
                "error": describe_exception(exc),
                "value": None,
                "extra": {"traces": ctx.traces()},
            }
        if ctx.recorders:
            extra["traces"] = ctx.traces()
        values.append(value)
        extras.append(extra)
    if times == 1:
        return {"ok": True, "value": values[0], "extra": extras[0]}
    return {"ok": True, "value": values, "extra": {"runs": extras}}


def _run_call(fn, plan, ctx, lim, extra):
    args = decode_arg(plan.get("args", []), ctx)
    kwargs = decode_arg(plan.get("kwargs", {}), ctx)
    before = None
    if plan.get("check_unchanged"):
        before = [_JSON_DUMPS(encode(a, lim)) for a in args]
    result = fn(*args, **kwargs)
    value = encode(result, lim)
    if before is not None:
        after = [_JSON_DUMPS(encode(a, lim)) for a in args]
        extra["mutated"] = [i for i, (b, a) in enumerate(zip(before, after, strict=True)) if a != b]
    return value


def _run_sequence(fn, plan, ctx, lim):
    state = decode_arg(plan["state"], ctx)
    kwargs = decode_arg(plan.get("kwargs", {}), ctx)
    n = len(state)
    snapshots = []
    for t, step in enumerate(plan["steps"]):
        try:
            out = fn(*state, *decode_arg(step, ctx), **kwargs)
            snapshots.append(encode(out, lim))
        except ValueTooLarge as exc:
            return {
                "ok": False,
                "value": snapshots,
                "error": {"type": "ValueTooLarge", "message": str(exc), "where": "", "step": t},
            }
        except BaseException as exc:  # noqa: BLE001
            return {
                "ok": False,
                "value": snapshots,
                "error": {**describe_exception(exc), "step": t},
            }
        if n == 1:
            state = [out]
        elif type(out) in (tuple, list) and len(out) == n:  # a list of (Q, N) is fine too
            state = list(out)
        else:  # cannot thread further: report what came back and stop
            break
    return {"ok": True, "value": snapshots, "extra": {}}


def describe_exception(exc: BaseException) -> dict:
    """Type, message and the student's last lines in the traceback, as plain text."""
    try:
        name = type(exc).__name__
        name = name if isinstance(name, str) else "Exception"
        if isinstance(exc, SystemExit):
            message = f"the code called sys.exit({exc.code!r})"
        else:
            message = str(exc)
    except BaseException:  # noqa: BLE001 -- a hostile __str__
        name, message = "Exception", "(the exception could not be printed)"
    frames = []
    try:
        for fs in traceback.extract_tb(exc.__traceback__):
            if fs.filename.startswith("<cell"):
                frames.append(
                    f"{fs.filename[1:-1]}, line {fs.lineno}, in {fs.name}: "
                    f"{(fs.line or '').strip()}"
                )
    except BaseException:  # noqa: BLE001
        frames = []
    return {"type": name[:80], "message": message[:500], "where": "\n".join(frames[-4:])[:1500]}


# --------------------------------------------------------------------------- the process
class _Sink(io.TextIOBase):
    """Bounded stand-in for stdout/stderr: keeps the first ``cap`` characters."""

    def __init__(self, cap: int):
        self.cap = cap
        self.parts: list[str] = []
        self.size = 0

    def writable(self) -> bool:
        return True

    def write(self, s) -> int:
        s = str(s)
        if self.size < self.cap:
            self.parts.append(s[: self.cap - self.size])
        self.size += len(s)
        return len(s)

    def take(self) -> str:
        text = "".join(self.parts)
        if self.size > self.cap:
            text += f"\n... ({self.size - self.cap} more characters not shown)"
        self.parts, self.size = [], 0
        return text


class _Frames:
    def __init__(self, fd: int):
        self.fd = fd

    def send(self, obj: dict) -> None:
        data = _JSON_DUMPS(obj, allow_nan=False, separators=(",", ":")).encode()
        payload = struct.pack(">I", len(data)) + data
        view = memoryview(payload)
        while view:
            n = os.write(self.fd, view)
            view = view[n:]


def _set_limits(limits: dict) -> None:
    import resource

    for name, key in (
        ("RLIMIT_CPU", "cpu"),
        ("RLIMIT_AS", "memory"),
        ("RLIMIT_NPROC", "nproc"),
        ("RLIMIT_FSIZE", "fsize"),
        ("RLIMIT_NOFILE", "nofile"),
        ("RLIMIT_CORE", "core"),
    ):
        value = limits.get(key)
        if value is None or not hasattr(resource, name):
            continue
        with contextlib.suppress(ValueError, OSError):
            resource.setrlimit(getattr(resource, name), (int(value), int(value)))


#: Imported by notebooks only to plot: inside the worker they are inert stand-ins, so a
#: notebook pays nothing for them (plot cells are not run; a graded function that
#: plots anyway gets objects that accept every call and do nothing).
INERT_MODULES = ("matplotlib", "seaborn", "IPython", "ipywidgets", "plotly", "assignments.plotting")


class _Inert:
    """Accepts any attribute access, call, index or iteration, and does nothing."""

    def __init__(self, name: str = "inert"):
        object.__setattr__(self, "_name", name)

    def __getattr__(self, name: str):
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _Inert(f"{self._name}.{name}")

    def __setattr__(self, name, value) -> None:
        pass

    def __call__(self, *args, **kwargs):
        return _Inert(f"{self._name}()")

    def __getitem__(self, key):
        return _Inert(f"{self._name}[]")

    def __setitem__(self, key, value) -> None:
        pass

    def __iter__(self):
        return iter((_Inert(self._name), _Inert(self._name)))

    def __len__(self) -> int:
        return 0

    def __bool__(self) -> bool:
        return False

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> bool:
        return False

    def __repr__(self) -> str:
        return f"<inert {self._name}>"


class _InertModule(types.ModuleType):
    def __getattr__(self, name: str):
        if name.startswith("__") and name.endswith("__"):
            raise AttributeError(name)
        return _Inert(f"{self.__name__}.{name}")


class _InertFinder:
    """Meta-path finder giving :class:`_InertModule` for :data:`INERT_MODULES`."""

    def find_spec(self, name, path=None, target=None):
        if any(name == m or name.startswith(m + ".") for m in INERT_MODULES):
            return importlib.machinery.ModuleSpec(name, self, is_package=True)
        return None

    def create_module(self, spec):
        module = _InertModule(spec.name)
        module.__path__ = []
        return module

    def exec_module(self, module) -> None:
        pass


class _Blocker:
    """Meta-path finder refusing the grader's own packages (a second fence, not the first)."""

    BLOCKED = ("solutions", "grader")

    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in self.BLOCKED:
            raise ModuleNotFoundError(f"No module named {name!r}")
        return None


def _exec_statements(statements: list, module: types.ModuleType) -> list:
    """Run the extracted statements in notebook order, each on its own.

    Annotations are not evaluated (``from __future__ import annotations``), so a
    ``-> np.ndarray`` does not need numpy imported first.  A statement that fails with
    a NameError is tried again after the others (cells run out of order), unless a
    later statement binding the same names succeeded meanwhile (the last definition
    in the notebook wins, as when the cells are run top to bottom).
    """
    import __future__

    flags = __future__.annotations.compiler_flag
    compiled = []
    for st in statements:
        filename = f"<cell {st['cell']}>"
        source = st["source"]
        lines = [line + "\n" for line in source.splitlines()]
        offset = int(st.get("lineno", 1)) - 1
        cached = linecache.cache.get(filename)
        all_lines = list(cached[2]) if cached else []
        if len(all_lines) < offset + len(lines):
            all_lines += ["\n"] * (offset + len(lines) - len(all_lines))
        all_lines[offset : offset + len(lines)] = lines
        linecache.cache[filename] = (len("".join(all_lines)), None, all_lines, filename)
        try:
            code = compile("\n" * offset + source, filename, "exec", flags=flags, dont_inherit=True)
        except BaseException as exc:  # noqa: BLE001
            code = exc
        compiled.append((st, code))
    failed: dict[int, dict] = {}
    done: list[int] = []
    todo = list(range(len(compiled)))
    for _attempt in range(3):
        retry = []
        for i in todo:
            st, code = compiled[i]
            names = set(st.get("names") or ())
            if names and any(
                j > i and names & set(compiled[j][0].get("names") or ()) for j in done
            ):
                failed.pop(i, None)  # superseded by a later definition
                continue
            if isinstance(code, BaseException):
                failed[i] = describe_exception(code)
                continue
            try:
                exec(code, module.__dict__)  # noqa: S102 -- this is the sandbox
                done.append(i)
                failed.pop(i, None)
            except NameError as exc:
                failed[i] = describe_exception(exc)
                retry.append(i)
            except BaseException as exc:  # noqa: BLE001
                failed[i] = describe_exception(exc)
        if not retry or len(retry) == len(todo):
            break
        todo = retry
    return [
        {"cell": compiled[i][0]["cell"], "lineno": compiled[i][0].get("lineno", 1), **info}
        for i, info in sorted(failed.items())
    ]


def serve(request: dict, frames: _Frames) -> None:
    """Run the student's statements, then every case of every question, sending frames."""
    limits = {**DEFAULT_LIMITS, **request.get("limits", {})}
    import random

    import numpy as np

    import assignments  # noqa: F401

    seed = int(request.get("seed", 0))
    random.seed(seed)
    # the legacy global state, so that grading is deterministic even if a student uses it
    np.random.seed(seed % 2**32)  # noqa: NPY002
    module = types.ModuleType("__main__")
    module.__dict__["__builtins__"] = __builtins__
    sys.modules["__main__"] = module
    sink = _Sink(limits["max_output_chars"])
    sys.stdout = sys.stderr = sink
    notes = _exec_statements(request.get("statements", []), module)
    frames.send({"t": "ready", "notes": notes, "output": sink.take()})
    for q in request.get("questions", []):
        fn = None
        if q["kind"] == "function":
            fn = module.__dict__.get(q["name"])
        for i, plan in enumerate(q["cases"]):
            start = time.perf_counter()
            if q["kind"] == "function" and not callable(fn):
                out = {
                    "ok": False,
                    "value": None,
                    "error": {
                        "type": "NameError",
                        "where": "",
                        "message": f"no function named {q['name']!r} after running the notebook",
                    },
                }
            else:
                out = run_plan(fn, plan, limits, module.__dict__)
            out.update(t="case", q=q["qid"], i=i, secs=round(time.perf_counter() - start, 4))
            try:
                frames.send(out)
            except (TypeError, ValueError) as exc:  # defensive: must never happen
                frames.send(
                    {
                        "t": "case",
                        "q": q["qid"],
                        "i": i,
                        "ok": False,
                        "value": None,
                        "error": {"type": "EncodingError", "message": str(exc)[:200], "where": ""},
                    }
                )
        frames.send({"t": "qdone", "q": q["qid"], "output": sink.take()})
    frames.send({"t": "bye"})


def main(argv: list[str]) -> int:
    fd = int(argv[argv.index("--fd") + 1])
    raw = sys.stdin.buffer.read()
    request = json.loads(raw.decode("utf-8"))
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    if request.get("sys_path"):
        sys.path[:] = list(request["sys_path"])
    if request.get("block_imports", True):
        sys.meta_path.insert(0, _Blocker())
    if request.get("inert_plotting", True):
        sys.meta_path.insert(0, _InertFinder())
    if request.get("cwd"):
        os.chdir(request["cwd"])
    _set_limits(request.get("rlimits", {}))
    frames = _Frames(fd)
    if request.get("probe"):
        import numpy  # noqa: F401

        import assignments  # noqa: F401

        frames.send(
            {
                "t": "probe",
                "uid": os.getuid(),
                "pid": os.getpid(),
                "cwd": os.getcwd(),
                "path": sys.path,
            }
        )
        return 0
    serve(request, frames)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
