"""
The ``rpm-ros`` command: one subcommand per module named in :data:`SUBCOMMANDS`.

Each subcommand module defines ``register(subparsers)``, which adds its parser and sets
``args.run``, a function of the parsed arguments that returns an exit code. Errors that rpm_ros
raises on purpose become one line on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from rpm_ros.errors import RpmError


SUBCOMMANDS = (
    'capture_info',
    'simulate',
    'map',
    'evaluate',
    'tune',
    'compare',
    'batch',
    'convert',
    'run',
    'play',
    'demo',
)


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every available subcommand."""
    parser = argparse.ArgumentParser(
        prog='rpm-ros', description='Occupancy mapping with mmWave SAR (TI MMWCAS).'
    )
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in SUBCOMMANDS:
        importlib.import_module(f'rpm_ros.cli.{name}').register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``rpm-ros``."""
    from rpm_ros.native.allocator import keep_freed_memory

    keep_freed_memory()  # frame after frame, the same arrays reuse the same memory
    args = build_parser().parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except RpmError as exc:
        print(f'rpm-ros {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'rpm-ros {args.command}: interrupted', file=sys.stderr)
        return 130


if __name__ == '__main__':
    sys.exit(main())
