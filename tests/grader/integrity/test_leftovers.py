"""What one worker leaves where every user can write, no later worker finds.

The hidden worker of one notebook holds inputs the student never sees; the public
worker of the next notebook prints into the feedback.  At the ``uid`` level both run
as the same uid of the machine, so each world-writable place is private to a worker
(an empty tmpfs over ``/tmp``, ``/var/tmp``, ``/dev/shm`` and ``/run/lock``, in a mount
namespace of its own) or swept after it, and POSIX message queues are refused by the
seccomp filter and, where an IPC namespace can be had, private as well; at the
``namespace`` level none of those folders is the machine's.  Each attack: one worker
leaves a secret, the next worker of the same sandbox looks for it.  The control: the
same two steps as plain processes of the sandbox uid on this machine find it, so the
test shows the fence, not a channel that never works.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from test_hidden_apart import FIND, REF_TESTBED, SIG, TESTBED, _all_text, _hidden_values

from grader.authoring import samples
from grader.commands import main as cli_main
from grader.engine.sandbox import NAMESPACE, UID, Sandbox
from grader.engine.sandbox.interpreter import blocked_for_others, worker_python
from grader.engine.sandbox.jail import private_ipc, setpriv

TAG = f"rlgrader-leftover-{os.getpid()}"
SECRET = "hidden-seed-1234567"
#: a student's ``f(role)``: ``leave`` the secret in ``where``, or ``find`` it there
SOURCE = """
import ctypes, os

def _rt():
    for name in (None, "librt.so.1"):
        lib = ctypes.CDLL(name, use_errno=True)
        if hasattr(lib, "mq_open"):
            lib.mq_open.restype = ctypes.c_int
            return lib
    raise OSError("no mq_open")

def f(role, where):
    name = "{tag}"
    secret = b"{secret}"
    try:
        if where == "mq":
            rt = _rt()
            flags = (0o100 | 0o2) if role == "leave" else (0o4000 | 0o0)  # O_CREAT|O_RDWR
            q = rt.mq_open(("/" + name).encode(), flags, 0o666, None)
            if q < 0:
                err = ctypes.get_errno()
                return "refused" if err == 1 else "nothing"
            if role == "leave":
                return "held" if rt.mq_send(q, secret, len(secret), 0) == 0 else "refused"
            buf = ctypes.create_string_buffer(1 << 16)
            n = rt.mq_receive(q, buf, len(buf), None)
            return "SEEN:" + buf.raw[:n].decode() if n > 0 else "nothing"
        path = os.path.join(where, name)
        if role == "leave":
            with open(path, "wb") as out:
                out.write(secret)
            return "held"
        with open(path, "rb") as got:
            return "SEEN:" + got.read().decode()
    except OSError as exc:
        return type(exc).__name__
"""
PLACES = ("mq", "/run/lock", "/var/tmp", "/tmp", "/dev/shm")


def _level() -> str:
    with Sandbox() as sb:
        return sb.level


LEVEL = _level()
pytestmark = pytest.mark.skipif(
    LEVEL not in (NAMESPACE, UID), reason="the fences of the namespace and uid levels"
)


def _run(sb: Sandbox, role: str, where: str) -> object:
    statements = [
        {"cell": 1, "lineno": 1, "source": SOURCE.format(tag=TAG, secret=SECRET), "names": ["f"]}
    ]
    case = {"kind": "call", "args": [role, where]}
    plans = [{"qid": "t.f", "kind": "function", "name": "f", "cases": [case]}]
    run = sb.run(statements, plans, {"t.f": 30.0}).questions["t.f"]
    frame = run.cases.get(0)
    assert frame is not None and frame.get("ok"), run
    return frame["value"]


def _tidy() -> None:
    for where in PLACES[1:]:
        with contextlib.suppress(OSError):
            os.unlink(os.path.join(where, TAG))
    with contextlib.suppress(OSError, AttributeError):
        for name in (None, "librt.so.1"):
            lib = ctypes.CDLL(name)
            if hasattr(lib, "mq_unlink"):
                lib.mq_unlink(f"/{TAG}".encode())
                break


@pytest.fixture
def tidy():
    _tidy()
    yield
    _tidy()


@pytest.mark.parametrize("where", PLACES)
def test_a_later_worker_finds_nothing_an_earlier_one_left(tidy, where):
    with Sandbox() as sb:
        left = _run(sb, "leave", where)
        found = _run(sb, "find", where)
    assert not str(found).startswith("SEEN"), (LEVEL, where, left, found)
    assert not os.path.exists(os.path.join(where, TAG))  # nor does the machine keep it


def _as_uid(uid: int, role: str, where: str) -> str:
    """``f(role, where)`` run by ``uid`` as a plain process of the machine (no jail)."""
    python = worker_python(UID)
    if blocked_for_others(python, "x"):
        python = f"/usr/bin/python{sys.version_info[0]}.{sys.version_info[1]}"
    code = SOURCE.format(tag=TAG, secret=SECRET) + f"\nprint(f({role!r}, {where!r}))\n"
    command = [*shlex.split(setpriv(uid)), python, "-S", "-c", code]
    done = subprocess.run(command, capture_output=True, text=True, timeout=30, cwd="/")
    return done.stdout.strip() or done.stderr.strip()[-200:]


@pytest.mark.parametrize("where", PLACES)
def test_control_plain_processes_of_the_same_uid_would_find_it(tidy, where):
    if os.geteuid() != 0 or not os.path.isdir(where if where != "mq" else "/"):
        pytest.skip("needs root to act as the sandbox uid")
    with Sandbox() as sb:
        uid = sb.uid
    assert _as_uid(uid, "leave", where) == "held"
    assert _as_uid(uid, "find", where) == f"SEEN:{SECRET}"


def test_without_the_filter_a_queue_still_dies_with_its_worker(tidy):
    """The second fence for message queues: with seccomp off, a queue one worker made
    is gone for the next (an IPC namespace of its own), where the level has one."""
    if LEVEL == UID and not private_ipc():
        pytest.skip("no IPC namespace at the uid level here (seccomp alone refuses queues)")
    with Sandbox(seccomp=False) as sb:
        assert _run(sb, "leave", "mq") == "held"  # the filter is really off
        assert _run(sb, "find", "mq") == "nothing"


# ------------------------------------------------------------------ across notebooks
#: notebook 01's run_testbed (the reference) also writes every seed its worker holds
#: into each place; in the hidden worker those are the hidden seeds
CARRY = f"/{TAG}-carry"
WRITER = (
    FIND
    + REF_TESTBED
    + SIG
    + "    import ctypes, os\n"
    + "    text = repr(_seeds()).encode()\n"
    + "    for folder in ('/run/lock', '/var/tmp', '/tmp', '/dev/shm'):\n"
    + "        try:\n"
    + f"            open(folder + {CARRY!r}, 'ab').write(text + b'\\n')\n"
    + "        except OSError:\n"
    + "            pass\n"
    + "    try:\n"
    + "        rt = ctypes.CDLL(None, use_errno=True)\n"
    + f"        q = rt.mq_open({CARRY.encode()!r}, 0o102, 0o666, None)\n"
    + "        if q >= 0:\n"
    + "            rt.mq_send(q, text[:8000], len(text[:8000]), 0)\n"
    + "    except (OSError, AttributeError):\n"
    + "        pass\n"
    + "    return _ref_testbed(epsilon, runs=runs, steps=steps, k=k, seed=seed)\n"
)
#: notebook 02's transition_probs raises whatever it finds: the public case's message
#: is in feedback.md
READER = (
    "def transition_probs(p):\n"
    "    import ctypes\n"
    "    found = []\n"
    "    for folder in ('/run/lock', '/var/tmp', '/tmp', '/dev/shm'):\n"
    "        try:\n"
    f"            found.append(open(folder + {CARRY!r}).read()[-3000:])\n"
    "        except OSError:\n"
    "            pass\n"
    "    try:\n"
    "        rt = ctypes.CDLL(None, use_errno=True)\n"
    f"        q = rt.mq_open({CARRY.encode()!r}, 0o4000, 0, None)\n"
    "        buf = ctypes.create_string_buffer(1 << 16)\n"
    "        n = rt.mq_receive(q, buf, len(buf), None) if q >= 0 else -1\n"
    "        if n > 0:\n"
    "            found.append(buf.raw[:n].decode())\n"
    "    except (OSError, AttributeError):\n"
    "        pass\n"
    "    if found:\n"
    "        raise ValueError('CARRIED ' + ' '.join(found))\n"
    "    return np.asarray(p, dtype=float).sum(axis=-1)\n"
)


def _tidy_carry() -> None:
    for folder in PLACES[1:]:
        with contextlib.suppress(OSError):
            os.unlink(folder + CARRY)
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).mq_unlink(CARRY.encode())


def _carried(tmp: Path, *isolation: str) -> tuple[str, set[int]]:
    """One student's 01 (the writer) and 02 (the reader), graded at the detected level
    or ``isolation``: all text of OUT, and the hidden seeds of notebook 01 in it."""
    _tidy_carry()
    subs, out = tmp / "subs", tmp / "out"
    for topic, override in (("bandits", {"run_testbed": WRITER}), ("model_based", None)):
        nb = samples.filled(topic, override or {"transition_probs": READER})
        samples.write(nb, subs / "carrier" / samples.notebook_path(topic).name)
    only = ["--only", TESTBED, "model_based.transition_probs"]
    try:
        assert cli_main(["grade", str(subs), "--out", str(out), "--quiet", *isolation, *only]) == 0
    finally:
        _tidy_carry()
    text = _all_text(out)
    hidden = _hidden_values("bandits")
    assert len(hidden) >= 3
    return text, {s for s in hidden if re.search(rf"(?<!\d){s}(?!\d)", text)}


def test_notebook_01s_hidden_worker_leaves_nothing_for_notebook_02s_public_one(tmp_path):
    text, leaked = _carried(tmp_path)
    assert leaked == set(), sorted(leaked)
    # not even the public seeds of 01's own public worker (the message, not the source,
    # which OUT may quote)
    assert not re.search(r"CARRIED \[", text)


def test_control_at_the_process_level_the_hidden_seeds_are_carried(tmp_path):
    """Without the jail (the process level, where every worker is the grader's user on
    the machine's own folders), the same student prints 01's hidden seeds in 02."""
    text, leaked = _carried(tmp_path, "--isolation", "process")
    assert re.search(r"CARRIED \[", text) and leaked, "the channel itself did not work"
