"""The Dask sweep's bookkeeping on a real LocalCluster, with tiny real MuJoCo simulations.

The task is :func:`~wholebody_cwc.sim.calibration.sliding_block`: a box sliding to rest, whose
distance Coulomb's law gives in closed form (v0² / 2 μ g), and which raises on μ <= 0.
"""

import json
import os
import signal
import threading
import time

import pytest

pytest.importorskip("distributed")

from distributed import Client  # noqa: E402

from wholebody_cwc.exceptions import InvalidInputError, SweepError  # noqa: E402
from wholebody_cwc.sweep import (  # noqa: E402
    SweepTask,
    collect_rows,
    connect,
    local_cluster,
    read_record,
    run_sweep,
    task_file,
)

BLOCK = "wholebody_cwc.sim.calibration:sliding_block"


def _tasks(mus, duration=2.0):
    return [SweepTask(f"block-mu{mu:g}", BLOCK, {"mu": mu, "speed": 1.0, "duration": duration})
            for mu in mus]


@pytest.fixture(scope="module")
def client():
    with local_cluster(2) as cluster, Client(cluster) as client:
        yield client


def test_the_sliding_block_matches_coulomb():
    from wholebody_cwc.sim.calibration import sliding_block

    for mu in (0.2, 0.5):
        row = sliding_block(mu, 1.0)
        assert row["slide_m"] == pytest.approx(row["closed_form_m"], abs=2e-3)
        assert row["stop_time_s"] == pytest.approx(row["closed_form_stop_s"], abs=5e-3)
    with pytest.raises(InvalidInputError, match="mu = 0"):
        sliding_block(0.0, 1.0)


def test_finished_tasks_are_skipped_and_a_raising_task_is_recorded(client, tmp_path):
    tasks = _tasks([0.2, 0.4, 0.8, -1.0])
    report = run_sweep(tasks, tmp_path, client=client, progress=False)
    assert (report.ran, report.skipped, report.workers) == (4, 0, 2)
    assert [r["key"] for r in report.records] == [t.key for t in tasks]
    assert len(report.rows) == 3
    for row in report.rows:  # the tasks' own physics, not placeholders
        assert row["slide_m"] == pytest.approx(row["closed_form_m"], abs=2e-3)
    (failure,) = report.failures
    assert failure["key"] == "block-mu-1" and "InvalidInputError" in failure["error"]
    record = read_record(task_file(tmp_path, "block-mu-1"))
    assert record["status"] == "error" and "Traceback" in record["traceback"]
    # one complete JSON file a task, no temporary file left behind
    names = sorted(p.name for p in (tmp_path / "tasks").iterdir())
    assert names == sorted(f"{t.key}.json" for t in tasks)
    for name in names:
        json.loads((tmp_path / "tasks" / name).read_text())
    # a rerun runs only the failed task again; without retries, nothing
    again = run_sweep(tasks, tmp_path, client=client, progress=False)
    assert (again.ran, again.skipped) == (1, 3)
    assert run_sweep(tasks, tmp_path, client=client, progress=False,
                     retry_failed=False).ran == 0
    # a finished record of other parameters is not reused
    changed = [SweepTask("block-mu0.2", BLOCK, {"mu": 0.2, "speed": 2.0})]
    report = run_sweep(changed, tmp_path, client=client, progress=False)
    assert report.ran == 1
    assert report.rows[0]["slide_m"] == pytest.approx(4 / (2 * 0.2 * 9.81), abs=5e-3)
    assert len(collect_rows(tmp_path)) == 3


def test_a_killed_worker_loses_no_finished_result(client, tmp_path):
    # ~0.5-1 s tasks: long enough that the worker dies with a task in hand
    tasks = _tasks([0.05 * k for k in range(1, 11)], duration=60.0)
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_when_one_is_done():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            done = list((tmp_path / "tasks").glob("*.json")) if (tmp_path / "tasks").is_dir() \
                else []
            if done:
                os.kill(pids[0], signal.SIGKILL)
                killed.append(len(done))
                return
            time.sleep(0.02)

    thread = threading.Thread(target=kill_when_one_is_done)
    thread.start()
    report = run_sweep(tasks, tmp_path, client=client, progress=False)
    thread.join()
    assert killed and killed[0] < len(tasks)  # killed mid-sweep
    assert report.failures == []
    assert len(report.rows) == len(tasks)  # the final table is complete
    for row in report.rows:
        assert row["slide_m"] == pytest.approx(row["closed_form_m"], abs=3e-3)
    # the nanny restarted the worker: the cluster is whole again
    client.wait_for_workers(2, timeout=60)
    assert pids[0] not in client.run(os.getpid).values()


def test_bad_tasks_and_a_missing_scheduler_are_clear_errors(tmp_path):
    with pytest.raises(InvalidInputError, match="key"):
        SweepTask("a/b", BLOCK, {})
    with pytest.raises(InvalidInputError, match="package.module:function"):
        SweepTask("a", "sliding_block", {})
    with pytest.raises(InvalidInputError, match="JSON"):
        SweepTask("a", BLOCK, {"mu": object()})
    with pytest.raises(InvalidInputError, match="duplicate"):
        run_sweep(_tasks([0.2, 0.2]), tmp_path, progress=False)
    with pytest.raises(SweepError, match="no Dask scheduler answers"), \
            connect(scheduler="tcp://127.0.0.1:9", timeout=2):
        pass
