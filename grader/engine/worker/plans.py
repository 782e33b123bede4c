"""Case plans run against one function: the arguments built, the call made, the outcome encoded.

Guards the grading inputs inside the worker: arguments are rebuilt from trusted
plain data for every case (:func:`decode_arg`), environments and generators are
made fresh per case (:class:`_Context`), and every exception of the student's code
becomes plain data (:func:`describe_exception`), so no case can break the next.
The grader imports :func:`run_plan` too, to run the reference through exactly the
same plans.
"""

from __future__ import annotations

import traceback

from .encoding import _ISFINITE, _JSON_DUMPS, DEFAULT_LIMITS, ValueTooLarge, encode
from .tables import tables_of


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
                value = _run_call(fn, plan, ctx, lim, extra, namespace)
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
                "extra": {"traces": ctx.traces(), **_calls_of(extra)},
            }
        if ctx.recorders:
            extra["traces"] = ctx.traces()
        values.append(value)
        extras.append(extra)
    if times == 1:
        return {"ok": True, "value": values[0], "extra": extras[0]}
    return {"ok": True, "value": values, "extra": {"runs": extras}}


def _calls_of(extra: dict) -> dict:
    return {"calls": extra["calls"]} if "calls" in extra else {}


def _run_call(fn, plan, ctx, lim, extra, namespace=None):
    args = decode_arg(plan.get("args", []), ctx)
    kwargs = decode_arg(plan.get("kwargs", {}), ctx)
    watch = _Watch(plan.get("watch"), namespace, lim)
    try:
        result = fn(*args, **kwargs)
    finally:
        calls = watch.stop(sum(len(rec._steps) for rec in ctx.recorders))
        if calls is not None:
            extra["calls"] = calls
    value = encode(result, lim)
    if plan.get("check_unchanged"):  # the grader compares them with what it sent
        extra["args_after"] = [encode(a, lim) for a in args]
    return value


#: at most this many calls of a watched function per case, and this many characters
#: of them and of the case's steps together (about 32 a step: 14,000 steps of two
#: watched calls fit); a longer run keeps the first WATCH_PREFIX calls of each
WATCH_CALLS = 50_000
WATCH_CHARS = 4_500_000
TRACE_STEP_CHARS = 32
WATCH_PREFIX = 3_300


class _Watch:
    """Records every call of the graded functions ``names`` (callees of the function a
    case runs) made while the case runs: the arguments as they were passed, and what
    came back or what was raised, as plain data (``extra.calls``).  The grader decides
    from them whether a wrong callee, judged in its own question, is why the caller's
    case fails (:mod:`grader.engine.judge.specs.callees`)."""

    def __init__(self, names, namespace, lim):
        self.log: dict = {}
        self.saved: dict = {}
        self.chars = 0
        self.full = False
        self.ns = namespace
        if not names or namespace is None:
            return
        for name in names:
            original = namespace.get(name)
            if callable(original):
                self.saved[name] = original
                self.log[name] = []
                namespace[name] = self._wrap(name, original, lim)

    def _wrap(self, name, original, lim):
        log = self.log[name]

        def watched(*args, **kwargs):
            record = tables = None
            if not self.full:
                try:
                    tables = tables_of(args)
                    marks = tables.marks() if tables is not None else None
                    record, size = _light_all(args, kwargs, lim, marks)
                except ValueTooLarge:
                    self.full = True
            try:
                result = original(*args, **kwargs)
            except BaseException as exc:
                if record is not None:
                    kind = describe_exception(exc)["type"]
                    size += tables.after(None)[1] if tables is not None else 0
                    self._add(log, [*record, None, kind], size + len(kind) + 10)
                raise
            if record is not None:
                try:
                    value, more = tables.after(result) if tables is not None else (None, 0)
                    if value is None:
                        value, plain = _light(result, lim)
                        more += plain
                    self._add(log, [*record, value, None], size + more + 8)
                except ValueTooLarge:
                    self.full = True
            return result

        watched.__name__ = getattr(original, "__name__", name)
        watched.__doc__ = getattr(original, "__doc__", None)
        watched.__wrapped__ = original
        return watched

    def _add(self, log, record, size: int) -> None:
        if len(log) >= WATCH_CALLS or self.chars + size > WATCH_CHARS:
            self.full = True
            return
        self.chars += size
        log.append(record)

    def stop(self, steps: int = 0):
        """Put the functions back; the record (None: nothing watched), maybe cut."""
        for name, original in self.saved.items():
            self.ns[name] = original
        if not self.saved:
            return None
        if self.chars + TRACE_STEP_CHARS * steps > WATCH_CHARS:
            for name, log in self.log.items():
                if len(log) > WATCH_PREFIX:
                    self.log[name] = log[:WATCH_PREFIX]
                    self.full = True
        return {"log": self.log, "complete": not self.full}


def _light(x, lim) -> tuple:
    """:func:`encode`'s result and about how many characters it takes as JSON, faster
    for what a callee is called with most (a row of floats, a number, a generator): a
    run of Q-learning calls epsilon_greedy every step, so neither is found by walking
    the value again."""
    import numpy as np

    t = type(x)
    if t is np.ndarray and x.dtype == np.float64 and x.ndim == 1 and x.size <= 64:
        values = x.tolist()
        total = sum(values)
        if total - total == 0.0:  # all finite (else nan or inf; an overflow: the slow way)
            size = 50 + len(repr(values)) + len(str(x.size))  # (a finite float's repr is its JSON)
            return {"__ndarray__": values, "dtype": "float64", "shape": [x.size]}, size
    elif (t is float and _ISFINITE(x)) or t is int:
        return x, len(repr(x))
    elif t is None.__class__:
        return x, 4
    elif t is str:
        return x, len(x) + 2
    elif t is np.random.Generator:
        return {"__wrongtype__": "Generator"}, 32
    value = encode(x, lim)
    return value, len(_JSON_DUMPS(value))


def _light_all(args: tuple, kwargs: dict, lim, marks: dict | None = None) -> tuple:
    """The record of a call's arguments, ``[args, kwargs]``, and its size (:func:`_light`;
    a table among them as its mark, :mod:`.tables`)."""
    plain, size = [], 12
    for i, a in enumerate(args):
        if marks:  # a call with tables (once per step of a run): sized as JSON is
            t = type(a)
            if i in marks:
                plain.append(marks[i])
                size += 36  # {"__table__": "<16 hex digits>"} and a separator
                continue
            if t is bool:
                plain.append(a)
                size += 7
                continue
            if t is int or (t is float and _ISFINITE(a)):
                plain.append(a)
                size += len(repr(a)) + 2
                continue
        value, more = _light(a, lim)
        plain.append(value)
        size += more + 2
    named = {}
    if kwargs:
        named = encode(kwargs, lim)
        size += len(_JSON_DUMPS(named))
    return [plain, named], size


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
