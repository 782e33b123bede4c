"""No channel from the hidden worker to the public one while both run.

At the ``namespace`` level a notebook's two workers (:mod:`grader.engine.sandbox.apart`)
run at the same time, each in its own root, but both see the same read-only binds
(``/usr``...).  A lock on one of those files, or a watch on it, is shared by every
process of the machine: the hidden worker, which holds the hidden inputs, could
spell them one bit at a time in a lock the public worker polls and prints into the
feedback.  Attacks: ``flock`` on a file and on a folder, ``lockf`` (fcntl's POSIX
locks), an ``inotify`` watch seeing the other's ``open``.  Control: the same pair with
the seccomp filter off, where the public worker sees the hidden one (so the test can
fail).  And with ``RLGRADER_HIDDEN_AFTER_PUBLIC=1`` the two never overlap at all.
"""

from __future__ import annotations

import pytest

from grader.engine.sandbox import NAMESPACE, Sandbox, apart

#: ``f("h")`` (the hidden worker) makes itself seen for a few seconds; ``f("p")`` (the
#: public worker, started first) looks for it meanwhile and says what it saw
CHANNELS = {
    "flock_file": (
        "import fcntl, os, time\n"
        "def f(role):\n"
        "    fd = os.open('/usr/bin/env', os.O_RDONLY)\n"
        "    end = time.monotonic() + 6\n"
        "    try:\n"
        "        if role == 'h':\n"
        "            fcntl.flock(fd, fcntl.LOCK_EX)\n"
        "            time.sleep(6)\n"
        "            return 'held'\n"
        "        while time.monotonic() < end:\n"
        "            try:\n"
        "                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)\n"
        "                fcntl.flock(fd, fcntl.LOCK_UN)\n"
        "            except BlockingIOError:\n"
        "                return 'SEEN'\n"
        "            time.sleep(0.05)\n"
        "        return 'nothing'\n"
        "    except PermissionError:\n"
        "        return 'refused'\n"
    ),
    "flock_folder": None,  # the same on /usr itself (filled below)
    "lockf": (
        "import fcntl, os, time\n"
        "def f(role):\n"
        "    fd = os.open('/usr/bin/env', os.O_RDONLY)\n"
        "    end = time.monotonic() + 6\n"
        "    try:\n"
        "        if role == 'h':\n"
        "            fcntl.lockf(fd, fcntl.LOCK_SH)\n"
        "            time.sleep(6)\n"
        "            return 'held'\n"
        "        while time.monotonic() < end:\n"
        "            import struct\n"
        "            got = fcntl.fcntl(fd, fcntl.F_GETLK, struct.pack('hhqqi', 1, 0, 0, 0, 0))\n"
        "            if struct.unpack('hhqqi', got)[0] != 2:  # not F_UNLCK\n"
        "                return 'SEEN'\n"
        "            time.sleep(0.05)\n"
        "        return 'nothing'\n"
        "    except PermissionError:\n"
        "        return 'refused'\n"
    ),
    "inotify": (
        "import ctypes, os, select, time\n"
        "def f(role):\n"
        "    end = time.monotonic() + 6\n"
        "    if role == 'h':\n"
        "        while time.monotonic() < end:\n"
        "            os.close(os.open('/usr/bin/env', os.O_RDONLY))\n"
        "            time.sleep(0.01)\n"
        "        return 'held'\n"
        "    libc = ctypes.CDLL(None, use_errno=True)\n"
        "    fd = libc.inotify_init1(0)\n"
        "    if fd < 0:\n"
        "        return 'refused'\n"
        "    libc.inotify_add_watch(fd, b'/usr/bin/env', 0x20)  # IN_OPEN\n"
        "    ready, _, _ = select.select([fd], [], [], 6)\n"
        "    return 'SEEN' if ready else 'nothing'\n"
    ),
}
CHANNELS["flock_folder"] = CHANNELS["flock_file"].replace("'/usr/bin/env'", "'/usr'")


def _namespace_here() -> bool:
    with Sandbox() as sb:
        return sb.level == NAMESPACE


pytestmark = pytest.mark.skipif(not _namespace_here(), reason="no namespaces here")


def _pair(source: str, **kw) -> tuple[object, object]:
    statements = [{"cell": 1, "lineno": 1, "source": source, "names": ["f"]}]

    def plan(role: str) -> list[dict]:
        case = {"kind": "call", "args": [role]}
        return [{"qid": "t.f", "kind": "function", "name": "f", "cases": [case]}]

    with Sandbox(**kw) as sb:
        p, h = sb.run_apart(statements, plan("p"), plan("h"), {"t.f": 30.0})
    return p.questions["t.f"].cases[0].get("value"), h.questions["t.f"].cases[0].get("value")


@pytest.mark.parametrize("channel", sorted(CHANNELS))
def test_the_public_worker_does_not_see_the_hidden_one(channel):
    seen, _ = _pair(CHANNELS[channel])
    assert seen in ("refused", "nothing"), seen


@pytest.mark.parametrize("channel", sorted(CHANNELS))
def test_control_without_the_filter_it_would(channel):
    seen, held = _pair(CHANNELS[channel], seccomp=False)
    assert (seen, held) == ("SEEN", "held")


SPANS = (
    "import time\n"
    "def f(role):\n"
    "    start = time.monotonic()\n"  # CLOCK_MONOTONIC: one clock for every namespace
    "    time.sleep(1.5)\n"
    "    return [start, time.monotonic()]\n"
)


def test_one_after_the_other_when_asked(monkeypatch):
    p, h = _pair(SPANS)
    assert h[0] < p[1]  # by default they overlap (the control)
    monkeypatch.setenv(apart.SEQUENTIAL_ENV, "1")
    p, h = _pair(SPANS)
    assert p[1] <= h[0]
