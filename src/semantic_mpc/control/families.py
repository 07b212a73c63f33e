"""The registry of controller families beyond the built-in ``mpc`` and ``rbc`` (e.g. the
services' ``remote``), shared by :func:`~semantic_mpc.control.controller.make_controller` and
:func:`~semantic_mpc.control.options.parse_options`; it imports neither of them."""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from semantic_mpc.errors import ConfigError

__all__ = ["ControllerFamily", "controller_family", "family_names", "register_controller"]


@dataclass(frozen=True, kw_only=True)
class ControllerFamily:
    """A registered controller family: ``factory(setup, options) -> Controller`` and
    ``parse(mapping, where) -> options`` (raising ConfigError naming ``where.key``).

    ``needs_horizon``: the loop gives its controllers the forecasts over N_c steps each step
    (as it does for ``mpc``). ``needs_plant``: its controllers read the plant's own model and
    state; the loop calls ``controller.attach_plant(access)`` with an object that has
    ``state``, ``linear_model(m)`` and ``disturbance_increments(k, n)`` (see
    :class:`~semantic_mpc.control.oracle.PlantAccess`) before the first step, and refuses a
    plant that cannot give them.
    """

    name: str
    factory: Callable[[Any, Any], Any]
    parse: Callable[[Mapping[str, Any], str], Any]
    needs_horizon: bool = False
    needs_plant: bool = False


_FAMILIES: dict[str, ControllerFamily] = {}
#: families defined outside control/, imported on first use (each module registers itself)
_PLUGINS: dict[str, str] = {"remote": "semantic_mpc.services.remote",
                             "oracle": "semantic_mpc.control.oracle"}


def register_controller(family: str, factory: Callable[[Any, Any], Any], *,
                        parse: Callable[[Mapping[str, Any], str], Any],
                        needs_horizon: bool = False, needs_plant: bool = False) -> None:
    """Register a controller family (e.g. ``remote``) for ``make_controller`` and
    ``parse_options`` (flags: :class:`ControllerFamily`)."""
    if family in ("mpc", "rbc"):
        raise ConfigError(f"controller family {family!r} is built in")
    _FAMILIES[family] = ControllerFamily(name=family, factory=factory, parse=parse,
                                         needs_horizon=needs_horizon, needs_plant=needs_plant)


def controller_family(family: str) -> ControllerFamily | None:
    """The registered family ``family`` (importing its plugin module on first use), or None."""
    if family not in _FAMILIES and family in _PLUGINS:
        importlib.import_module(_PLUGINS[family])
    return _FAMILIES.get(family)


def family_names() -> set[str]:
    """The registered and plug-in family names."""
    return {*_FAMILIES, *_PLUGINS}
