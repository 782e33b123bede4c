"""The uid level (Gradescope's root container): an unprivileged uid, no namespaces;
the interpreter and the kit readable by it, the grader's files not."""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

import nbformat
import pytest
from conftest import notebook

from grader.engine.canary import canary_failure
from grader.engine.intake import TopicNotebook
from grader.engine.notebook import grade_notebook
from grader.engine.sandbox import UID, Sandbox
from grader.engine.sandbox.interpreter import (
    ENV_WORKER_PYTHON,
    MSG_BLOCKED,
    blocked_for_others,
    worker_python,
)
from grader.engine.sandbox.jail import (
    NOTE_IPC_PRIVATE,
    NOTE_IPC_SHARED,
    NOTE_PROC_HIDDEN,
    NOTE_PROC_SHARED,
    private_ipc,
    proc_note,
    proc_option,
    setpriv,
)

pytestmark = pytest.mark.skipif(os.geteuid() != 0, reason="the uid level needs root")
SYSTEM_PYTHON = f"/usr/bin/python{sys.version_info[0]}.{sys.version_info[1]}"


@pytest.fixture
def uid_python(monkeypatch):
    """An interpreter the sandbox uid can run (the grader's own if it can)."""
    if blocked_for_others(sys.executable, "x"):
        if not os.path.exists(SYSTEM_PYTHON):
            pytest.skip(f"no interpreter every user can run ({SYSTEM_PYTHON} is missing)")
        monkeypatch.setenv(ENV_WORKER_PYTHON, SYSTEM_PYTHON)


@pytest.fixture
def private():
    """A folder only root can enter, in the world-traversable temporary folder."""
    path = Path(tempfile.mkdtemp(prefix="rlgrader-test-"))  # mode 0700
    yield path
    shutil.rmtree(path)


def test_blocked_for_others_names_the_folder(private):
    assert blocked_for_others("/usr/bin/env", "x") is None  # accepts
    (private / "python3").write_text("")
    why = blocked_for_others(str(private / "python3"), "x")
    assert why == MSG_BLOCKED.format(
        path=private / "python3",
        blocker=private,
        mode=0o700,
        need="x",
        env=ENV_WORKER_PYTHON,
        major=sys.version_info[0],
        minor=sys.version_info[1],
    )


def test_an_unreachable_interpreter_fails_the_canary_with_the_reason(private, monkeypatch):
    fake = private / "python3"
    fake.write_text("")
    fake.chmod(0o755)
    monkeypatch.setenv(ENV_WORKER_PYTHON, str(fake))
    with Sandbox(level=UID) as sb:
        why = canary_failure(sb)
    assert why is not None and why.startswith(f"the sandbox uid cannot use {fake}: {private}")


def test_the_uid_level_grades_and_hides_the_graders_files(uid_python, tmp_path):
    secret = tmp_path / "grader-only"
    secret.mkdir(mode=0o700)
    (secret / "key.txt").write_text("hidden seeds")
    with Sandbox(level=UID) as sb:
        assert canary_failure(sb) is None
        probe = sb._probe(UID)
        assert probe["uid"] == sb.uid != 0
        source = f"""
            def f():
                import os
                try:
                    return open({str(secret / "key.txt")!r}).read()
                except OSError as exc:
                    return type(exc).__name__
            """
        statements = [{"cell": 1, "lineno": 1, "source": textwrap.dedent(source)}]
        plans = [
            {
                "qid": "t.f",
                "kind": "function",
                "name": "f",
                "cases": [{"kind": "call", "args": [], "kwargs": {}}],
            }
        ]
        run = sb.run(statements, plans, {"t.f": 10.0}).questions["t.f"]
        # in /tmp, covered by the worker's private tmpfs where it has one (not where
        # the worker's own interpreter or venv lies in /tmp); else refused
        needs = (worker_python(UID), *sb.sys_path_for(UID))
        covered = proc_option()[0] and not any(p.startswith("/tmp/") for p in needs)
        assert run.cases[0]["value"] == ("FileNotFoundError" if covered else "PermissionError")
        nb = json.loads(nbformat.writes(notebook("bandits")))
        grades = grade_notebook(
            TopicNotebook("bandits", "x.ipynb", nb, None),
            ["bandits.epsilon_greedy", "bandits.update_sample_average"],
            sb,
        )
    assert {q.status for q in grades.questions.values()} == {"passed"}
    assert Path(secret / "key.txt").read_text() == "hidden seeds"


def test_a_worker_leaves_nothing_in_the_shared_temporary_folders(uid_python):
    """No private /tmp at the uid level: whatever the worker left in /tmp, /var/tmp or
    /dev/shm is swept after it, so the next worker of the same uid finds nothing."""
    tag = f"rlgrader-leftover-{os.getpid()}"
    source = f"""
        def f():
            import os
            made = []
            for root in ("/tmp", "/var/tmp", "/dev/shm"):
                if os.access(root, os.W_OK):
                    os.makedirs(f"{{root}}/{tag}/deep", exist_ok=True)
                    open(f"{{root}}/{tag}.txt", "w").write("for the next student")
                    made.append(root)
            return made
        """
    statements = [{"cell": 1, "lineno": 1, "source": textwrap.dedent(source)}]
    plans = [{"qid": "t.f", "kind": "function", "name": "f", "cases": [{"kind": "call"}]}]
    with Sandbox(level=UID) as sb:
        made = sb.run(statements, plans, {"t.f": 10.0}).questions["t.f"].cases[0]["value"]
    assert "/tmp" in made
    for root in made:
        assert not os.path.exists(f"{root}/{tag}") and not os.path.exists(f"{root}/{tag}.txt")


def test_the_sweep_removes_what_one_uid_owns_and_nothing_else(tmp_path):
    from grader.engine.sandbox.processes import remove_files_of

    mine, theirs = tmp_path / "a", tmp_path / "b"
    (mine / "x").mkdir(parents=True)
    (theirs / "y").mkdir(parents=True)
    (theirs / "y" / "left.txt").write_text("1")
    for path in (mine, mine / "x", theirs / "y" / "left.txt"):
        os.lchown(path, 61999, 61999)
    (tmp_path / "link").symlink_to("/etc/passwd")
    os.lchown(tmp_path / "link", 61999, 61999)  # the link, not /etc/passwd
    assert remove_files_of(61999, (str(tmp_path),)) == 3  # a/ (with x/), left.txt, link
    assert not mine.exists() and not (theirs / "y" / "left.txt").exists()
    assert (theirs / "y").is_dir() and os.path.exists("/etc/passwd")


def test_readable_submissions_are_refused_at_the_uid_level():
    from types import SimpleNamespace

    from grader.engine.canary import MSG_READABLE_SUBMISSIONS, refuse_readable_submissions
    from grader.errors import ReadableSubmissionsError

    subs = Path(tempfile.mkdtemp(prefix="rlgrader-subs-"))  # in /tmp, which all may enter
    os.chmod(subs, 0o755)
    with pytest.raises(ReadableSubmissionsError) as info:
        refuse_readable_submissions(SimpleNamespace(level=UID), subs)
    assert str(info.value) == MSG_READABLE_SUBMISSIONS.format(path=os.path.realpath(subs))
    refuse_readable_submissions(SimpleNamespace(level="namespace"), subs)  # never shown there
    os.chmod(subs, 0o700)
    refuse_readable_submissions(SimpleNamespace(level=UID), subs)  # private: accepted
    shutil.rmtree(subs)


def _kit(mode: int) -> Path:
    """A checkout's ``solutions`` and ``grader`` in the world-traversable /tmp."""
    kit = Path(tempfile.mkdtemp(prefix="rlgrader-kit-"))
    for name in ("solutions", "grader"):
        (kit / name).mkdir()
        (kit / name / "module.py").write_text("# the reference\n")
    os.chmod(kit, mode)
    return kit


def test_readable_grader_files_are_refused_at_the_uid_level(monkeypatch):
    """At the uid level the run stops before anyone is graded if the sandbox uid could
    read the reference or the grader, where they are imported from or where an editable
    install's finder (in the site-packages the worker reads) maps them, the cache of
    expected values or the course secret.  Controls: each made root-only is accepted."""
    from types import SimpleNamespace

    from grader.engine import canary
    from grader.engine.judge import secret
    from grader.engine.sandbox import jail
    from grader.errors import ReadableGraderFilesError

    imported, mapped = _kit(0o755), _kit(0o755)
    site = Path(tempfile.mkdtemp(prefix="rlgrader-site-"))
    finder = site / "__editable___rlcourse_kit_0_1_0_finder.py"
    finder.write_text(f"MAPPING: dict[str, str] = {{'solutions': '{mapped}/solutions'}}\n")
    cache, secret_file = imported / "cache", imported / "course-secret"
    monkeypatch.setattr(jail, "_package_dirs", lambda *n: [str(imported / x) for x in n])
    monkeypatch.setenv("RLGRADER_CACHE", str(cache))
    monkeypatch.delenv(secret.ENV_SECRET, raising=False)
    monkeypatch.setenv(secret.ENV_FILE, str(secret_file))
    sb = SimpleNamespace(level=UID, sys_path_for=lambda level: ["lib", str(site)])
    try:
        with pytest.raises(ReadableGraderFilesError) as info:
            canary.refuse_readable_grader_files(sb)
        assert str(imported) in str(info.value) and "chmod -R go-rwx" in str(info.value)
        os.chmod(imported, 0o700)  # root-only: the imported tree, its cache and secret
        found = canary.readable_grader_files(sb)
        assert [what for _, what, _ in found] == ["mapped by an editable install"], found
        os.chmod(mapped, 0o700)
        canary.refuse_readable_grader_files(sb)  # nothing readable: accepted
        os.chmod(imported, 0o755)
        os.chmod(imported / "solutions", 0o700)
        os.chmod(imported / "grader", 0o700)
        cache.mkdir(mode=0o755)
        (cache / "expected.json").write_text("[]")
        secret_file.write_text("00\n")
        whats = [what for _, what, _ in canary.readable_grader_files(sb)]
        assert whats == ["the cache of expected values", "the course secret"], whats
        canary.refuse_readable_grader_files(SimpleNamespace(level="namespace"))  # never shown
    finally:
        for folder in (imported, mapped, site):
            os.chmod(folder, 0o755)
            shutil.rmtree(folder)


PROC_PROBE = """
def f():
    import os
    seen = {{}}
    for label, pid in (("grader", {grader}), ("pid 1", 1), ("other uid", {other})):
        for what in ("cmdline", "environ", "cwd", "status"):
            path = f"/proc/{{pid}}/{{what}}"
            try:
                got = os.readlink(path) if what == "cwd" else open(path, "rb").read(200)
                seen[f"{{label}} {{what}}"] = "read"
            except OSError as exc:
                seen[f"{{label}} {{what}}"] = type(exc).__name__
    listed = {{int(p) for p in os.listdir("/proc") if p.isdigit()}}
    seen["listed"] = sorted(listed & {{{grader}, 1, {other}}})
    seen["self"] = os.path.exists(f"/proc/{{os.getpid()}}/status")
    return seen
"""


def _as_uid(uid: int, code: str) -> str:
    """``code`` run by ``uid`` as a plain process of the machine (no private /proc)."""
    command = [*shlex.split(setpriv(uid)), sys.executable, "-c", code]
    python = os.environ.get(ENV_WORKER_PYTHON)
    if python:
        command[command.index(sys.executable)] = python
    return subprocess.run(command, capture_output=True, text=True, timeout=30).stdout.strip()


def test_a_worker_cannot_see_the_graders_processes(uid_python):
    """At the uid level a worker of the sandbox uid reads neither the grader's
    ``/proc`` entries (its command line names SUBMISSIONS), nor pid 1's, nor those of
    a process of another uid: they are not even listed (a private ``/proc`` with
    ``hidepid``).  Control: the same uid as a plain process of the machine reads the
    grader's command line.  Where no private ``/proc`` can be mounted, the gradebook's
    note says so instead (checked here too)."""
    option, why = proc_option()
    ipc = NOTE_IPC_PRIVATE if private_ipc() else NOTE_IPC_SHARED
    assert proc_note(UID) == (
        NOTE_PROC_HIDDEN.format(option=option, ipc=ipc)
        if option
        else NOTE_PROC_SHARED.format(why=why)
    )
    assert proc_note("namespace") is None
    if not option:
        pytest.skip(f"no private /proc can be mounted here: {why}")
    other = subprocess.Popen([*shlex.split(setpriv(59999)), "sleep", "60"])
    try:
        with Sandbox(level=UID) as sb:
            if why := canary_failure(sb):
                pytest.skip(f"the uid level cannot start here: {why}")
            # (b'python': a pytest-xdist process's command line does not name pytest)
            leak = f"print(open('/proc/{os.getpid()}/cmdline', 'rb').read().count(b'python'))"
            assert int(_as_uid(sb.uid, leak) or 0) >= 1  # control: readable without the fence
            source = PROC_PROBE.format(grader=os.getpid(), other=other.pid)
            statements = [{"cell": 1, "lineno": 1, "source": textwrap.dedent(source)}]
            plans = [{"qid": "t.f", "kind": "function", "name": "f", "cases": [{"kind": "call"}]}]
            run = sb.run(statements, plans, {"t.f": 20.0}).questions["t.f"]
    finally:
        other.kill()
        other.wait()
    seen = run.cases[0]["value"]
    assert seen.pop("listed") == [] and seen.pop("self") is True, seen
    assert set(seen.values()) == {"FileNotFoundError"}, seen
