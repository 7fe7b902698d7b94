"""The exact CPU back-projection kernel in C (``backproject.c``), built once with the system C compiler.

torch.compile on the CPU already needs a C compiler; this kernel uses the same one, through ctypes
(no build step at install time, nothing added to the dependencies). The shared library is cached
in ``$RPM_ROS_CACHE`` (default ``~/.cache/rpm_ros``) under a name that hashes the source, the
flags and the CPU, so an edited kernel or another machine rebuilds it. Cells are split between
``torch.get_num_threads()`` threads; ctypes releases the GIL while the kernel runs.

:func:`available` tells whether the kernel could be built; :func:`build_error` says why not.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import shutil
import subprocess
import tempfile
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

SOURCE = Path(__file__).with_name("backproject.c")
FLAGS = ["-O3", "-march=native", "-fno-math-errno", "-fno-trapping-math", "-fPIC", "-shared"]
TILE = 256                      # cells per tile in backproject.c: thread chunks are whole tiles

_lock = threading.Lock()
_state: dict = {}


def cache_dir() -> Path:
    return Path(os.environ.get("RPM_ROS_CACHE") or Path.home() / ".cache" / "rpm_ros")


def _cpu_tag() -> str:
    try:
        text = Path("/proc/cpuinfo").read_text()
        flags = next((line for line in text.splitlines() if line.startswith("flags")), "")
        model = next((line for line in text.splitlines() if line.startswith("model name")), "")
    except OSError:
        flags = model = ""
    return platform.machine() + model + flags


def _build() -> ctypes.CDLL:
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        raise OSError("no C compiler found (set CC, or install gcc)")
    key = hashlib.sha256(SOURCE.read_bytes() + " ".join(FLAGS).encode() + compiler.encode()
                         + _cpu_tag().encode()).hexdigest()[:16]
    lib = cache_dir() / f"backproject-{key}.so"
    if not lib.exists():
        lib.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            part = Path(tmp) / lib.name
            done = subprocess.run([compiler, *FLAGS, "-o", str(part), str(SOURCE), "-lm"], capture_output=True,
                                  text=True)
            if done.returncode != 0:
                raise OSError(f"{compiler} could not build {SOURCE}: {done.stderr.strip()[-500:]}")
            os.replace(part, lib)          # atomic: concurrent builders never load a half-written library
    dll = ctypes.CDLL(str(lib))
    f = dll.rpm_backproject
    ptr, i64, f32 = ctypes.c_void_p, ctypes.c_int64, ctypes.c_float
    f.argtypes = [ptr, i64, i64, ptr, ptr, ptr, i64, i64, f32, f32, ptr]
    f.restype = None
    return dll


def _library():
    with _lock:
        if "dll" not in _state and "error" not in _state:
            try:
                _state["dll"] = _build()
            except OSError as exc:
                _state["error"] = str(exc)
        return _state.get("dll")


def available() -> bool:
    """True when the C kernel is built (or could be built now)."""
    return _library() is not None


def build_error() -> str | None:
    """Why the C kernel is unavailable, or None."""
    _library()
    return _state.get("error")


def _pool(threads: int) -> ThreadPoolExecutor:
    with _lock:
        pool = _state.get("pool")
        if pool is None or _state.get("threads") != threads:
            pool = _state["pool"] = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="rpm_bp")
            _state["threads"] = threads
        return pool


def backproject(spectrum: np.ndarray, tx: np.ndarray, rx: np.ndarray, cells: np.ndarray, inv_bin: float,
                turns_per_m: float, threads: int = 1) -> np.ndarray:
    """Sum over chirp-channels of the back-projected spectrum at each cell (complex128, (Q,)).

    ``spectrum``: (C, K) complex64; ``tx``, ``rx``: (C, 3) and ``cells``: (Q, 3) float32 frame-local
    positions [m]; ``inv_bin`` [1/m]: range bins per metre; ``turns_per_m``: phase turns per metre of
    bistatic range (2 f / c).
    """
    dll = _library()
    if dll is None:
        raise OSError(_state["error"])
    spec = np.ascontiguousarray(spectrum, np.complex64)
    tx, rx, cells = (np.ascontiguousarray(a, np.float32) for a in (tx, rx, cells))
    n_c, n_k = spec.shape
    n_q = len(cells)
    out = np.zeros((n_q, 2), np.float64)
    tiles = -(-n_q // TILE)
    parts = max(1, min(threads, tiles))
    bounds = [min(n_q, (tiles * k // parts) * TILE) for k in range(parts + 1)]

    def run(k: int) -> None:
        dll.rpm_backproject(spec.ctypes.data, n_c, n_k, tx.ctypes.data, rx.ctypes.data, cells.ctypes.data,
                            bounds[k], bounds[k + 1], inv_bin, turns_per_m, out.ctypes.data)

    if parts == 1:
        run(0)
    else:
        list(_pool(parts).map(run, range(parts)))
    return out[:, 0] + 1j * out[:, 1]
