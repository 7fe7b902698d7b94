"""Reading configuration-like files with errors that name the file and what it should have been."""

from __future__ import annotations

from pathlib import Path

from rpm_ros.errors import RpmError
import yaml


def read_yaml(path: str | Path, error: type[RpmError], what: str):
    """Parse the YAML of ``path``; ``error`` names the file when it is missing or not YAML."""
    path = Path(path)
    try:
        return yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise error(f'{path}: {what} not found') from None
    except yaml.YAMLError as exc:
        raise error(f'{path}: not valid YAML ({_one_line(exc)})') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise error(f'{path}: {what} not readable ({exc})') from None


def _one_line(exc: yaml.YAMLError) -> str:
    """Return a YAML error as one line: what is wrong, and where (line and column, from 1)."""
    mark = getattr(exc, 'problem_mark', None)
    problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
    where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark is not None else ''
    return f'{problem}{where}'
