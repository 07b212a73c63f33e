"""Worker processes: one per test (EnergyPlus allows one simulation per process).

:class:`TestManager` starts at most ``workers`` processes; a ``select`` beyond that is
``"Queued"`` until one frees (a queued test holds no worker and is not timed out). Each worker
holds one :class:`~.emulator.Emulator` and answers ``(method, argument)`` requests on a pipe
with ``(status, message, payload, seconds)``. A running test idle for ``idle_timeout`` seconds
is stopped (its id then answers 404); a worker that dies fails its test (500 with the reason)
and frees its slot, and the manager keeps serving the other tests.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import threading
import time
import traceback
import uuid
from collections import deque
from dataclasses import dataclass, field
from typing import Any

from semantic_mpc.services.boptest.catalogue import CaseBundle

__all__ = ["TestManager", "run_worker"]

log = logging.getLogger(__name__)

_METHODS = {"initialize", "advance", "get_step", "set_step", "get_inputs", "get_measurements",
            "get_forecast_points", "get_forecast", "get_results", "get_scenario",
            "set_scenario", "get_kpis"}


def run_worker(conn: Any, bundle: CaseBundle) -> None:
    """Worker process entry: serve requests for one test until ``("stop", None)``."""
    from semantic_mpc.services.boptest.emulator import Emulator

    try:
        emu = Emulator(bundle)
    except Exception as exc:  # noqa: BLE001 - reported to the manager
        first = (str(exc).strip().splitlines() or [""])[0][:300]
        conn.send(("failed", f"{type(exc).__name__}: {first}"))
        return
    conn.send(("ready", None))
    try:
        while True:
            try:
                method, arg = conn.recv()
            except (EOFError, OSError):
                break
            if method == "stop":
                break
            t0 = time.perf_counter()
            try:
                if method in ("initialize",):
                    reply = emu.initialize(*arg)
                elif arg is None:
                    reply = getattr(emu, method)()
                else:
                    reply = getattr(emu, method)(arg)
            except Exception as exc:  # noqa: BLE001 - a 500 naming the failure, no traceback
                log.error("worker: %s failed:\n%s", method, traceback.format_exc())
                first = (str(exc).strip().splitlines() or [""])[0][:300]
                reply = (500, f"{method} failed: {type(exc).__name__}: {first}", None)
            conn.send((*reply, time.perf_counter() - t0))
    finally:
        emu.close()


@dataclass
class _Test:
    testid: str
    bundle_name: str
    state: str = "Queued"  # Queued, Starting, Running, Failed, Stopped
    proc: Any = None
    conn: Any = None
    lock: threading.Lock = field(default_factory=threading.Lock)
    last_used: float = field(default_factory=time.monotonic)
    message: str = ""


class TestManager:
    """Tests by id, at most ``workers`` worker processes, idle tests stopped."""

    __test__ = False  # not a pytest class

    def __init__(self, bundles: dict[str, CaseBundle], *, workers: int = 2,
                 idle_timeout: float = 900.0, start_timeout: float = 120.0) -> None:
        if workers < 1:
            raise ValueError(f"workers: expected at least 1, got {workers!r}")
        self.bundles = bundles
        self.workers = int(workers)
        self.idle_timeout = float(idle_timeout)
        self.start_timeout = float(start_timeout)
        self._tests: dict[str, _Test] = {}
        self._queue: deque[str] = deque()
        self._lock = threading.RLock()
        self._ctx = mp.get_context("spawn")
        self._closed = threading.Event()
        self._reaper = threading.Thread(target=self._reap, daemon=True, name="boptest-reaper")
        self._reaper.start()

    # -- lifecycle -----------------------------------------------------------------------------
    def _running(self) -> int:
        return sum(1 for t in self._tests.values() if t.state in ("Starting", "Running"))

    def select(self, name: str) -> str:
        """Start a test of case ``name`` (KeyError when unknown); return its id."""
        if name not in self.bundles:
            raise KeyError(name)
        test = _Test(testid=str(uuid.uuid4()), bundle_name=name)
        with self._lock:
            self._tests[test.testid] = test
            self._queue.append(test.testid)
            self._promote()
        return test.testid

    def _promote(self) -> None:
        while self._queue and self._running() < self.workers:
            test = self._tests.get(self._queue.popleft())
            if test is None or test.state != "Queued":
                continue
            parent, child = self._ctx.Pipe()
            proc = self._ctx.Process(target=run_worker, args=(child, self.bundles[test.bundle_name]),
                                     daemon=True, name=f"boptest-{test.testid[:8]}")
            proc.start()
            child.close()
            test.proc, test.conn, test.state = proc, parent, "Starting"
            test.last_used = time.monotonic()

    def status(self, testid: str) -> str | None:
        test = self._tests.get(testid)
        if test is None:
            return None
        if test.state == "Starting":
            self._wait_ready(test, timeout=0.0)
        return test.state

    def _wait_ready(self, test: _Test, *, timeout: float) -> bool:
        """Move a Starting test to Running when its worker reported (caller holds test.lock
        or accepts a race on the state string)."""
        if test.state != "Starting":
            return test.state == "Running"
        try:
            if test.conn.poll(timeout):
                kind, detail = test.conn.recv()
                if kind == "ready":
                    test.state = "Running"
                    return True
                self._fail(test, f"the worker could not load the test case: {detail}")
                return False
        except (EOFError, OSError):
            self._fail(test, f"the worker process exited (code {test.proc.exitcode})")
            return False
        if not test.proc.is_alive():
            self._fail(test, f"the worker process exited (code {test.proc.exitcode})")
        return False

    def _fail(self, test: _Test, why: str) -> None:
        log.error("test %s failed: %s", test.testid, why)
        test.state, test.message = "Failed", why
        self._release(test)

    def _release(self, test: _Test, *, starting: bool = False) -> None:
        """End the test's worker: a clean stop, or (``starting``: it is still loading the case
        and reads no request before it is ready) at once."""
        proc, conn = test.proc, test.conn
        test.proc = test.conn = None
        if conn is not None and not starting:
            try:
                conn.send(("stop", None))
            except (OSError, ValueError):
                pass
        if proc is not None:
            if starting:
                proc.terminate()
            proc.join(timeout=10.0)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5.0)
        if conn is not None:
            conn.close()
        with self._lock:
            self._promote()

    def stop(self, testid: str) -> bool:
        """Stop a queued or running test; False when unknown."""
        test = self._tests.get(testid)
        if test is None:
            return False
        with test.lock:
            if test.state in ("Queued", "Starting", "Running"):
                starting = test.state == "Starting" and not self._wait_ready(test, timeout=0.0)
                test.state = "Stopped"
                self._release(test, starting=starting)
        with self._lock:
            self._tests.pop(testid, None)
        return True

    def close(self) -> None:
        """Stop every test and the reaper."""
        self._closed.set()
        for testid in list(self._tests):
            self.stop(testid)

    def _reap(self) -> None:
        while not self._closed.wait(min(5.0, max(self.idle_timeout / 4, 0.05))):
            now = time.monotonic()
            for test in list(self._tests.values()):
                if test.state in ("Starting", "Running") and \
                        now - test.last_used > self.idle_timeout and test.lock.acquire(False):
                    try:
                        log.info("test %s idle for %.0f s: stopped", test.testid,
                                 now - test.last_used)
                        test.state = "Stopped"
                        test.message = f"stopped after {self.idle_timeout:g} s idle"
                        self._release(test)
                    finally:
                        test.lock.release()

    # -- requests -------------------------------------------------------------------------------
    def name_of(self, testid: str) -> str | None:
        test = self._tests.get(testid)
        return None if test is None else test.bundle_name

    def call(self, testid: str, method: str, arg: Any = None) -> tuple[int, str, Any]:
        """Forward one request to the test's worker; BOPTEST's (status, message, payload)."""
        status, message, payload, _ = self.call_timed(testid, method, arg)
        return status, message, payload

    def call_timed(self, testid: str, method: str, arg: Any = None
                   ) -> tuple[int, str, Any, float | None]:
        """:meth:`call` plus the seconds the worker spent on it (None when it did not)."""
        if method not in _METHODS:
            raise ValueError(f"method: unknown {method!r}")
        test = self._tests.get(testid)
        if test is None:
            return 404, f"Unknown test id {testid!r}: select a test case first.", None, None
        with test.lock:
            test.last_used = time.monotonic()
            if test.state == "Queued":
                return 503, (f"Test {testid} is queued: all {self.workers} workers are busy; "
                             "retry when GET /status says Running."), None, None
            if test.state == "Starting" and not self._wait_ready(test,
                                                                 timeout=self.start_timeout):
                if test.state == "Starting":
                    return 503, f"Test {testid} is still starting; retry shortly.", None, None
            if test.state == "Stopped":
                return (404, f"Test {testid} was {test.message}; select a test case again.",
                        None, None)
            if test.state != "Running":
                return (500, f"Test {testid} is {test.state.lower()}: {test.message}", None,
                        None)
            try:
                test.conn.send((method, arg))
                while not test.conn.poll(1.0):
                    if not test.proc.is_alive():
                        raise EOFError
                reply = test.conn.recv()
            except (EOFError, OSError, BrokenPipeError):
                code = test.proc.exitcode if test.proc is not None else None
                self._fail(test, f"the worker process died during {method} (exit code {code})")
                return 500, f"Test {testid} failed: {test.message}", None, None
            test.last_used = time.monotonic()
            return reply  # type: ignore[no-any-return]
