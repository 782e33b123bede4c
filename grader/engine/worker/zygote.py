"""``python -m rlworker.zygote --fd N``: the process every worker is forked from.

Starting a worker used to cost an interpreter and its imports of numpy, gymnasium and
``assignments`` (about 0.2 s of CPU each, twelve times per student).  The zygote pays
them once per grading process, then forks each worker.  It never runs student code
and never receives a case: a worker's request (statements, plans) reaches the forked
worker alone, on its own stdin, so every worker starts from the zygote's state, which
no student's code has touched.

The zygote runs as root outside any jail, with the same clean environment and
``sys.path`` as a worker.  Per worker the grader sends one header (JSON: the level,
the uid, the working directory, the cgroup files to join, the steps of its jail) and
four file descriptors (stdin, stdout, stderr, results) on its control socket, and the
zygote forks a child that enters the jail itself, as the command line did
(:mod:`grader.engine.sandbox.jail`):

* ``namespace``: new mount, net, pid, IPC, UTS and cgroup namespaces, then a fork
  (pid 1 of the new pid namespace is the worker, as with ``unshare --fork``) that
  builds the jail (:func:`build_root`: its root, ``pivot_root``, the old root
  unmounted, as system calls where the script ran a ``mount`` program each) and
  drops to the uid (:func:`drop_privileges`: what ``setpriv`` did);
* ``uid``: a mount namespace of its own with a private ``hidepid`` ``/proc`` where
  the header asks for one, then the same drop;
* ``process``: nothing but a session of its own.

The zygote reaps its children and sends each one's exit status back (one JSON line
per child: ``{"pid": p, "status": s}``, ``s`` as :attr:`subprocess.Popen.returncode`).
"""

from __future__ import annotations

import contextlib
import ctypes
import importlib
import json
import os
import signal
import socket
import sys

from . import session

#: the kit's modules every notebook imports (its first cell), loaded once here rather
#: than in each worker: the self-check package alone costs about 60 ms of CPU, and a
#: student's six notebooks start some sixteen workers.  They are what students get
#: (``assignments``), never the grader or the reference, and a worker's changes to them
#: die with its own process.
PRELOADED = (
    "assignments.selfcheck",
    "assignments.sanity",
    "assignments.experiments",
    "assignments.mdp",
    "assignments.episodes",
    "assignments.seeding",
    "gymnasium.wrappers",
)

#: unshare(2) flags of the namespace level (mount, net, pid, IPC, UTS, cgroup)
CLONE_NEWNS, CLONE_NEWCGROUP, CLONE_NEWUTS = 0x00020000, 0x02000000, 0x04000000
CLONE_NEWIPC, CLONE_NEWPID, CLONE_NEWNET = 0x08000000, 0x20000000, 0x40000000
NAMESPACES = CLONE_NEWNS | CLONE_NEWNET | CLONE_NEWPID | CLONE_NEWIPC | CLONE_NEWUTS
MS_NOSUID, MS_NODEV, MS_NOEXEC, MS_REC, MS_PRIVATE = 2, 4, 8, 0x4000, 0x40000
MS_BIND, MS_RDONLY, MS_REMOUNT = 0x1000, 1, 32
MS_NOATIME, MS_NODIRATIME, MS_RELATIME = 1024, 2048, 1 << 21
PR_SET_PDEATHSIG, PR_CAPBSET_DROP, PR_SET_NO_NEW_PRIVS = 1, 24, 38
PR_CAP_AMBIENT, PR_CAP_AMBIENT_CLEAR_ALL = 47, 4
#: the descriptor a forked worker's result pipe gets (``--fd``)
RESULT_FD = 3
MAX_HEADER = 1 << 16

_libc = ctypes.CDLL(None, use_errno=True)


def _check(ret: int, what: str) -> None:
    if ret != 0:
        err = ctypes.get_errno()
        raise OSError(err, f"{what}: {os.strerror(err)}")


def _mount(source: str, target: str, fstype: str | None, flags: int, data: str | None) -> None:
    enc = [None if x is None else x.encode() for x in (source, target, fstype, data)]
    _check(_libc.mount(enc[0], enc[1], enc[2], ctypes.c_ulong(flags), enc[3]), f"mount {target}")


def drop_privileges(uid: int) -> None:
    """What ``setpriv --reuid --regid --clear-groups --no-new-privs --inh-caps=-all
    --bounding-set=-all`` does: no groups, ``uid`` for every id, an empty bounding set,
    no inheritable or ambient capability (setuid away from root clears the permitted
    and effective ones), and ``no_new_privs``."""
    cap = 0
    while _libc.prctl(PR_CAPBSET_DROP, cap, 0, 0, 0) == 0:  # up to the kernel's last cap
        cap += 1
    _libc.prctl(PR_CAP_AMBIENT, PR_CAP_AMBIENT_CLEAR_ALL, 0, 0, 0)
    os.setgroups([])
    os.setresgid(uid, uid, uid)
    os.setresuid(uid, uid, uid)
    header = (ctypes.c_uint32 * 2)(0x20080522, 0)  # _LINUX_CAPABILITY_VERSION_3, this thread
    data = (ctypes.c_uint32 * 6)()  # effective, permitted, inheritable (x2): all empty
    _check(_libc.capset(header, data), "capset")
    _check(_libc.prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0), "no_new_privs")


def _mirror(pid: int) -> None:
    """Wait for ``pid`` and end the same way (as ``unshare --fork`` does)."""
    while True:
        try:
            _, status = os.waitpid(pid, 0)
            break
        except InterruptedError:
            continue
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        signal.signal(sig, signal.SIG_DFL)
        os.kill(os.getpid(), sig)
    os._exit(os.waitstatus_to_exitcode(status) & 0xFF)


def _enter(header: dict) -> None:
    """In the forked child: into the jail of ``header["level"]``, as ``header["uid"]``."""
    level, uid = header["level"], header.get("uid")
    _libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)  # it dies with the zygote
    os.setsid()
    for procs in header.get("cgroup_procs", ()):  # everything from here on is in the group
        with open(procs, "w") as f:
            f.write(str(os.getpid()))
    if level == "namespace":
        flags = NAMESPACES | (CLONE_NEWCGROUP if header.get("cgroup_procs") else 0)
        _check(_libc.unshare(flags), "unshare")
        child = os.fork()
        if child:
            for fd in (0, 1, 2, RESULT_FD):
                os.close(fd)  # the worker's ends are the worker's alone
            _mirror(child)
        _libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)  # as --kill-child
        _mount("none", "/", None, MS_REC | MS_PRIVATE, None)
        os.chdir("/")  # pivot_root moves a root and cwd that are the old root
        try:
            build_root(header["jail"])
        except OSError as exc:
            os.write(2, f"rlworker.zygote: the jail: {exc}\n".encode()[:2000])
            os._exit(125)
    elif level == "uid" and header.get("proc_option"):
        _check(_libc.unshare(CLONE_NEWNS | (CLONE_NEWIPC if header.get("ipc") else 0)), "unshare")
        _mount("none", "/", None, MS_REC | MS_PRIVATE, None)
        opts = f"{header['proc_option']}"
        _mount("proc", "/proc", "proc", MS_NOSUID | MS_NODEV | MS_NOEXEC, opts)
        _private_tmp(header)
    if level != "process":
        drop_privileges(int(uid))
        _libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)  # the uid change cleared it
    os.environ.clear()
    os.environ.update(header["env"])
    os.chdir(header.get("start_dir", "/"))


#: mount(2) flags by the names ``mount -o`` gives them
MOUNT_FLAGS = {"nosuid": MS_NOSUID, "nodev": MS_NODEV, "noexec": MS_NOEXEC}
#: statvfs(3) flags (``f_flag``) -> the mount(2) flags a read-only remount keeps
KEPT_FLAGS = (
    (os.ST_NOSUID, MS_NOSUID),
    (os.ST_NODEV, MS_NODEV),
    (os.ST_NOEXEC, MS_NOEXEC),
    (os.ST_NOATIME, MS_NOATIME),
    (os.ST_NODIRATIME, MS_NODIRATIME),
    (os.ST_RELATIME, MS_RELATIME),
)
#: pivot_root(2), which neither Python nor glibc wraps, by machine
SYS_PIVOT_ROOT = {"x86_64": 155, "aarch64": 41, "riscv64": 41, "ppc64le": 203, "s390x": 217}
MNT_DETACH = 2


def _flags(names: list[str]) -> int:
    out = 0
    for name in names:
        out |= MOUNT_FLAGS[name]
    return out


def _bind_read_only(source: str, target: str) -> None:
    """``mount --rbind -o ro``: the tree bound, then its top remounted read-only, keeping
    the flags the bind brought along (nosuid, nodev, noexec, atime)."""
    _mount(source, target, None, MS_BIND | MS_REC, None)
    kept = os.statvfs(target).f_flag
    flags = MS_REMOUNT | MS_BIND | MS_RDONLY
    for st, ms in KEPT_FLAGS:
        if kept & st:
            flags |= ms
    _mount("none", target, None, flags, None)


def build_root(steps: list) -> None:
    """The jail's root, from the steps of :func:`grader.engine.sandbox.jail.namespace_steps`
    (each one system call or two, where the shell script costs a ``mount`` program
    each); the first that fails raises :class:`OSError`, naming it."""
    for what, *a in steps:
        if what == "tmpfs":
            _mount("tmpfs", a[0], "tmpfs", _flags(a[1]), a[2])
        elif what == "proc":
            _mount("proc", a[0], "proc", _flags(a[1]), None)
        elif what == "mkdir":
            for path in a[0]:
                os.makedirs(path, exist_ok=True)
        elif what == "touch":
            for path in a[0]:
                os.close(os.open(path, os.O_WRONLY | os.O_CREAT, 0o644))
        elif what == "symlink":
            os.symlink(a[0], a[1])
        elif what == "bind_ro":
            _bind_read_only(a[0], a[1])
        elif what == "bind":
            _mount(a[0], a[1], None, MS_BIND, None)
        elif what == "chdir":
            os.chdir(a[0])
        elif what == "pivot_root":
            machine = os.uname().machine
            number = SYS_PIVOT_ROOT.get(machine)
            if number is None:
                raise OSError(0, f"pivot_root: no system call number known for {machine}")
            _check(_libc.syscall(number, a[0].encode(), a[1].encode()), "pivot_root")
        elif what == "detach":
            _check(_libc.umount2(a[0].encode(), MNT_DETACH), f"umount {a[0]}")
        elif what == "rmdir":
            os.rmdir(a[0])
        else:
            raise OSError(0, f"unknown jail step {what!r}")


def _private_tmp(header: dict) -> None:
    """At ``uid``: an empty tmpfs over each of the machine's world-writable folders
    (``header["private_tmp"]``, as ``jail.PRIVATE_TMP``), the run folder (``keep``, which
    may sit in ``/tmp``) bound back where it was."""
    places = [(f, int(n)) for f, n in header.get("private_tmp", ())]
    keep = header.get("keep") or ""
    held = None
    if keep and any(keep.startswith(f + "/") for f, _ in places):
        held = os.open(keep, os.O_RDONLY | os.O_DIRECTORY)  # holds it under the tmpfs
    inodes = int(header.get("tmpfs_inodes", 8192))
    for folder, size in places:
        if os.path.isdir(folder) and not os.path.islink(folder):
            data = f"size={size},nr_inodes={inodes},mode=1777"
            _mount("tmpfs", folder, "tmpfs", MS_NOSUID | MS_NODEV, data)
    if held is not None:
        os.makedirs(keep, exist_ok=True)
        _mount(f"/proc/self/fd/{held}", keep, None, MS_BIND, None)
        os.close(held)


def _child(header: dict, fds: list[int], control: socket.socket) -> None:
    """The forked worker: its descriptors in place, into its jail, then the session."""
    try:
        signal.set_wakeup_fd(-1)
        signal.signal(signal.SIGCHLD, signal.SIG_DFL)
        control.close()
        for target, fd in zip((0, 1, 2, RESULT_FD), fds, strict=True):
            os.dup2(fd, target)
        os.closerange(RESULT_FD + 1, 1 << 16)
        _enter(header)
        # the command line a worker started on its own had (`python -m rlworker --fd N`)
        sys.argv = [os.path.join(os.path.dirname(__file__), "__main__.py"), "--fd", str(RESULT_FD)]
        code = session.main(sys.argv)
    except BaseException as exc:  # noqa: BLE001 -- said on stderr, the grader's drain
        try:
            os.write(2, f"rlworker.zygote: {type(exc).__name__}: {exc}\n".encode()[:2000])
        finally:
            os._exit(124)
    os._exit(code)


def _send(control: socket.socket, obj: dict) -> None:
    control.send(json.dumps(obj).encode())


def _reap(control: socket.socket, children: set[int]) -> None:
    while True:
        try:
            pid, status = os.waitpid(-1, os.WNOHANG)
        except ChildProcessError:
            return
        if pid == 0:
            return
        if pid in children:
            children.discard(pid)
            _send(control, {"pid": pid, "status": os.waitstatus_to_exitcode(status)})


def _end(children: set[int]) -> None:
    """The grader is gone or closed the sandbox: every child dies with the zygote (a
    worker being started when the grader was interrupted is no one's to kill)."""
    for pid in children:
        for kill in (os.killpg, os.kill):  # its session; pid 1 of its namespaces follows
            with contextlib.suppress(OSError):
                kill(pid, signal.SIGKILL)
    while children:
        try:
            pid, _ = os.waitpid(-1, 0)
        except ChildProcessError:
            return
        except InterruptedError:
            continue
        children.discard(pid)


def serve(control: socket.socket) -> None:
    """Fork a worker per header received; report each child's exit status (one
    thread: a child's end is noticed through the signal wake-up pipe)."""
    import select

    children: set[int] = set()
    wake_r, wake_w = os.pipe()
    os.set_blocking(wake_w, False)
    signal.set_wakeup_fd(wake_w)
    signal.signal(signal.SIGCHLD, lambda *_: None)
    while True:
        ready, _, _ = select.select([control, wake_r], [], [])
        if wake_r in ready:
            os.read(wake_r, 4096)
            _reap(control, children)
        if control not in ready:
            continue
        msg, fds, _flags, _addr = socket.recv_fds(control, MAX_HEADER, 4)
        if not msg:
            _end(children)  # the grader closed its end: the sandbox is gone
            return
        try:
            header = json.loads(msg)
            pid = os.fork() if len(fds) == 4 else -1
            if pid == 0:
                _child(header, fds, control)
            if pid > 0:
                children.add(pid)
            _send(control, {"started": pid})
        finally:
            for fd in fds:
                os.close(fd)
        _reap(control, children)


def main(argv: list[str]) -> int:
    control = socket.socket(fileno=int(argv[argv.index("--fd") + 1]))
    # it dies with the grader's process, even one interrupted while starting it
    _libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != int(argv[argv.index("--parent") + 1]):
        return 1  # that process is gone already
    import numpy  # noqa: F401 -- what every worker imports, once, here

    import assignments  # noqa: F401 -- registers the environments (imports gymnasium)

    for name in PRELOADED:
        importlib.import_module(name)
    from . import plans  # noqa: F401

    _send(control, {"zygote": "ready"})
    serve(control)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
