"""The BOPTEST-compatible HTTP API (``../shared/data/boptest/openapi.yaml``, 1.0.0-dev).

Every answer but ``/testcases``, ``/status`` and ``/stop`` (as the OpenAPI document has them)
is BOPTEST's envelope ``{"status", "message", "payload"}`` with the HTTP code equal to
``status``. Bodies are JSON (a form-encoded body, as older BOPTEST clients send, is read too).
Answers forwarded to a test's worker carry ``Server-Timing: worker;dur=<ms>``, the time the
worker spent on the request (the benchmark's overhead is the round trip minus that).
No traceback ever reaches a response: failures are one-line messages.
"""

from __future__ import annotations

import logging
import math
from typing import Any
from urllib.parse import parse_qs

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse, PlainTextResponse
from starlette.concurrency import run_in_threadpool

from semantic_mpc._version import __version__
from semantic_mpc.errors import ConfigError
from semantic_mpc.integration import boptest_wire
from semantic_mpc.services.boptest.worker import TestManager

__all__ = ["API_VERSION", "create_app"]

log = logging.getLogger(__name__)

#: the BOPTEST API version this server implements
API_VERSION = "1.0.0-dev"


class _WireJSON(JSONResponse):
    """JSON with kelvin points written exactly (:mod:`~semantic_mpc.integration.boptest_wire`:
    a client's ``- 273.15`` in decimal gives back the emulator's degC double)."""

    def render(self, content: Any) -> bytes:
        return boptest_wire.dumps(content).encode("utf-8")


def _envelope(status: int, message: str, payload: Any,
              worker_s: float | None = None) -> JSONResponse:
    headers = None
    if worker_s is not None:  # W3C Server-Timing: the worker's share of the request
        headers = {"Server-Timing": f"worker;dur={worker_s * 1000.0:.3f}"}
    return _WireJSON({"status": status, "message": message, "payload": payload},
                     status_code=status, headers=headers)


def _number(text: str) -> Any:
    try:
        v = float(text)
    except ValueError:
        return text
    return int(v) if v.is_integer() and "." not in text and "e" not in text.lower() else v


async def _body(request: Request) -> tuple[Any, JSONResponse | None]:
    """The request's body: JSON, or a form (values parsed as numbers where they are)."""
    raw = await request.body()
    if not raw.strip():
        return {}, None
    ctype = request.headers.get("content-type", "")
    if "application/x-www-form-urlencoded" in ctype:
        try:
            form = parse_qs(raw.decode("utf-8"), keep_blank_values=True, strict_parsing=True)
        except (ValueError, UnicodeDecodeError) as exc:
            return None, _envelope(400, f"Request body: invalid form data ({exc}).", None)
        out: dict[str, Any] = {}
        for key, values in form.items():
            out[key] = values if key == "point_names" else _number(values[0])
        return out, None
    try:
        # numbers keep their text: a kelvin set-point converts to degC exactly
        return boptest_wire.loads(raw), None
    except (ValueError, UnicodeDecodeError) as exc:
        return None, _envelope(400, f"Request body: invalid JSON ({exc}).", None)


def create_app(manager: TestManager) -> FastAPI:
    """The FastAPI app over ``manager``'s tests."""
    app = FastAPI(title="semantic-mpc BOPTEST-compatible test case server",
                  version=API_VERSION, docs_url=None, redoc_url=None)
    app.state.manager = manager

    @app.exception_handler(Exception)
    async def _unexpected(request: Request, exc: Exception) -> JSONResponse:
        log.exception("unexpected error on %s", request.url.path)
        return _envelope(500, f"Internal error: {type(exc).__name__}", None)

    async def forward(testid: str, method: str, arg: Any = None) -> JSONResponse:
        status, message, payload, worker_s = await run_in_threadpool(
            manager.call_timed, testid, method, arg)
        return _envelope(status, message, payload, worker_s)

    @app.get("/testcases")
    async def testcases() -> JSONResponse:
        return JSONResponse([{"testcaseid": n} for n in manager.bundles])

    @app.post("/testcases/{testcase_name}/select")
    async def select(testcase_name: str, request: Request) -> JSONResponse:
        _, err = await _body(request)
        if err is not None:
            return err
        try:
            testid = await run_in_threadpool(manager.select, testcase_name)
        except KeyError:
            return _envelope(404, f"Unknown test case {testcase_name!r}; available: "
                                  f"{sorted(manager.bundles)}.", None)
        return JSONResponse({"testid": testid})

    @app.get("/status/{testid}")
    async def status(testid: str) -> PlainTextResponse:
        state = await run_in_threadpool(manager.status, testid)
        if state is None:
            return PlainTextResponse(f"Unknown test id {testid!r}", status_code=404)
        return PlainTextResponse(state)

    @app.put("/stop/{testid}")
    async def stop(testid: str) -> PlainTextResponse:
        ok = await run_in_threadpool(manager.stop, testid)
        if not ok:
            return PlainTextResponse(f"Unknown test id {testid!r}", status_code=404)
        return PlainTextResponse("OK")

    @app.get("/version")
    async def version() -> JSONResponse:
        return _envelope(200, "Queried the version number successfully.",
                         {"version": f"{API_VERSION} (semantic-mpc {__version__})"})

    @app.get("/name/{testid}")
    async def name(testid: str) -> JSONResponse:
        n = manager.name_of(testid)
        if n is None:
            return _envelope(404, f"Unknown test id {testid!r}: select a test case first.", None)
        return _envelope(200, "Queried the name of the test case successfully.", {"name": n})

    @app.get("/inputs/{testid}")
    async def inputs(testid: str) -> JSONResponse:
        return await forward(testid, "get_inputs")

    @app.get("/measurements/{testid}")
    async def measurements(testid: str) -> JSONResponse:
        return await forward(testid, "get_measurements")

    @app.get("/forecast_points/{testid}")
    async def forecast_points(testid: str) -> JSONResponse:
        return await forward(testid, "get_forecast_points")

    @app.get("/scenario/{testid}")
    async def get_scenario(testid: str) -> JSONResponse:
        return await forward(testid, "get_scenario")

    @app.put("/scenario/{testid}")
    async def put_scenario(testid: str, request: Request) -> JSONResponse:
        body, err = await _body(request)
        return err or await forward(testid, "set_scenario", body)

    @app.put("/initialize/{testid}")
    async def initialize(testid: str, request: Request) -> JSONResponse:
        body, err = await _body(request)
        if err is not None:
            return err
        if not isinstance(body, dict):
            return _envelope(400, "Request body: expected a JSON object with 'start_time' and "
                                  "'warmup_period'.", None)
        for key in ("start_time", "warmup_period"):
            if key not in body:
                return _envelope(400, f"Parameter '{key}' for initializing the test simulation "
                                      "is missing.", None)
        return await forward(testid, "initialize", (body["start_time"], body["warmup_period"]))

    @app.get("/step/{testid}")
    async def get_step(testid: str) -> JSONResponse:
        return await forward(testid, "get_step")

    @app.put("/step/{testid}")
    async def put_step(testid: str, request: Request) -> JSONResponse:
        body, err = await _body(request)
        return err or await forward(testid, "set_step", body)

    @app.post("/advance/{testid}")
    async def advance(testid: str, request: Request) -> JSONResponse:
        body, err = await _body(request)
        return err or await forward(testid, "advance", body)

    @app.put("/forecast/{testid}")
    async def forecast(testid: str, request: Request) -> JSONResponse:
        body, err = await _body(request)
        return err or await forward(testid, "get_forecast", body)

    @app.put("/results/{testid}")
    async def results(testid: str, request: Request) -> JSONResponse:
        body, err = await _body(request)
        return err or await forward(testid, "get_results", body)

    @app.get("/kpi/{testid}")
    async def kpi(testid: str) -> JSONResponse:
        return await forward(testid, "get_kpis")

    return app


def serve(*, host: str = "127.0.0.1", port: int = 8000, catalogue: str | None = None,
          workers: int = 2, idle_timeout: float = 900.0, workdir: str | None = None) -> None:
    """Load the catalogue's cases and serve them with uvicorn until interrupted."""
    import tempfile
    from pathlib import Path

    import uvicorn

    from semantic_mpc.services.boptest.catalogue import (
        default_catalogue,
        load_bundle,
        read_catalogue,
    )

    if not math.isfinite(idle_timeout) or idle_timeout <= 0:
        raise ConfigError(f"--idle-timeout: expected a positive number of seconds, got "
                          f"{idle_timeout!r}")
    if workers < 1:
        raise ConfigError(f"--workers: expected at least 1, got {workers!r}")
    specs = read_catalogue(catalogue) if catalogue else default_catalogue()
    wd = Path(workdir) if workdir else Path(tempfile.mkdtemp(prefix="smpc-boptest-"))
    bundles = {s.name: load_bundle(s, workdir=wd) for s in specs}
    manager = TestManager(bundles, workers=workers, idle_timeout=idle_timeout)
    try:
        uvicorn.run(create_app(manager), host=host, port=port, log_level="warning")
    finally:
        manager.close()
