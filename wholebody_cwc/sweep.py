"""Many independent tasks on a Dask cluster, each result on disk the moment it finishes.

The physics experiments (docs/physics_experiments.md) are hundreds of independent
simulations. :func:`run_sweep` runs a list of :class:`SweepTask` s on ``dask.distributed``:

* **the cluster**: a ``LocalCluster`` sized to the machine by default (one single-threaded worker
  process per core), ``workers=N`` for another size, or ``scheduler="tcp://host:8786"`` for an
  existing cluster (a lab's SLURM allocation through ``dask-jobqueue``, or any
  ``dask scheduler`` / ``dask worker`` pair; docs/physics_experiments.md says how);
* **one file per task**: a task's record (its rows, or its error) is written atomically
  (:func:`~wholebody_cwc.fileio.atomic_write`) to ``OUT/tasks/<key>.json`` by the worker as soon
  as the task finishes, and again by the client if the worker's file system is not the
  client's. A reader never sees half a record; a worker killed mid-task loses only that task,
  which Dask's scheduler runs again on another worker (``distributed.scheduler.allowed-failures``
  times, then it is recorded as an error);
* **reruns skip finished work**: a task whose record says ``ok`` for the same function and
  parameters is not run again; a task recorded as an error is run again (``retry_failed``);
* **a task that raises is recorded, not fatal**: its record holds the exception's type, message
  and traceback, the sweep goes on and :attr:`SweepReport.failures` lists it;
* a progress bar over the tasks (tqdm).

A task is a function named by its import path (``"package.module:function"``, so that any
worker can import it) called with keyword parameters that are JSON values; it returns one row
(a dict) or a list of rows, JSON values as well.
"""

from __future__ import annotations

import contextlib
import datetime
import importlib
import json
import os
import re
import socket
import time
import traceback
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from .exceptions import InvalidInputError, SweepError
from .fileio import atomic_write, check_output_folder, dumps_json

#: Folder of the per-task records inside a sweep's output folder.
TASKS_FOLDER = "tasks"
#: ``format`` of a task record.
RECORD_FORMAT = "wholebody_cwc.sweep_task"
_KEY = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]{0,199}$")
_FUNCTION = re.compile(r"^[A-Za-z_][\w.]*:[A-Za-z_]\w*$")


@dataclass(frozen=True)
class SweepTask:
    """One independent unit of work.

    Attributes:
        key: Unique, file-safe name (letters, digits, ``._+-``): the record is
            ``tasks/<key>.json``.
        function: ``"package.module:function"``, importable on every worker.
        params: Keyword arguments (JSON values).
    """

    key: str
    function: str
    params: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        """Validate the key, the function path and that the parameters are JSON."""
        if not isinstance(self.key, str) or not _KEY.match(self.key):
            raise InvalidInputError(
                f"SweepTask.key = {self.key!r}; expected 1-200 letters, digits or '._+-' "
                "(it names the task's result file)."
            )
        if not isinstance(self.function, str) or not _FUNCTION.match(self.function):
            raise InvalidInputError(
                f"SweepTask.function = {self.function!r}; expected 'package.module:function'."
            )
        try:
            json.dumps(self.params, allow_nan=False)
        except (TypeError, ValueError) as error:
            raise InvalidInputError(
                f"SweepTask {self.key!r}: params are not JSON values ({error}); pass numbers, "
                "strings, lists and dicts."
            ) from error

    def as_dict(self) -> dict:
        """``{key, function, params}``."""
        return {"key": self.key, "function": self.function, "params": self.params}


@dataclass
class SweepReport:
    """What a sweep did.

    Attributes:
        records: Every task's record, in the order of the tasks (see :func:`run_task`).
        ran: Tasks run by this call.
        skipped: Tasks already finished by an earlier call (not run again).
        wall_s: Wall time of this call [s].
        workers: Worker count of the cluster when the sweep started.
        scheduler: The scheduler's address.
    """

    records: list
    ran: int
    skipped: int
    wall_s: float
    workers: int
    scheduler: str

    @property
    def rows(self) -> list[dict]:
        """The rows of every finished task, in task order."""
        return [row for record in self.records if record.get("status") == "ok"
                for row in record.get("rows", [])]

    @property
    def failures(self) -> list[dict]:
        """``{key, error}`` of every task that raised."""
        return [{"key": r["key"], "error": r.get("error", "")} for r in self.records
                if r.get("status") != "ok"]


def task_file(out, key: str) -> Path:
    """Path of the record of task ``key`` in the sweep folder ``out``."""
    return Path(out) / TASKS_FOLDER / f"{key}.json"


def read_record(path) -> dict | None:
    """A task record, or None when the file is missing or not a complete record."""
    try:
        record = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("format") != RECORD_FORMAT:
        return None
    return record


def _done(record: dict | None, task: SweepTask, retry_failed: bool) -> bool:
    """Whether ``record`` settles ``task`` (no need to run it again).

    Same function and parameters, and ``ok`` (or an error, when errors are not retried).
    """
    if (record is None or record.get("function") != task.function
            or record.get("params") != json.loads(json.dumps(task.params))):
        return False
    return record.get("status") == "ok" or not retry_failed


def _rows(value) -> list[dict]:
    rows = [value] if isinstance(value, dict) else list(value)
    if not all(isinstance(row, dict) for row in rows):
        raise InvalidInputError("a sweep task must return a dict (one row) or a list of dicts.")
    return json.loads(dumps_json(rows, indent=None))


def run_task(task: dict, out: str) -> dict:
    """Run one task (on a worker) and write its record atomically; never raises ``Exception``.

    Args:
        task: :meth:`SweepTask.as_dict`.
        out: The sweep folder.

    Returns:
        The record: ``{format, key, function, params, status ("ok" | "error"), rows | error
        and traceback, seconds, worker {host, pid}, finished (UTC, ISO 8601)}``.
    """
    start = time.perf_counter()
    record = {"format": RECORD_FORMAT, **task}
    try:
        module_name, name = task["function"].split(":")
        function = getattr(importlib.import_module(module_name), name)
        record["rows"] = _rows(function(**task["params"]))
        record["status"] = "ok"
    except Exception as error:  # recorded: one failing task does not stop the sweep
        record.update(status="error", error=f"{type(error).__name__}: {error}",
                      traceback=traceback.format_exc())
    record["seconds"] = time.perf_counter() - start
    record["worker"] = {"host": socket.gethostname(), "pid": os.getpid()}
    record["finished"] = datetime.datetime.now(datetime.UTC).isoformat()
    _write_record(out, record)
    return record


def _write_record(out, record: dict) -> None:
    path = task_file(out, record["key"])
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, dumps_json(record) + "\n")


def local_cluster(workers: int | None = None):
    """A ``LocalCluster`` of ``workers`` single-threaded worker processes (None: one a core).

    Each worker gets an equal share of the machine's memory. The cluster listens on
    127.0.0.1 only; its dashboard on a free port (``client.dashboard_link``).
    """
    import logging

    from distributed import LocalCluster

    n = workers if workers is not None else max(1, os.cpu_count() or 1)
    if not isinstance(n, int) or n < 1:
        raise InvalidInputError(f"workers = {workers!r}; expected a whole number >= 1.")
    # this machine only; the scheduler's HTTP server on a free port (8787 may be taken)
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address="127.0.0.1:0", silence_logs=logging.ERROR)


@contextlib.contextmanager
def connect(workers: int | None = None, scheduler: str | None = None, client=None,
            timeout: float = 10.0):
    """A ``distributed.Client`` for a sweep, closed on exit if opened here.

    ``client`` itself if given; else one connected to ``scheduler``; else one on a new
    :func:`local_cluster` of ``workers`` (closed on exit too). ``timeout``: seconds to wait
    for the scheduler.

    Raises:
        SweepError: no scheduler answers at ``scheduler``.
    """
    from distributed import Client

    if client is not None:
        yield client
        return
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=f"{timeout}s")
        except (OSError, TimeoutError) as error:
            raise SweepError(
                f"no Dask scheduler answers at {scheduler!r} ({error}); start one with "
                "`dask scheduler` (and workers with `dask worker ADDRESS`), or leave "
                "--scheduler out to run on this machine."
            ) from error
        with client:
            yield client
        return
    with local_cluster(workers) as cluster, Client(cluster) as client:
        yield client


def run_sweep(tasks: Sequence[SweepTask], out, *, workers: int | None = None,
              scheduler: str | None = None, client=None, progress: bool = True,
              description: str = "sweep", retry_failed: bool = True) -> SweepReport:
    """Run ``tasks`` on Dask, writing each record to ``out/tasks/<key>.json`` as it finishes.

    Args:
        tasks: The tasks (unique keys).
        out: Sweep folder (created).
        workers: Worker processes of the ``LocalCluster`` (None: one a core).
        scheduler: Address of an existing Dask scheduler instead of a local cluster.
        client: An existing ``distributed.Client`` (the caller keeps it open).
        progress: Progress bar over the tasks.
        description: The bar's label.
        retry_failed: Run again the tasks recorded as errors by an earlier call.

    Returns:
        The :class:`SweepReport` (every task's record, in task order).

    Raises:
        InvalidInputError: duplicate keys.
        SweepError: no scheduler at ``scheduler``.
    """
    tasks = list(tasks)
    keys = [task.key for task in tasks]
    if len(set(keys)) != len(keys):
        duplicated = sorted({k for k in keys if keys.count(k) > 1})
        raise InvalidInputError(f"duplicate sweep task keys {duplicated}; make every key unique.")
    out = check_output_folder(out, "sweep folder")
    (out / TASKS_FOLDER).mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    records: dict[str, dict] = {}
    todo = []
    for task in tasks:
        record = read_record(task_file(out, task.key))
        if _done(record, task, retry_failed):
            records[task.key] = record
        else:
            todo.append(task)
    skipped = len(tasks) - len(todo)
    n_workers, address = 0, ""
    if todo:
        n_workers, address = _execute(todo, out, records, workers, scheduler, client, progress,
                                      description)
    return SweepReport([records[key] for key in keys], len(todo), skipped,
                       time.perf_counter() - start, n_workers, address)


def _execute(todo, out, records, workers, scheduler, client, progress, description):
    with connect(workers, scheduler, client) as client:
        return _submit(client, todo, out, records, progress, description)


def _submit(client, todo, out, records, progress, description):
    from distributed import as_completed

    bar = None
    futures = {}
    try:
        n_workers = len(client.scheduler_info().get("workers", {}))
        address = str(client.scheduler.address)
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(todo), desc=description, unit="task")
        for task in todo:
            future = client.submit(run_task, task.as_dict(), str(out), pure=False,
                                   key=f"{task.key}-{os.urandom(4).hex()}")
            futures[future] = task
        for future in as_completed(list(futures)):
            task = futures[future]
            try:
                record = future.result()
            except Exception as error:  # the task itself never raises: its worker died
                record = {"format": RECORD_FORMAT, **task.as_dict(), "status": "error",
                          "error": f"{type(error).__name__}: {error}",
                          "traceback": traceback.format_exc()}
            if read_record(task_file(out, task.key)) != record:  # not a shared file system
                _write_record(out, record)
            records[task.key] = record
            if bar is not None:
                failed = sum(r.get("status") != "ok" for r in records.values())
                bar.set_postfix_str(f"{failed} failed" if failed else "")
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        for future in futures:
            if not future.done():
                future.cancel()
    return n_workers, address


def collect_rows(out, tasks: Iterable[SweepTask] | None = None) -> list[dict]:
    """The rows of the finished records in ``out/tasks`` (of ``tasks`` only, if given)."""
    folder = Path(out) / TASKS_FOLDER
    if tasks is not None:
        paths = [task_file(out, task.key) for task in tasks]
    else:
        paths = sorted(folder.glob("*.json"))
    rows = []
    for path in paths:
        record = read_record(path)
        if record is not None and record.get("status") == "ok":
            rows.extend(record.get("rows", []))
    return rows
