"""
Building the C kernels (the ``.c`` files beside this module) once, with the system C compiler.

torch.compile on the CPU already needs a C compiler; these kernels use the same one, through
ctypes (no build step at install time, nothing added to the dependencies). The shared library is
cached in ``$RPM_ROS_CACHE`` (default ``~/.cache/rpm_ros``) under a name that hashes the source,
the flags, the compiler and its version and the CPU (x86 model and flags, ARM part and features),
so an edited kernel, another compiler or another machine rebuilds it. It is built for the CPU it
runs on (``-march=native``, else ``-mcpu=native``, else the compiler's default target: AVX-512,
else AVX2 with FMA, else scalar code); ``$RPM_ROS_KERNEL_FLAGS`` replaces those targets, for
example ``-march=x86-64-v3`` for AVX2 on a CPU that has AVX-512.

:func:`available` tells whether the kernels could be built; :func:`build_error` says why not;
:func:`loaded` returns the library.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
from pathlib import Path
import platform
import shutil
import subprocess
import tempfile
import threading


HERE = Path(__file__).parent
SOURCES = tuple(sorted(HERE.glob('*.c')))  # compiled together into one library
HEADERS = tuple(sorted(HERE.glob('*.h')))
FLAGS = ['-O3', '-fno-math-errno', '-fno-trapping-math', '-fPIC', '-shared']
TARGETS = (
    '-march=native',
    '-mcpu=native',
    '',
)  # tried in turn unless $RPM_ROS_KERNEL_FLAGS names one
_lock = threading.Lock()
_state: dict = {}


def cache_dir() -> Path:
    """Return the folder the built kernels are kept in ($RPM_ROS_CACHE, else ~/.cache/rpm_ros)."""
    return Path(os.environ.get('RPM_ROS_CACHE') or Path.home() / '.cache' / 'rpm_ros')


CPU_FIELDS = (
    'model name',
    'flags',
    'CPU implementer',
    'CPU architecture',
    'CPU variant',
    'CPU part',
    'CPU revision',
    'Features',
)  # x86 and ARM: what tells one CPU's instruction set from another's


def cpu_tag(cpuinfo: str | None = None) -> str:
    """
    Return what identifies this CPU for the kernel cache.

    The machine and every :data:`CPU_FIELDS` line of ``/proc/cpuinfo`` (``cpuinfo``: its text; read
    when None).
    """
    if cpuinfo is None:
        try:
            cpuinfo = Path('/proc/cpuinfo').read_text()
        except OSError:
            cpuinfo = ''
    lines = sorted(
        {line.strip() for line in cpuinfo.splitlines() if line.split(':')[0].strip() in CPU_FIELDS}
    )
    return platform.machine() + '\n' + '\n'.join(lines)


def _compiler_version(compiler: str) -> str:
    try:
        done = subprocess.run([compiler, '--version'], capture_output=True, text=True, timeout=30)
        return done.stdout.splitlines()[0] if done.stdout else ''
    except (OSError, subprocess.SubprocessError):
        return ''


def targets() -> list[str]:
    """
    Target flags to try, in order.

    ``$RPM_ROS_KERNEL_FLAGS`` alone where set, else ``-march=native``, then ``-mcpu=native``
    (compilers that reject -march=native on AArch64), then none (the compiler's default).
    """
    given = os.environ.get('RPM_ROS_KERNEL_FLAGS')
    return [given] if given else list(TARGETS)


def _build() -> ctypes.CDLL:
    compiler = os.environ.get('CC') or shutil.which('cc') or shutil.which('gcc')
    if compiler is None:
        raise OSError('no C compiler found (set CC, or install gcc)')
    if not shutil.which(compiler):
        raise OSError(
            f'the C compiler {compiler!r} (CC) is not an executable; set CC, or install gcc'
        )
    version, errors = _compiler_version(compiler), []
    for target in targets():
        flags = FLAGS + target.split()
        key = hashlib.sha256(
            b''.join(p.read_bytes() for p in SOURCES + HEADERS)
            + ' '.join(flags).encode()
            + compiler.encode()
            + version.encode()
            + cpu_tag().encode()
        ).hexdigest()[:16]
        lib = cache_dir() / f'rpm_kernels-{key}.so'
        if not lib.exists():
            try:
                lib.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OSError(
                    f'cannot create the kernel cache folder {lib.parent} ({exc.strerror}); '
                    'set RPM_ROS_CACHE to a writable folder'
                ) from exc
            with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
                part = Path(tmp) / lib.name
                done = subprocess.run(
                    [compiler, *flags, '-o', str(part), *map(str, SOURCES), '-lm'],
                    capture_output=True,
                    text=True,
                )
                if done.returncode != 0:
                    errors.append(f'{target or "(no target flag)"}: {done.stderr.strip()[-300:]}')
                    continue
                os.replace(
                    part, lib
                )  # atomic: concurrent builders never load a half-written library
        _state['flags'] = target
        break
    else:
        raise OSError(
            f'{compiler} could not build the kernels in {HERE} with any target flag: '
            + '; '.join(errors)
        )
    dll = ctypes.CDLL(str(lib))
    f = dll.rpm_backproject
    ptr, i64, f32 = ctypes.c_void_p, ctypes.c_int64, ctypes.c_float
    f.argtypes = [ptr, i64, i64, i64, i64, ptr, ptr, ptr, i64, i64, f32, f32, ptr]
    f.restype = ctypes.c_int
    dll.rpm_group_dft.argtypes = [
        ptr,
        i64,
        i64,
        ptr,
        ptr,
        i64,
        i64,
        ptr,
        i64,
        i64,
        i64,
        i64,
        i64,
        ptr,
    ]
    dll.rpm_group_dft.restype = ctypes.c_int
    dll.rpm_group_fft.argtypes = [
        ptr, i64, i64, ptr, ptr, i64, i64, ptr, i64, ptr, i64, i64, i64, i64, i64, ptr,
    ]
    dll.rpm_group_fft.restype = ctypes.c_int
    dll.rpm_backproject_grouped.argtypes = [
        ptr, i64, i64, i64, i64, i64, i64, ptr, ptr, ptr, i64, i64, f32, f32, f32, f32, f32, ptr,
    ]
    dll.rpm_backproject_grouped.restype = ctypes.c_int
    dll.rpm_range_prep.argtypes = [ptr, i64, i64, i64, i64, ptr, ptr, i64, ptr]
    dll.rpm_range_prep.restype = None
    dll.rpm_range_fft.argtypes = [ptr, i64, i64, i64, i64, i64, i64, ptr, ptr, i64, ptr, ptr, ptr]
    dll.rpm_range_fft.restype = ctypes.c_int
    dll.rpm_range_fft_chips.argtypes = [
        ptr, i64, i64, i64, i64, i64, i64, ptr, ptr, i64, ptr, ptr, ptr
    ]
    dll.rpm_range_fft_chips.restype = ctypes.c_int
    dll.rpm_range_fft_block.argtypes = []
    dll.rpm_range_fft_block.restype = i64
    dll.rpm_rows_times.argtypes = [ptr, i64, i64, i64, ptr]
    dll.rpm_rows_times.restype = None
    dll.rpm_iq_to_complex.argtypes = [ptr, i64, i64, i64, ptr, ptr, ptr, i64, i64]
    dll.rpm_iq_to_complex.restype = None
    f64 = ctypes.c_double
    dll.rpm_synthesize.argtypes = [
        ptr, i64, i64, i64, ptr, ptr, ptr, ptr, ptr, ptr, ptr, i64, f64, f64,
    ]
    dll.rpm_synthesize.restype = ctypes.c_int
    dll.rpm_fma_peak.argtypes = [i64, ptr]
    dll.rpm_fma_peak.restype = f64
    return dll


def _library() -> ctypes.CDLL | None:
    with _lock:
        if 'dll' not in _state and 'error' not in _state:
            try:
                _state['dll'] = _build()
            except OSError as exc:
                _state['error'] = str(exc)
        return _state.get('dll')


def loaded() -> ctypes.CDLL:
    """Return the built library; raise OSError saying why where it could not be built."""
    dll = _library()
    if dll is None:
        raise OSError(_state['error'])
    return dll


def available() -> bool:
    """Return True when the C kernel is built (or could be built now)."""
    return _library() is not None


def build_error() -> str | None:
    """Why the C kernel is unavailable, or None."""
    _library()
    return _state.get('error')
