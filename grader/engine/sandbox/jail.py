"""The jail: which isolation levels exist, and the command line that builds each.

Guards what a worker can see.  ``namespace``: a private mount namespace whose
root is an empty tmpfs holding read-only binds of only what Python needs
(:func:`bind_paths`), the grader's own folders covered by empty tmpfs mounts
where they sit inside a bound path, a private ``/proc``, no network, a private
tmpfs working directory, ``/tmp`` and ``/dev/shm``, each bounded in bytes and in
inodes (:data:`TMPFS_INODES`); the script ``pivot_root``s into that root and
unmounts the old one, so the machine's root is not merely outside the worker's
root but gone from its namespace (:func:`namespace_script`).  ``uid``: no such
root, but where the machine allows a mount namespace, a private ``/proc`` with
``hidepid`` hides the grader's and every other user's processes, and private tmpfs
cover the world-writable folders (and an IPC namespace where allowed)
(:func:`uid_command`; :func:`proc_note` says which for the gradebook).  At every
level but ``process`` the worker then drops to its unprivileged uid with no
capabilities and ``no_new_privs`` (:func:`setpriv`).  The environment is rebuilt
from nothing (:func:`worker_env`): one BLAS thread, a fixed hash seed, no user site.
"""

from __future__ import annotations

import importlib.util
import os
import shlex
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

NAMESPACE, UID, PROCESS = "namespace", "uid", "process"
LEVELS = (NAMESPACE, UID, PROCESS)


def _package_dirs(*names: str) -> list[str]:
    out = []
    for name in names:
        spec = importlib.util.find_spec(name)
        if spec and spec.submodule_search_locations:
            out += [os.path.realpath(p) for p in spec.submodule_search_locations]
    return out


def _site_dirs() -> list[str]:
    """Directories that must be on the worker's sys.path for numpy and gymnasium."""
    dirs = []
    for name in ("numpy", "gymnasium", "cloudpickle", "typing_extensions", "farama_notifications"):
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            continue
        origin = Path(spec.origin)
        top = origin.parent.parent if origin.name == "__init__.py" else origin.parent
        if str(top) not in dirs:
            dirs.append(str(top))
    return dirs


def _stdlib_paths() -> list[str]:
    paths = sysconfig.get_paths()
    out = []
    for p in (paths["stdlib"], paths["platstdlib"]):
        for cand in (p, os.path.join(p, "lib-dynload")):
            if os.path.isdir(cand) and cand not in out:
                out.append(cand)
    zipped = os.path.join(
        sys.base_prefix, "lib", f"python{sys.version_info[0]}{sys.version_info[1]}.zip"
    )
    return [zipped, *out]


def _minimal(paths: list[str]) -> list[str]:
    """Drop paths inside other paths of the list."""
    real = sorted({os.path.realpath(p) for p in paths if os.path.exists(p)})
    out: list[str] = []
    for p in real:
        if not any(p == q or p.startswith(q.rstrip("/") + "/") for q in out):
            out.append(p)
    return out


def bind_paths(lib: Path) -> list[str]:
    """What the ``namespace`` root binds read-only: the system, the interpreter, the
    site-packages of numpy and gymnasium, and the run directory's ``lib``."""
    system = [
        p
        for p in ("/usr", "/lib", "/lib64", "/lib32", "/bin", "/sbin", "/etc")
        if os.path.lexists(p)
    ]
    python = [
        sys.prefix,
        sys.base_prefix,
        sys.exec_prefix,
        sys.base_exec_prefix,
        os.path.dirname(os.path.realpath(sys.executable)),
        *_site_dirs(),
        str(lib),
    ]
    links = [p for p in system if os.path.islink(p)]
    dirs = [p for p in system if p not in links]
    return links + _minimal(dirs + python)


#: the size of the worker's private ``/dev/shm``
SHM_BYTES = 64 * 2**20
#: the size of the worker's private ``/tmp``
TMP_BYTES = 16 * 2**20
#: files, folders, links and fifos each writable tmpfs of the jail holds at most (a
#: tmpfs inode costs kernel memory that ``size=`` does not count: a million empty
#: files would hold about 1 GB of it); creating one more fails with ENOSPC
TMPFS_INODES = 8192
#: the inodes of the jail's root (its mount points, links and device nodes; not
#: writable by the worker)
ROOT_INODES = 1024
#: where the old root is attached for the moment between ``pivot_root`` and its unmount
OLD_ROOT = "/.rlgrader-old-root"


def namespace_steps(
    root: str, lib: Path, hidden: list[str], cwd: str, uid: int, tmpfs_bytes: int
) -> list[list]:
    """The jail's root as a list of steps, plain data, run as pid 1 of a fresh mount,
    net and pid namespace: build the root under ``root``, cover ``hidden``, mount the
    working directory ``cwd`` (a tmpfs of ``tmpfs_bytes`` owned by ``uid``), a private
    ``/tmp`` and ``/dev/shm`` (every writable tmpfs bounded in bytes and in inodes,
    :data:`TMPFS_INODES`), then ``pivot_root`` into it, detach the old root and
    remove its mount point, so that no path leads out of the new root.

    Each step is ``[what, *arguments]``, every path after the ``chdir`` into
    ``root`` relative to it: ``tmpfs target flags data``, ``mkdir paths``, ``touch
    paths``, ``symlink target path``, ``bind_ro source target`` (a recursive bind,
    then the read-only remount of its top, as ``mount --rbind -o ro``), ``bind source
    target``, ``proc target flags``, ``chdir path``, ``pivot_root new old``,
    ``detach path`` (``umount -l``) and ``rmdir path``.  The zygote's worker runs them
    as system calls (``worker/zygote.py``: a few ms); a worker started on its own, as
    the shell script :func:`namespace_script` renders them (one ``mount`` program
    each: about 40 ms of CPU)."""
    binds = bind_paths(lib)
    dirs = [p for p in binds if not os.path.islink(p)]
    covers = [
        h
        for h in hidden
        if any(h == b or h.startswith(b.rstrip("/") + "/") for b in dirs) and os.path.isdir(h)
    ]
    devices = ("null", "zero", "urandom", "random")
    folders = [*dirs, "/proc", "/dev/shm", cwd, OLD_ROOT]
    writable = ["nosuid", "nodev"]
    inodes, owner = f"nr_inodes={TMPFS_INODES}", f"uid={uid},gid={uid}"
    steps: list[list] = [
        ["tmpfs", root, [], f"size=16m,nr_inodes={ROOT_INODES},mode=0755"],
        ["chdir", root],
        # /tmp first: the run directory's lib, bound below, may sit inside it
        ["mkdir", ["./tmp"]],
        ["tmpfs", "./tmp", writable, f"size={TMP_BYTES},{inodes},mode=1777"],
        ["mkdir", ["." + p for p in folders]],
        ["touch", [f"./dev/{n}" for n in devices]],
    ]
    for p in binds:
        if os.path.islink(p):
            steps.append(["symlink", os.readlink(p), "." + p])
        else:
            steps.append(["bind_ro", p, "." + p])
    for h in covers:
        steps.append(["tmpfs", "." + h, [], "size=4k,nr_inodes=16,mode=000"])
    steps += [
        ["proc", "./proc", ["nosuid", "nodev", "noexec"]],
        *(["bind", f"/dev/{n}", f"./dev/{n}"] for n in devices),
        # POSIX shared memory and semaphores (multiprocessing, joblib): private, bounded
        ["tmpfs", "./dev/shm", writable, f"size={SHM_BYTES},{inodes},mode=1777"],
        ["tmpfs", "." + cwd, writable, f"size={tmpfs_bytes},{inodes},mode=0700,{owner}"],
        # the old root goes: not outside a chroot, but unmounted and its mount point removed
        ["pivot_root", ".", "." + OLD_ROOT],
        ["chdir", "/"],
        ["detach", OLD_ROOT],
        ["rmdir", OLD_ROOT],
    ]
    return steps


def _shell_line(step: list) -> str:
    """One of :func:`namespace_steps` as a shell command."""
    q = shlex.quote
    what, *a = step
    if what == "tmpfs":
        return f"mount -t tmpfs -o {','.join([a[2], *a[1]])} tmpfs {q(a[0])}"
    if what == "proc":
        return f"mount -t proc -o {','.join(a[1])} proc {q(a[0])}"
    if what in ("mkdir", "touch"):
        return ("mkdir -p " if what == "mkdir" else "touch ") + " ".join(q(p) for p in a[0])
    lines = {
        "chdir": "cd {0}",
        "symlink": "ln -s {0} {1}",
        "bind_ro": "mount --rbind -o ro {0} {1}",
        "bind": "mount --bind {0} {1}",
        "pivot_root": "pivot_root {0} {1}",
        "detach": "umount -l {0}",
        "rmdir": "rmdir {0}",
    }
    return lines[what].format(*(q(x) for x in a))


def namespace_script(
    root: str, lib: Path, hidden: list[str], cwd: str, uid: int, tmpfs_bytes: int, argv: list[str]
) -> str:
    """:func:`namespace_steps` as a shell script (``set -e``: the first step that fails
    stops it), then, with ``argv``, the drop to ``uid`` and the exec of ``argv``."""
    steps = namespace_steps(root, lib, hidden, cwd, uid, tmpfs_bytes)
    lines = ["set -e", *(_shell_line(st) for st in steps)]
    if argv:  # without: the root only (a zygote's worker drops to uid itself: zygote.py)
        lines.append(f"exec {setpriv(uid)} " + " ".join(shlex.quote(a) for a in argv))
    return "\n".join(lines)


#: the prefix that makes a command die (SIGKILL) when the process that started it dies
DIE_WITH_PARENT = ("setpriv", "--pdeathsig", "KILL", "--")


def namespace_command(script: str) -> list[str]:
    """``script`` (:func:`namespace_script`) as pid 1 of fresh mount, net, pid, IPC
    (System V objects die with the worker), UTS and cgroup namespaces; ``unshare`` dies
    with the process that started it (``--pdeathsig``) and takes the namespace along
    (``--kill-child``)."""
    return [
        *DIE_WITH_PARENT,
        "unshare",
        "--mount",
        "--net",
        "--pid",
        "--ipc",
        "--uts",
        "--cgroup",
        "--fork",
        "--kill-child",
        "sh",
        "-c",
        script,
    ]


#: the options of a ``uid``-level worker's own ``/proc``: processes of other users (the
#: grader's, other sandboxes') are invisible to it, its own stay visible.  Not
#: ``subset=pid``: honest libraries read ``/proc/meminfo`` and ``/proc/cpuinfo``.
PROC_OPTIONS = ("hidepid=invisible", "hidepid=2")  #: the first the kernel takes
#: the machine's world-writable folders, and the size of the private, empty tmpfs a
#: ``uid``-level worker gets over each where it has a mount namespace: what one worker
#: leaves there (a file in ``/run/lock``, a memo in ``/tmp``) no other worker sees, and
#: it is gone with the worker
PRIVATE_TMP = {
    "/tmp": TMP_BYTES,
    "/var/tmp": TMP_BYTES,
    "/dev/shm": SHM_BYTES,
    "/run/lock": 2**20,
    "/dev/mqueue": 2**20,  # where it is mounted: a queue is created by a plain open()
}
NOTE_PROC_HIDDEN = (
    "/proc mounted with {option} for each worker: the grader's and other users' "
    "processes are invisible to the sandbox uid; each worker has a private, empty "
    "/tmp, /var/tmp, /dev/shm and /run/lock{ipc}"
)
NOTE_IPC_PRIVATE = " and an IPC namespace of its own"
NOTE_IPC_SHARED = " (no IPC namespace here: System V and POSIX IPC are refused by seccomp only)"
NOTE_PROC_SHARED = (
    "the sandbox uid sees every process in /proc and can read their command lines "
    "(a private /proc with hidepid cannot be mounted here: {why}); /tmp, /var/tmp, "
    "/dev/shm and /run/lock are the machine's, swept of the sandbox uid's files after "
    "each worker"
)
#: (option or "", why not, IPC namespace too), once per process
_proc_option: tuple[str, str, bool] | None = None


def _probe_private(option: str, ipc: bool) -> str:
    """Why :func:`_private_proc` cannot run here ("" if it can)."""
    try:
        done = subprocess.run(
            [*_private_proc(option, ipc), "true"], capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.SubprocessError) as exc:
        return f"{type(exc).__name__}: {exc}"
    if done.returncode == 0:
        return ""
    return (done.stderr.strip().splitlines() or [f"status {done.returncode}"])[-1]


def proc_option() -> tuple[str, str]:
    """The ``hidepid`` option a ``uid``-level worker's private ``/proc`` can be mounted
    with here (a mount namespace of its own, a fresh ``proc`` and private tmpfs over
    :data:`PRIVATE_TMP`), or ``""`` and why not.  Asked once per process; an IPC
    namespace is asked for too (:func:`private_ipc`)."""
    global _proc_option
    if _proc_option is None:
        why = "unshare is missing" if not shutil.which("unshare") else ""
        found = None
        for option in PROC_OPTIONS if not why else ():
            for ipc in (True, False):
                why = _probe_private(option, ipc)
                if not why:
                    found = (option, "", ipc)
                    break
            if found:
                break
        _proc_option = found or ("", why, False)
    return _proc_option[:2]


def private_ipc() -> bool:
    """Does a ``uid``-level worker get an IPC namespace of its own here?"""
    return proc_option()[0] != "" and bool(_proc_option and _proc_option[2])


def _private_proc(option: str, ipc: bool, keep: str = "", needs: tuple[str, ...] = ()) -> list[str]:
    """The prefix that runs a command in a mount namespace of its own (and an IPC one
    if ``ipc``), with a fresh ``/proc`` mounted with ``option`` (the same pids, fewer of
    them visible) and an empty tmpfs over each of :data:`PRIVATE_TMP`; ``keep`` (the
    run folder, which may sit in ``/tmp``) is bound back where it was.  A folder that
    holds one of ``needs`` (the worker's ``sys.path``: a checkout and its venv under
    ``/tmp``) gets no tmpfs: it stays the machine's, swept after every worker."""
    q = shlex.quote
    lines = [f"mount -t proc -o {option},nosuid,nodev,noexec proc /proc"]
    kept = keep and any(keep.startswith(d + "/") for d in PRIVATE_TMP)
    if kept:  # the shell's working folder holds on to it under the tmpfs
        lines.append(f"cd {q(keep)}")
    for folder, size in PRIVATE_TMP.items():
        if any(n.startswith(folder + "/") for n in needs):
            continue
        mount = (
            f"mount -t tmpfs -o size={size},nr_inodes={TMPFS_INODES},mode=1777,nosuid,nodev "
            f"tmpfs {folder}"
        )
        lines.append(f"if [ -d {folder} ] && [ ! -L {folder} ]; then {mount}; fi")
    if kept:
        lines += [f"mkdir -p {q(keep)}", f"mount --no-canonicalize --bind . {q(keep)}", "cd /"]
    script = " && ".join(lines) + ' && exec "$@"'
    unshare = ["unshare", "--mount", *(["--ipc"] if ipc else []), "--propagation", "private"]
    return [*unshare, "/bin/sh", "-c", script, "rlgrader-proc"]


def proc_note(level: str) -> str | None:
    """What the ``uid`` level does about ``/proc``, the shared temporary folders and IPC
    here (for the gradebook), else None."""
    if level != UID:
        return None
    option, why = proc_option()
    if not option:
        return NOTE_PROC_SHARED.format(why=why)
    ipc = NOTE_IPC_PRIVATE if private_ipc() else NOTE_IPC_SHARED
    return NOTE_PROC_HIDDEN.format(option=option, ipc=ipc)


def uid_command(
    uid: int, argv: list[str], keep: str = "", needs: tuple[str, ...] = ()
) -> list[str]:
    """``argv`` at the ``uid`` level: dropped to ``uid`` (:func:`setpriv`), in a private
    ``/proc`` with ``hidepid``, private temporary folders and IPC where the machine
    allows them (:func:`proc_option`), so that the grader's command line (it names
    SUBMISSIONS), environment and folder, every other user's process and whatever
    another worker left in a world-writable folder are not even there; ``keep``: the
    run folder, kept visible; ``needs``: the paths the worker imports from."""
    option = proc_option()[0]
    command = [*shlex.split(setpriv(uid)), *argv]
    prefix = _private_proc(option, private_ipc(), keep, needs) if option else []
    return [*prefix, *command]


def setpriv(uid: int) -> str:
    """The ``setpriv`` prefix that drops to ``uid``: no groups, no capabilities,
    ``no_new_privs``; the worker is killed when its parent dies (set after the uid
    change, which clears it), so a grader killed with SIGKILL leaves no worker."""
    return (
        f"setpriv --reuid={uid} --regid={uid} --clear-groups --no-new-privs "
        "--inh-caps=-all --bounding-set=-all --pdeathsig KILL --"
    )


def worker_env(cwd: str, lib: Path) -> dict[str, str]:
    """The worker's whole environment (nothing is inherited from the grader's)."""
    return {
        "PATH": "/usr/bin:/bin",
        "HOME": cwd,
        "TMPDIR": cwd,
        "LANG": "C.UTF-8",
        "PYTHONHASHSEED": "0",
        "PYTHONDONTWRITEBYTECODE": "1",
        "PYTHONNOUSERSITE": "1",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
        "NUMEXPR_NUM_THREADS": "1",
        "VECLIB_MAXIMUM_THREADS": "1",
        "MPLBACKEND": "Agg",
        "PYTHONPATH": str(lib),  # finds the worker package for ``python -m rlworker``
    }
