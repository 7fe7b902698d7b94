"""
The C kernels built for aarch64 (NEON) and run under qemu, against the same kernels on this CPU.

    .venv/bin/python bench/arm_check.py

Builds ``bench/arm_check.c`` with every kernel of ``rpm_ros/native`` twice: for this machine as
rpm_ros builds them (``-march=native``: AVX-512 here) and for aarch64 with
``aarch64-linux-gnu-gcc -march=armv8-a`` (NEON: the kernels' portable loops, vectorised by the
compiler; the hand-written SIMD paths are x86's). Runs both on the same pseudo-random inputs, the
aarch64 one under ``qemu-aarch64``, and prints each kernel's signal-to-error of the aarch64 output
against this machine's [dB], and the aarch64 build's flags. No timing: qemu says nothing of an
ARM board's speed. Needs ``gcc-aarch64-linux-gnu`` and ``qemu-user`` (Debian packages).

Last line: ``arm_<kernel>_ser_db=...`` per kernel, ``arm_range_fft_fused=...`` (whether the
one-pass range FFT ran: it needs AVX2, so aarch64 takes the three steps apart).
"""

from __future__ import annotations

import argparse
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NATIVE = ROOT / 'rpm_ros' / 'native'
FLAGS = ['-O3', '-fno-math-errno', '-fno-trapping-math']  # as rpm_ros.native.build, less -shared
CROSS = 'aarch64-linux-gnu-gcc'
ARM_TARGET = '-march=armv8-a'  # NEON is part of armv8-a
QEMU = ('qemu-aarch64-static', 'qemu-aarch64')


def tools() -> tuple[str, str] | None:
    """Return the cross compiler and qemu, or None where either is missing."""
    qemu = next((q for q in QEMU if shutil.which(q)), None)
    return (CROSS, qemu) if shutil.which(CROSS) and qemu else None


def build(compiler: str, target: list[str], out: Path) -> None:
    """Build the check program with every kernel; raises with the compiler's message."""
    sources = [str(ROOT / 'bench' / 'arm_check.c'), *map(str, sorted(NATIVE.glob('*.c')))]
    done = subprocess.run(
        [compiler, *FLAGS, *target, '-o', str(out), *sources, '-lm'],
        capture_output=True,
        text=True,
    )
    if done.returncode != 0:
        raise SystemExit(f'{compiler} {" ".join(target)} failed:\n{done.stderr[-3000:]}')


def records(data: bytes) -> dict[str, tuple[int, np.ndarray]]:
    """Return the check program's output: kernel name -> (return code, values)."""
    out, k = {}, 0
    while k < len(data):
        name = data[k: k + 16].rstrip(b'\0').decode()
        code, n = np.frombuffer(data[k + 16: k + 32], np.int64)
        values = np.frombuffer(data[k + 32: k + 32 + 8 * int(n)], np.float64)
        out[name] = (int(code), values)
        k += 32 + 8 * int(n)
    return out


def ser_db(got: np.ndarray, reference: np.ndarray) -> float:
    """Return the signal-to-error of ``got`` against ``reference`` [dB] (inf where equal)."""
    err = float(np.sum((got - reference) ** 2))
    return float('inf') if err == 0 else 10 * np.log10(float(np.sum(reference**2)) / err)


def main() -> int:
    argparse.ArgumentParser(description=__doc__.split('\n\n')[0]).parse_args()
    found = tools()
    if found is None:
        print(f'needs {CROSS} and qemu-aarch64 (apt install gcc-aarch64-linux-gnu qemu-user)')
        return 2
    cross, qemu = found
    with tempfile.TemporaryDirectory() as tmp:
        host, arm = Path(tmp) / 'check_host', Path(tmp) / 'check_arm'
        build('gcc', ['-march=native'], host)
        build(cross, [ARM_TARGET, '-static'], arm)
        here = records(subprocess.run([str(host)], capture_output=True, check=True).stdout)
        there = records(subprocess.run([qemu, str(arm)], capture_output=True, check=True).stdout)
    figures = []
    print(f'aarch64 build: {cross} {" ".join(FLAGS)} {ARM_TARGET}; run under {qemu}')
    for name, (code, values) in here.items():
        arm_code, arm_values = there[name]
        if name == 'range_fft_code':
            print(f'  range FFT in one pass: here {code == 0}, aarch64 {arm_code == 0}')
            figures.append(f'arm_range_fft_fused={arm_code == 0}')
            continue
        if code != 0 or arm_code != 0:
            raise SystemExit(f'{name}: returned {code} here and {arm_code} on aarch64')
        db = ser_db(arm_values, values)
        print(f'  {name:15s} {len(values):7d} values  aarch64 against here: {db:6.1f} dB')
        figures.append(f'arm_{name}_ser_db={db:.1f}')
    print(' '.join(figures))
    return 0


if __name__ == '__main__':
    sys.exit(main())
