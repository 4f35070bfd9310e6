"""The server process's glibc heap, OpenBLAS and garbage-collector settings, and the window in which an identification changes them.

The server pins glibc's mmap threshold at 256 KB (:func:`pin_mmap_threshold`)
so that a closed tab's large blocks go back to the operating system. An
identification on a 2 h log allocates and frees thousands of multi-MB
temporaries; pinned, each one is a fresh mapping whose pages the kernel
faults in and zeroes: measured on the page's 2 h output-error job, 765 000
minor faults and 2.0 s of system time in the job's thread (14 000 faults and
0.05 s with heap blocks, the same numbers out). So while any job runs
(:func:`job_window`) blocks up to 32 MB come from the heap and the heap is
not trimmed; when the last job ends the pin is set again and ``malloc_trim``
hands the freed pages back (resident memory back to its level before the job,
measured). Outside a server that pinned the threshold nothing is changed.

In the same window OpenBLAS runs on the calling thread only: on this
machine's two cores its worker threads spin beside the session loops, and the
same job took 4.4–5.9 s wall with the default threads and 2.5–3.7 s with
one (load ≈ 9, interleaved runs). The setting is the library's own
``openblas_set_num_threads`` (process-wide; the value before is restored).

A closed tab's reference cycles are collected at once (the server's
``give_memory_back``). A full collection walks every object the process
tracks, ~140 000 after start (modules, viser, the icons), and holds every
tab's loop while it does: 116–159 ms per closed tab, measured. What exists
once the server has started is never garbage, so :func:`freeze_start_objects`
leaves it out of later collections (2–3 ms per closed tab, measured);
:func:`thaw_start_objects` puts it back when the server stops.
"""

from __future__ import annotations

import ctypes
import gc
import threading
from contextlib import contextmanager

#: glibc's ``mallopt`` parameters ``M_TRIM_THRESHOLD`` and ``M_MMAP_THRESHOLD``.
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3
#: What the server pins the mmap threshold to, and glibc's default trim threshold it keeps.
MMAP_THRESHOLD_BYTES, TRIM_THRESHOLD_BYTES = 256 * 1024, 128 * 1024
#: During a job: glibc's largest mmap threshold on 64-bit systems, and a heap top that is never trimmed.
JOB_MMAP_THRESHOLD_BYTES, JOB_TRIM_THRESHOLD_BYTES = 32 * 1024 * 1024, 1 << 30

_lock = threading.Lock()
_pinned = False
_jobs = 0
_blas_before: list = []


def _libc():
    try:
        return ctypes.CDLL("libc.so.6")
    except OSError:
        return None


def _mallopt(param: int, value: int) -> bool:
    libc = _libc()
    try:
        return bool(libc is not None and libc.mallopt(param, value))
    except AttributeError:
        return False


def pin_mmap_threshold() -> bool:
    """Serve every allocation over 256 KB from its own mapping, returned to the OS when freed.

    By default glibc raises this threshold to the size of each large block
    freed (up to 32 MB), so after a tab's first columns and log copies are
    freed the next ones come from the heap, which fragments and cannot be
    trimmed: ten 3-minute tabs at 50× left the server 275 MB above idle a
    minute after they closed, with no session or array alive. Pinned, the
    same left it within a few MB. False where this is not glibc.
    """
    global _pinned
    with _lock:
        _pinned = _mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
        return _pinned


def _openblas_thread_setters():
    """(get, set) of each OpenBLAS library loaded in this process (numpy's and scipy's are apart)."""
    try:
        with open("/proc/self/maps") as maps:
            paths = sorted({line.split()[-1] for line in maps if "openblas" in line.lower() and "/" in line})
    except OSError:
        return []
    found = []
    for path in paths:
        try:
            lib = ctypes.CDLL(path)  # the library already loaded: the same handle
        except OSError:
            continue
        for prefix, suffix in (("scipy_openblas", "64_"), ("scipy_openblas", ""), ("openblas", "64_"),
                               ("openblas", "")):
            get = getattr(lib, f"{prefix}_get_num_threads{suffix}", None)
            put = getattr(lib, f"{prefix}_set_num_threads{suffix}", None)
            if get is not None and put is not None:
                put.argtypes, put.restype, get.restype = [ctypes.c_int], None, ctypes.c_int
                found.append((get, put))
                break
    return found


def _enter() -> None:
    global _jobs, _blas_before
    with _lock:
        _jobs += 1
        if _jobs > 1:
            return
        if _pinned:
            _mallopt(_M_MMAP_THRESHOLD, JOB_MMAP_THRESHOLD_BYTES)
            _mallopt(_M_TRIM_THRESHOLD, JOB_TRIM_THRESHOLD_BYTES)
        _blas_before = [(put, get()) for get, put in _openblas_thread_setters()]
        for put, _ in _blas_before:
            put(1)


def _leave() -> None:
    global _jobs, _blas_before
    with _lock:
        _jobs -= 1
        if _jobs > 0:
            return
        for put, threads in _blas_before:
            put(threads)
        _blas_before = []
        if _pinned:
            _mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)
            _mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
            trim_heap()


def trim_heap() -> None:
    """Hand the heap's free pages back to the OS (glibc's ``malloc_trim``; elsewhere nothing: the
    pages are reused by the process instead)."""
    libc = _libc()
    if libc is not None and hasattr(libc, "malloc_trim"):
        libc.malloc_trim(0)


@contextmanager
def job_window():
    """Heap blocks and single-threaded OpenBLAS while an identification runs (see the module text);
    nested and concurrent windows share one: the settings come back when the last one closes."""
    _enter()
    try:
        yield
    finally:
        _leave()


def job_window_open() -> bool:
    """Whether a job's window is open now (for tests)."""
    with _lock:
        return _jobs > 0


def freeze_start_objects() -> None:
    """Collect what starting left behind, then leave every object alive now out of later
    collections (``gc.freeze``): they are the process's own, not a tab's."""
    gc.collect()
    gc.freeze()


def thaw_start_objects() -> None:
    """Let later collections see the frozen objects again (a stopped server's are garbage now)."""
    gc.unfreeze()
