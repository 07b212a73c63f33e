"""``semantic-mpc serve api``: one FastAPI app with the paper's three services and the page.

Routers (their endpoints are documented in the app's OpenAPI document, ``/openapi.json``, and
in ``docs/services.md``):

- semantic layer (:mod:`.semantic`): ``GET/POST /sparql`` (SPARQL 1.1 Protocol, query only),
  ``GET /zones``, ``GET /zones/{zone}/setup``, ``GET /zones/{zone}/graph``, ``GET /shacl``;
- forecast service (:mod:`.forecast_api`): ``GET /zones/{zone}/forecast?start=&hours=``;
- MPC service (:mod:`.mpc`): ``POST /zones/{zone}/step``, ``GET|DELETE /zones/{zone}/state``,
  ``GET /zones/{zone}/dashboard``; a wall-clock scheduler (``schedule=[zones]``);
- the operator page (:mod:`.ui`): ``GET /ui``.

A zone is named by its local name, ``rdfs:label`` or full IRI (percent-encoded, ``%2F``
included). Writes need ``Authorization: Bearer <services.token>``; reads too when
``services.protect_reads``. Request bodies over ``services.max_body_bytes`` get 413. Every
error is ``{"detail": "<one line>"}`` with a 4xx status; inputs are never echoed whole.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from semantic_mpc._version import __version__
from semantic_mpc.choices import DEFAULT_CAPACITY_MODE
from semantic_mpc.config import ProjectConfig, load_config
from semantic_mpc.services.runtime import ServiceContext, ServiceError, short

__all__ = ["create_app", "app_from_config"]

log = logging.getLogger(__name__)


def _validation_message(exc: RequestValidationError) -> str:
    """The first validation error as one line: ``body.t_zone: Input should be ...``."""
    errs = exc.errors()
    if not errs:
        return "invalid request"
    e = errs[0]
    loc = ".".join(str(x) for x in e.get("loc", ()) if x != "body" or len(e["loc"]) == 1)
    more = f" (and {len(errs) - 1} more)" if len(errs) > 1 else ""
    return short(f"{loc or 'request'}: {e.get('msg', 'invalid')}{more}")


def create_app(*, graph: str, timeseries: str | None = None, token: str | None = None,
               protect_reads: bool = False, max_body_bytes: int = 65536,
               state_dir: str | Path | None = None, data_dir: str | Path | None = None,
               capacity_mode: str = DEFAULT_CAPACITY_MODE,
               schedule: list[str] | None = None, field_settings: Any = None) -> Any:
    """The services app over the graph store ``graph`` and the time-series store
    ``timeseries`` (URLs as in the project configuration); ``schedule`` names zones the
    scheduler steps every dt on the wall clock. Returns the ASGI app (the FastAPI app behind
    the body-limit middleware; the FastAPI object is ``.app``)."""
    from semantic_mpc.services import forecast_api, mpc, semantic, ui
    from semantic_mpc.services._common import BodyLimit

    ctx = ServiceContext(graph_url=graph, timeseries_url=timeseries, token=token,
                         protect_reads=protect_reads, max_body_bytes=max_body_bytes,
                         state_dir=None if state_dir is None else Path(state_dir),
                         data_dir=None if data_dir is None else Path(data_dir),
                         capacity_mode=capacity_mode, field_settings=field_settings)
    ctx.open()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        sched = None
        ctx.open()  # again after a previous lifespan closed them
        if schedule:
            sched = mpc.Scheduler(ctx, list(schedule))
            sched.start()
            app.state.scheduler = sched
        try:
            yield
        finally:
            if sched is not None:
                sched.stop()
            ctx.close()

    app = FastAPI(title="semantic-mpc services", version=__version__, lifespan=lifespan,
                  description="The semantic layer, the forecast service and the MPC service of "
                              "one building (docs/services.md). Writes need the bearer token "
                              "of the project configuration (services.token).")
    app.state.ctx = ctx

    @app.exception_handler(RequestValidationError)
    async def on_validation(request: Request, exc: RequestValidationError) -> JSONResponse:
        return JSONResponse({"detail": _validation_message(exc)}, status_code=422)

    @app.exception_handler(ServiceError)
    async def on_service(request: Request, exc: ServiceError) -> JSONResponse:
        return JSONResponse({"detail": short(str(exc))}, status_code=exc.status)

    @app.exception_handler(StarletteHTTPException)
    async def on_http(request: Request, exc: StarletteHTTPException) -> JSONResponse:
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        return JSONResponse({"detail": short(detail)}, status_code=exc.status_code,
                            headers=getattr(exc, "headers", None))

    @app.get("/health", tags=["semantic layer"], summary="liveness")
    def health() -> dict[str, str]:
        return {"status": "ok"}

    app.include_router(semantic.router)
    app.include_router(forecast_api.router)
    app.include_router(mpc.router)
    app.include_router(ui.router)
    return BodyLimit(app, max_body_bytes)


def app_from_config(config: ProjectConfig | str | Path, *,
                    schedule: list[str] | None = None) -> Any:
    """The app of a project configuration (file or :class:`ProjectConfig`)."""
    cfg = config if isinstance(config, ProjectConfig) else load_config(config)
    s = cfg.services
    state_dir = s.state_dir
    if state_dir is None and cfg.path is not None:
        state_dir = cfg.path.resolve().parent / "state"
    return create_app(graph=cfg.graph_url, timeseries=cfg.timeseries_url, token=s.token,
                      protect_reads=s.protect_reads, max_body_bytes=s.max_body_bytes,
                      state_dir=state_dir, data_dir=s.data_dir, schedule=schedule,
                      field_settings=s)
