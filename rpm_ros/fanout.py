"""
Independent tasks (simulate, map, evaluate), run one after another or over Dask distributed.

A :class:`Fanout` takes tasks in an order where every task comes after the
tasks it needs (``submit`` returns a handle; a handle among a task's
arguments stands for that task's result). With one worker and no scheduler
the tasks run in this process, in that order, as a plain loop would run
them. Otherwise they go to a Dask cluster: a local one on this machine's
cores (one worker process per two cores by default, its kernels on the
cores it shares), or the one whose
scheduler ``--scheduler`` names (``dask scheduler`` / ``dask worker``, or
dask-jobqueue). Workers get paths and small settings, never captures: each
task opens what it reads itself, so a worker needs only the package and the
data path.

A task that fails is reported by name with its error; the tasks that do not
need it still run and keep their results, and tasks that need it fail with
its name. :func:`once` lets a task skip work whose outputs are already
complete: a rerun after a failure or a stop redoes only what is missing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import logging
import os
from pathlib import Path
import sys
import traceback
from typing import Any, Callable

from rpm_ros.errors import ConfigError


DONE_FILE = 'task.json'  # written last in a task's folder: what it was made from, and its result


@dataclass(frozen=True)
class Handle:
    """
    A submitted task's place in its :class:`Fanout`.

    Stands for its result among later tasks' arguments.
    """

    index: int
    name: str


@dataclass
class TaskFailure:
    """
    A task that raised (or needed one that did).

    Its name and the error, one line, plus the traceback.
    """

    name: str
    error: str
    detail: str = ''

    def to_dict(self) -> dict:
        return {'task': self.name, 'error': self.error}


@dataclass
class _Task:
    name: str
    fn: Callable
    args: tuple
    kwargs: dict = field(default_factory=dict)


def cores() -> int:
    """Return the cores this process may run on (``os.sched_getaffinity``, else ``cpu_count``)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def default_workers() -> int:
    """
    Return the workers of the default local cluster: one per two cores, at least one.

    Each task's kernels get the two cores of its worker (the SAR kernels and the simulator use
    two well). A 2-core machine gets one worker, which runs the tasks serially
    (docs/performance.md).
    """
    return max(1, cores() // 2)


class Fanout:
    """
    Tasks in dependency order, run by :meth:`run` serially or on Dask.

    Serially with ``workers == 1`` and no ``scheduler``. ``workers``: local Dask workers, one
    task thread each (ignored with ``scheduler``); ``scheduler``: the address of a running
    Dask scheduler, e.g. ``tcp://10.0.0.5:8786``; ``progress``: show one bar over all tasks.
    """

    def __init__(
        self, workers: int | None = None, scheduler: str | None = None, progress: bool = True
    ) -> None:
        workers = default_workers() if workers is None else workers
        if workers < 1:
            raise ConfigError(f'--workers must be at least 1, found {workers}')
        self.workers, self.scheduler, self.progress = workers, scheduler, progress
        self._tasks: list[_Task] = []

    @property
    def serial(self) -> bool:
        """Return True when the tasks run in this process, one after another."""
        return self.workers == 1 and not self.scheduler

    def submit(self, name: str, fn: Callable, *args, **kwargs) -> Handle:
        """
        Add task ``name``: ``fn(*args, **kwargs)``.

        With every :class:`Handle` in ``args`` / ``kwargs`` (top level) replaced by that task's
        result. ``fn`` must be importable by the workers (module level).
        """
        if any(t.name == name for t in self._tasks):
            raise ValueError(f'task {name!r} submitted twice')
        for a in [*args, *kwargs.values()]:
            if isinstance(a, Handle) and a.index >= len(self._tasks):
                raise ValueError(f'task {name!r} needs {a.name!r}, which is not submitted yet')
        self._tasks.append(_Task(name, fn, args, kwargs))
        return Handle(len(self._tasks) - 1, name)

    def run(self) -> dict[str, Any]:
        """Run every task; returns ``{name: result or TaskFailure}`` in submission order."""
        if not self._tasks:
            return {}
        results = self._run_serial() if self.serial else self._run_dask()
        return {t.name: results[i] for i, t in enumerate(self._tasks)}

    def _bar(self):
        from rpm_ros.progress import progress_for

        return progress_for(f'{len(self._tasks)} tasks', not self.progress)

    def _run_serial(self) -> list:
        results: list = []
        for k, task in enumerate(self._tasks, 1):
            if self.progress:  # each task draws its own bar: say which one of how many it is
                print(f'[{k}/{len(self._tasks)}] {task.name}', file=sys.stderr, flush=True)
            needed = [a for a in [*task.args, *task.kwargs.values()] if isinstance(a, Handle)]
            failed = [h.name for h in needed if isinstance(results[h.index], TaskFailure)]
            if failed:
                results.append(
                    TaskFailure(task.name, f'not run: it needs {", ".join(failed)}, which failed')
                )
            else:
                args = [results[a.index] if isinstance(a, Handle) else a for a in task.args]
                kwargs = {
                    k: results[v.index] if isinstance(v, Handle) else v
                    for k, v in task.kwargs.items()
                }
                try:
                    results.append(task.fn(*args, **kwargs))
                except Exception as exc:  # one task's failure must not lose the others' results
                    results.append(_failure(task.name, exc))
            _report(results[-1])
        return results

    def _run_dask(self) -> list:
        try:
            from distributed import as_completed, Client, LocalCluster
        except ImportError:
            raise ConfigError(
                '--workers above 1 and --scheduler need Dask distributed: pip install '
                "'distributed' "
                '(or give --workers 1 to run the tasks one after another)'
            ) from None
        for name in (
            'distributed',
            'distributed.worker',
            'distributed.scheduler',
            'distributed.nanny',
            'distributed.core',
            'distributed.http.proxy',
        ):
            logging.getLogger(name).setLevel(logging.ERROR)
        cluster = None
        if self.scheduler:
            client = Client(self.scheduler, timeout='30s')
        else:
            threads = str(max(1, cores() // self.workers))  # the cores a task's kernels may use
            cluster = LocalCluster(
                n_workers=self.workers,
                threads_per_worker=1,
                processes=True,
                dashboard_address=':0',
                silence_logs=logging.ERROR,
                env={
                    'OMP_NUM_THREADS': threads,
                    'MKL_NUM_THREADS': threads,
                    'OPENBLAS_NUM_THREADS': threads,
                },
            )
            client = Client(cluster)
        try:
            futures = []
            for i, task in enumerate(self._tasks):
                args = [futures[a.index] if isinstance(a, Handle) else a for a in task.args]
                kwargs = {
                    k: futures[v.index] if isinstance(v, Handle) else v
                    for k, v in task.kwargs.items()
                }
                futures.append(
                    client.submit(
                        _call,
                        task.name,
                        task.fn,
                        *args,
                        key=f'rpm-ros-{i}-{task.name}',
                        pure=False,
                        **kwargs,
                    )
                )
            bar = self._bar()
            for done, _ in enumerate(as_completed(futures), 1):
                bar(done, len(futures))
            results: list = []
            for i, future in enumerate(futures):  # in order: a task's needs are decided before it
                results.append(self._outcome(future, i, results))
                _report(results[-1])
            return results
        finally:
            client.close()
            if cluster is not None:
                cluster.close()

    def _outcome(self, future, i: int, earlier: list):
        task = self._tasks[i]
        if future.status == 'finished':
            return future.result()
        failed = [
            a.name
            for a in [*task.args, *task.kwargs.values()]
            if isinstance(a, Handle) and isinstance(earlier[a.index], TaskFailure)
        ]
        if failed:
            return TaskFailure(task.name, f'not run: it needs {", ".join(failed)}, which failed')
        exc = future.exception()
        if isinstance(exc, _TaskError):
            return TaskFailure(task.name, exc.error, exc.detail)
        return _failure(task.name, exc)


class _TaskError(Exception):
    """
    A task's exception.

    Carried back from a worker as text (its own class may not unpickle here).
    """

    def __init__(self, task: str, error: str, detail: str) -> None:
        super().__init__(task, error, detail)
        self.task, self.error, self.detail = task, error, detail


def _call(name: str, fn: Callable, *args, **kwargs):
    """Run on a worker: ``fn``'s result, or a :class:`_TaskError` naming the task."""
    try:
        return fn(*args, **kwargs)
    except Exception as exc:
        failure = _failure(name, exc)
        raise _TaskError(name, failure.error, failure.detail) from None


def _failure(name: str, exc: BaseException) -> TaskFailure:
    return TaskFailure(
        name,
        f'{type(exc).__name__}: {exc}',
        ''.join(traceback.format_exception(type(exc), exc, exc.__traceback__)),
    )


def _report(result) -> None:
    if isinstance(result, TaskFailure):
        print(f'rpm-ros: task {result.name} failed: {result.error}', file=sys.stderr)


def failures(results: dict[str, Any]) -> list[TaskFailure]:
    """Return the failed tasks of a :meth:`Fanout.run` result, in submission order."""
    return [r for r in results.values() if isinstance(r, TaskFailure)]


def failed_table(failed: list[TaskFailure]) -> str:
    """Markdown: the tasks that failed, by name, with their errors (a rerun redoes only these)."""
    lines = ['| task | error |', '|---|---|'] + [
        f'| {f.name} | {f.error.replace("|", "/")} |' for f in failed
    ]
    return (
        "\nFailed tasks (the others' results are above; run the same command again to redo only "
        'these)\n\n'
        + '\n'.join(lines)
        + '\n'
    )


def once(folder: str | Path, key: dict, make: Callable[[], Any], record: str = DONE_FILE) -> Any:
    """
    Return ``make()``'s result, recorded in ``folder/record`` with ``key`` (what it is made from).

    When that file already holds the same ``key``, return its result without running ``make``.

    ``key`` and the result must be JSON values. The record is written last, after everything
    ``make`` writes, so a task stopped halfway leaves no record and runs again. The result is
    returned as read back from JSON, so a fresh result and a reused one are the same values.
    """
    path = Path(folder) / record
    key = json.loads(json.dumps(key))
    if path.is_file():
        try:
            record = json.loads(path.read_text())
        except json.JSONDecodeError:
            record = {}
        if record.get('key') == key:
            return record['result']
    result = make()
    text = json.dumps({'key': key, 'result': result}, indent=1, allow_nan=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix('.part')
    tmp.write_text(text)
    tmp.replace(path)
    return json.loads(text)['result']


def add_arguments(parser) -> None:
    """``--workers`` and ``--scheduler`` for a subcommand that fans its tasks out."""
    parser.add_argument(
        '--workers',
        type=int,
        default=None,
        help=f'local Dask workers, one task each, sharing the cores (default: one per two cores, '
        f'here {default_workers()}); 1 runs the tasks one after another in this process',
    )
    parser.add_argument(
        '--scheduler',
        help='address of a running Dask scheduler (e.g. tcp://host:8786): its '
        'workers run the tasks instead of a local cluster',
    )
