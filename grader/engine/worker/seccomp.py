"""A seccomp filter: the system calls honest notebook code never makes fail with EPERM.

Guards the machine against what the jail's namespaces and uid do not cover: kernel
keys (the keyring is per uid, so a later worker of the same uid could read what an
earlier one stored), System V shared memory, semaphores and message queues, and POSIX
message queues (``mq_open``; they outlive the process), new namespaces (``unshare``,
``setns``, ``clone`` with a ``CLONE_NEW*`` flag), mounts, ``ptrace`` and
``process_vm_*`` (reading another process), ``bpf``, ``perf_event_open``,
``userfaultfd``, module loading, ``kexec``, ``reboot`` and swap; file locks
(``flock``, ``fcntl``'s lock and lease commands) and watches (``inotify``,
``fanotify``, ``F_NOTIFY``), through which two workers that see the
same read-only files could talk.  ``clone3`` answers ENOSYS (its flags sit in a struct the
filter cannot read), so the C library falls back to ``clone``, whose flags it can.

Honest code is untouched: ``fork``, threads, ``multiprocessing`` (POSIX
semaphores in ``/dev/shm``), files and sockets all work.  The filter is written
as classic BPF with ctypes (no library needed), for x86_64 and aarch64; elsewhere,
or where the kernel refuses it, :func:`install` returns False and the worker runs
without it (the sandbox's other fences still hold).  It is installed after the
worker's own set-up and before any student code, with ``no_new_privs`` set first
(which the kernel requires of an unprivileged process).
"""

from __future__ import annotations

import ctypes
import os
import platform
import struct

#: the calls refused, by name
BLOCKED = (
    "add_key",
    "request_key",
    "keyctl",
    "shmget",
    "semget",
    "msgget",
    # POSIX message queues: like System V's, they outlive the process, so a hidden
    # worker could leave its inputs in one for a later worker to read
    "mq_open",
    "mq_unlink",
    "mq_timedsend",
    "mq_timedreceive",
    "mq_notify",
    "mq_getsetattr",
    "ptrace",
    "process_vm_readv",
    "process_vm_writev",
    "unshare",
    "setns",
    "mount",
    "umount2",
    "pivot_root",
    "chroot",
    "open_tree",
    "move_mount",
    "fsopen",
    "fsmount",
    "mount_setattr",
    "open_by_handle_at",
    "bpf",
    "perf_event_open",
    "userfaultfd",
    "init_module",
    "finit_module",
    "delete_module",
    "kexec_load",
    "kexec_file_load",
    "reboot",
    "swapon",
    "swapoff",
    "quotactl",
    # a lock or a watch on a file both workers see (every read-only bind) is a channel
    # between two workers running at the same time: the hidden one could spell its
    # inputs in locks the public one reads and prints (fcntl's lock commands below)
    "flock",
    "inotify_init",
    "inotify_init1",
    "fanotify_init",
)

#: fcntl's commands refused (the others, F_GETFD, F_SETFL..., which ``open`` uses, pass):
#: F_GETLK, F_SETLK, F_SETLKW, F_OFD_GETLK, F_OFD_SETLK, F_OFD_SETLKW, F_SETLEASE,
#: F_GETLEASE, F_NOTIFY
FCNTL_BLOCKED = (5, 6, 7, 36, 37, 38, 1024, 1025, 1026)

#: (AUDIT_ARCH value, syscall numbers) per machine
_X86_64 = {
    "shmget": 29, "semget": 64, "msgget": 68, "ptrace": 101, "chroot": 161, "mount": 165,
    "umount2": 166, "pivot_root": 155, "init_module": 175, "delete_module": 176,
    "kexec_load": 246, "add_key": 248, "request_key": 249, "keyctl": 250, "unshare": 272,
    "perf_event_open": 298, "setns": 308, "process_vm_readv": 310, "process_vm_writev": 311,
    "finit_module": 313, "bpf": 321, "userfaultfd": 323, "clone": 56, "clone3": 435,
    "kexec_file_load": 320, "open_by_handle_at": 304, "fsopen": 430, "fsmount": 432,
    "move_mount": 429, "open_tree": 428, "mount_setattr": 442, "quotactl": 179,
    "swapon": 167, "swapoff": 168, "reboot": 169, "fcntl": 72, "flock": 73,
    "inotify_init": 253, "inotify_init1": 294, "fanotify_init": 300, "mq_open": 240,
    "mq_unlink": 241, "mq_timedsend": 242, "mq_timedreceive": 243, "mq_notify": 244,
    "mq_getsetattr": 245,
}  # fmt: skip
_AARCH64 = {
    "shmget": 194, "semget": 190, "msgget": 186, "ptrace": 117, "chroot": 51, "mount": 40,
    "umount2": 39, "pivot_root": 41, "init_module": 105, "delete_module": 106,
    "kexec_load": 104, "add_key": 217, "request_key": 218, "keyctl": 219, "unshare": 97,
    "perf_event_open": 241, "setns": 268, "process_vm_readv": 270, "process_vm_writev": 271,
    "finit_module": 273, "bpf": 280, "userfaultfd": 282, "clone": 220, "clone3": 435,
    "kexec_file_load": 294, "open_by_handle_at": 265, "fsopen": 430, "fsmount": 432,
    "move_mount": 429, "open_tree": 428, "mount_setattr": 442, "quotactl": 60,
    "swapon": 224, "swapoff": 225, "reboot": 142, "fcntl": 25, "flock": 32,
    "inotify_init1": 26, "fanotify_init": 262, "mq_open": 180, "mq_unlink": 181,
    "mq_timedsend": 182, "mq_timedreceive": 183, "mq_notify": 184, "mq_getsetattr": 185,
}  # fmt: skip
ARCHES = {"x86_64": (0xC000003E, _X86_64), "aarch64": (0xC00000B7, _AARCH64)}

#: CLONE_NEWNS | CLONE_NEWCGROUP | CLONE_NEWUTS | CLONE_NEWIPC | CLONE_NEWUSER |
#: CLONE_NEWPID | CLONE_NEWNET
CLONE_NEW_ANY = 0x7E020000
_X32_SYSCALL_BIT = 0x40000000

# classic BPF
_LD_W_ABS, _JEQ, _JGE, _JSET, _RET = 0x20, 0x15, 0x35, 0x45, 0x06
_RET_ALLOW = 0x7FFF0000
_RET_ERRNO = 0x00050000
_EPERM, _ENOSYS = 1, 38
# offsets in struct seccomp_data: nr, arch, instruction pointer, args[6]
_NR, _ARCH, _ARG0_LOW, _ARG1_LOW = 0, 4, 16, 24

_PR_SET_NO_NEW_PRIVS, _PR_SET_SECCOMP, _SECCOMP_MODE_FILTER = 38, 22, 2


def _op(code: int, k: int, jt: int = 0, jf: int = 0) -> bytes:
    return struct.pack("=HBBI", code, jt, jf, k)


def program(machine: str | None = None) -> bytes | None:
    """The filter for ``machine`` (default: this one) as raw sock_filter entries."""
    arch = ARCHES.get(machine or platform.machine())
    if arch is None:
        return None
    audit_arch, numbers = arch
    blocked = sorted({numbers[name] for name in BLOCKED if name in numbers})
    deny, nosys = _RET_ERRNO | _EPERM, _RET_ERRNO | _ENOSYS
    ops = [
        _op(_LD_W_ABS, _ARCH),
        _op(_JEQ, audit_arch, jt=1),  # another ABI: refuse everything
        _op(_RET, deny),
        _op(_LD_W_ABS, _NR),
        _op(_JGE, _X32_SYSCALL_BIT, jf=1),  # x32 calls on x86_64
        _op(_RET, deny),
        _op(_JEQ, numbers["clone3"], jf=1),
        _op(_RET, nosys),
        _op(_JEQ, numbers["clone"], jf=4),
        _op(_LD_W_ABS, _ARG0_LOW),
        _op(_JSET, CLONE_NEW_ANY, jf=1),
        _op(_RET, deny),
        _op(_RET, _RET_ALLOW),  # a plain clone
    ]
    ops.append(_op(_LD_W_ABS, _NR))  # (reached only from the clone test's jf)
    cmds = FCNTL_BLOCKED
    ops.append(_op(_JEQ, numbers["fcntl"], jf=len(cmds) + 3))  # past the fcntl block
    ops.append(_op(_LD_W_ABS, _ARG1_LOW))
    for i, cmd in enumerate(cmds):
        ops.append(_op(_JEQ, cmd, jt=len(cmds) - i))  # to the fcntl block's deny
    ops.append(_op(_RET, _RET_ALLOW))
    ops.append(_op(_RET, deny))
    for i, nr in enumerate(blocked):
        remaining = len(blocked) - i - 1
        ops.append(_op(_JEQ, nr, jt=remaining + 1))  # to the deny at the end
    ops.append(_op(_RET, _RET_ALLOW))
    ops.append(_op(_RET, deny))
    return b"".join(ops)


class _SockFprog(ctypes.Structure):
    _fields_ = [("len", ctypes.c_ushort), ("filter", ctypes.c_void_p)]


def install() -> bool:
    """Install the filter in this process (and every process it starts); True if it is."""
    prog = program()
    if prog is None or os.name != "posix":
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        buf = ctypes.create_string_buffer(prog, len(prog))
        fprog = _SockFprog(len(prog) // 8, ctypes.cast(buf, ctypes.c_void_p))
        if libc.prctl(_PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0:
            return False
        return libc.prctl(_PR_SET_SECCOMP, _SECCOMP_MODE_FILTER, ctypes.byref(fprog), 0, 0) == 0
    except (OSError, AttributeError, TypeError):
        return False
