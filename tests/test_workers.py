"""A sweep's local workers end with the process that started them, whatever ends it:
SIGKILL and SIGQUIT (no handler runs), SIGINT, SIGTERM and SIGHUP (handled: the command
says so in its last line, with no Python warning after it, and keeps its stored trials)."""

import contextlib
import os
import resource
import signal
import sqlite3
import subprocess
import sys
import time

import psutil
import pytest
from sweep_helpers import write_tiny_experiment


def stored_trials(database):
    try:
        with sqlite3.connect(f"file:{database}?mode=ro", uri=True, timeout=0.1) as db:
            return db.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
    except sqlite3.OperationalError:
        return 0


def no_core_dump():
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))


HANDLED = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGQUIT, *HANDLED],
                         ids=lambda s: s.name)
def test_no_worker_outlives_its_parent(tmp_path, signum):
    config = write_tiny_experiment(tmp_path)
    out = tmp_path / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "pcnav", "run", str(config), "--out", str(out), "--budget", "0",
         "--budget", "1e15", "--trials", "1", "--workers", "2", "--no-figures",
         "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        start_new_session=True, cwd=tmp_path, preexec_fn=no_core_dump,
        env={**os.environ, "PCNAV_CACHE": ""})  # no plan on disk: the workers plan (tqdm)
    parent = psutil.Process(process.pid)
    try:
        deadline = time.monotonic() + 120
        while stored_trials(out / "results.sqlite") < 1:  # a worker is in the long replay
            assert process.poll() is None, process.communicate()[1].decode()
            assert time.monotonic() < deadline, "timed out"
            time.sleep(0.05)
        family = parent.children(recursive=True)
        assert len(family) >= 2  # the workers (and the resource tracker)
        process.send_signal(signum)
        _, err = process.communicate(timeout=30)
        if signum in HANDLED:
            err = err.decode()
            assert process.returncode == 128 + signum, err
            # no "resource_tracker: ... leaked semaphore objects" from stopped workers
            assert "Warning" not in err and "resource_tracker" not in err, err
            assert err.strip().splitlines()[-1].startswith(f"pcnav: stopped by {signum.name}")
            assert stored_trials(out / "results.sqlite") == 1
        _, alive = psutil.wait_procs(family, timeout=5)  # polls; returns once all are gone
        assert alive == [], f"left behind: {alive}"
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
