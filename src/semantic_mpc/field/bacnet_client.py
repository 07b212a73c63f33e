"""A small synchronous BACnet/IP client over bacpypes3 (its own event loop, run per request).

Reads use ReadPropertyMultiple (one request for every present value of a step) and fall back to
one ReadProperty per object when the device rejects it; writes go to a priority (BACnet's
priority 8 is "manual operator", the default here) and ``relinquish`` writes null at that
priority. Every call has a timeout [s]; a device that does not answer raises
:class:`FieldTimeout`, an error reply :class:`FieldIOError`, both naming the object.
"""

from __future__ import annotations

import asyncio
import logging
from collections.abc import Coroutine, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from semantic_mpc.errors import PlantError
from semantic_mpc.field.bacnet_device import _app_args, parse_address

__all__ = ["BACnetClient", "DEFAULT_PRIORITY", "FieldIOError", "FieldTimeout", "ObjectInfo",
           "check_priority"]

log = logging.getLogger(__name__)

#: BACnet priority 8 = "manual operator" (ASHRAE 135 clause 19.2.1): above the building's own
#: schedules and interlocks at 9..16, below life safety (1, 2) and critical equipment control (5)
DEFAULT_PRIORITY = 8

T = TypeVar("T")
#: a request's bacpypes3 state machine ends this long after our timeout (which fires first
#: and raises FieldTimeout; the state machine's own timeout would be an abort reply)
_SSM_GRACE_MS = 200


class FieldIOError(PlantError):
    """A BACnet request failed with an error, reject or abort reply (names the object)."""

    def __init__(self, message: str, *, identifier: str = "") -> None:
        super().__init__(message)
        self.identifier = identifier


class FieldTimeout(FieldIOError):
    """The device did not answer within the timeout."""


@dataclass(frozen=True, kw_only=True)
class ObjectInfo:
    """One object of a device's object list."""

    identifier: str  # "analog-input,3"
    name: str
    units: str = ""
    description: str = ""


class BACnetClient:
    """Read and write one BACnet/IP device at ``address`` (``"127.0.0.1:47808"``).

    ``local_address`` the client's own UDP address (port 0 = any free port);
    ``timeout_s`` per request [s]. Use as a context manager or call :meth:`close`.
    """

    def __init__(self, address: str, *, local_address: str = "127.0.0.1:0",
                 instance: int = 4194300, timeout_s: float = 1.0) -> None:
        parse_address(address, key="address")
        parse_address(local_address, key="local_address")
        if not timeout_s > 0:
            raise PlantError(f"timeout_s: expected a positive number of seconds, got "
                             f"{timeout_s!r}")
        self.address = address
        self.timeout_s = float(timeout_s)
        self._rpm = True
        self._wpm = True
        self._rpm_specs: dict[tuple[str, ...], Any] = {}
        self._address: Any = None
        self._apdu_ms = 0  # the apduTimeout in force [ms]
        # the client's own event loop, run in the calling thread for each request (no thread
        # hand-off per request; not thread-safe: use one client per thread)
        self._loop = asyncio.new_event_loop()
        self._app: Any = None
        try:
            self._app = self._run(self._make_app(local_address, instance), timeout=10.0)
        except BaseException:
            self.close()
            raise

    async def _make_app(self, local_address: str, instance: int) -> Any:
        from bacpypes3.app import Application

        host, port = parse_address(local_address, key="local_address")
        if port == 0:
            import socket

            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
                s.bind((host, 0))
                port = s.getsockname()[1]
        app = Application.from_args(_app_args(f"{host}:{port}", instance,
                                               f"semantic-mpc client {instance}"))
        # bacpypes3 retransmits a confirmed request on its own (3 retries, 3 s apart) even
        # after the caller gave up; its invoke ID is freed at once and, at ~100 requests/s,
        # reused within seconds — a late answer to the abandoned request then completed the
        # new one (an advance acknowledged that the device never took: the next step's
        # advance was out of range). No retransmissions of its own (ours retry), and each
        # request's state machine lives just past our timeout (set per request in _run).
        app.device_object.numberOfApduRetries = 0
        await asyncio.sleep(0.01)  # let bacpypes3 bind its socket
        return app

    # -- plumbing ---------------------------------------------------------------------------
    def _run(self, coro: Coroutine[Any, Any, T], *, timeout: float | None = None,
             what: str = "request", identifier: str = "") -> T:
        t = self.timeout_s if timeout is None else timeout
        ms = int(t * 1000) + _SSM_GRACE_MS
        if self._app is not None and ms != self._apdu_ms:  # read by the request's state
            self._app.device_object.apduTimeout = ms     # machine when it starts
            self._apdu_ms = ms
        try:
            return self._loop.run_until_complete(asyncio.wait_for(coro, t))
        except TimeoutError:
            raise FieldTimeout(f"BACnet device {self.address}: {what} "
                               f"{identifier}: no answer within {t:g} s",
                               identifier=identifier) from None
        except (KeyboardInterrupt, SystemExit, PlantError):
            raise
        except BaseException as exc:  # bacpypes3's error replies derive from BaseException
            raise FieldIOError(f"BACnet device {self.address}: {what} {identifier}: "
                               f"{_describe(exc)}", identifier=identifier) from None

    def _addr(self) -> Any:
        if self._address is None:
            from bacpypes3.pdu import Address

            self._address = Address(self.address)
        return self._address

    # -- reads ------------------------------------------------------------------------------
    def read_property(self, identifier: str, prop: str = "present-value") -> Any:
        """One property of one object."""
        from bacpypes3.primitivedata import ObjectIdentifier

        return self._run(self._app.read_property(self._addr(), ObjectIdentifier(identifier),
                                                 prop),
                         what=f"read {prop} of", identifier=identifier)

    def read_present_values(self, identifiers: Sequence[str]) -> dict[str, float | FieldIOError]:
        """Present values of ``identifiers`` (ReadPropertyMultiple); a per-object error reply
        is returned as a :class:`FieldIOError` in its slot, a timeout raises."""
        if self._rpm:
            try:
                return self._rpm_values(identifiers)
            except FieldIOError as exc:
                if isinstance(exc, FieldTimeout) or not _unsupported(exc):
                    raise
                log.info("BACnet device %s: no ReadPropertyMultiple; one read per object",
                         self.address)
                self._rpm = False
        out: dict[str, float | FieldIOError] = {}
        for ident in identifiers:
            try:
                out[ident] = float(self.read_property(ident))
            except FieldTimeout:
                raise
            except FieldIOError as exc:
                out[ident] = exc
        return out

    def _rpm_values(self, identifiers: Sequence[str]) -> dict[str, float | FieldIOError]:
        from bacpypes3.apdu import ReadPropertyMultipleACK, ReadPropertyMultipleRequest
        from bacpypes3.primitivedata import Real

        key = tuple(identifiers)
        specs = self._rpm_specs.get(key)
        if specs is None:  # built once: bacpypes3's sequences are costly to construct
            from bacpypes3.basetypes import (
                PropertyIdentifier,
                PropertyReference,
                ReadAccessSpecification,
            )
            from bacpypes3.constructeddata import SequenceOf
            from bacpypes3.primitivedata import ObjectIdentifier

            pv = PropertyIdentifier("present-value")
            specs = SequenceOf(ReadAccessSpecification)([
                ReadAccessSpecification(objectIdentifier=ObjectIdentifier(i),
                                        listOfPropertyReferences=[
                                            PropertyReference(propertyIdentifier=pv)])
                for i in identifiers])
            self._rpm_specs[key] = specs
        req = ReadPropertyMultipleRequest(listOfReadAccessSpecs=specs, destination=self._addr())

        async def send() -> Any:
            return await self._app.request(req)

        ack = self._run(send(), what="read-property-multiple of",
                        identifier=",".join(identifiers[:1]))
        if not isinstance(ack, ReadPropertyMultipleACK):
            raise FieldIOError(f"BACnet device {self.address}: read-property-multiple: "
                               f"unexpected reply {type(ack).__name__}")
        out: dict[str, float | FieldIOError] = {}
        for result in ack.listOfReadAccessResults:
            oid = result.objectIdentifier
            ident = f"{oid[0]},{oid[1]}"
            for element in result.listOfResults:
                rr = element.readResult
                if rr.propertyAccessError is not None:
                    err = rr.propertyAccessError
                    out[ident] = FieldIOError(
                        f"BACnet device {self.address}: read present-value of {ident}: "
                        f"{err.errorClass}: {err.errorCode}", identifier=ident)
                else:
                    out[ident] = float(rr.propertyValue.cast_out(Real))
        return out

    def objects(self, device_instance: int) -> list[ObjectInfo]:
        """The device's object list with names, units and descriptions (commissioning)."""
        from bacpypes3.primitivedata import ObjectIdentifier

        dev = f"device,{device_instance}"
        slow = max(self.timeout_s, 2.0)  # once, at commissioning: no hurry
        ids = self._run(self._app.read_property(self._addr(), ObjectIdentifier(dev),
                                                "object-list"),
                        timeout=slow, what="read object-list of", identifier=dev)
        idents = [f"{o[0]},{o[1]}" for o in ids if str(o[0]) != "device"]
        props: dict[str, dict[str, str]] = {}
        names = ("object-name", "units", "description")
        for i in range(0, len(idents), 16):  # small requests: no segmentation needed
            chunk = idents[i:i + 16]
            res: list[tuple[Any, Any, Any, Any]] = []
            if self._rpm:
                args: list[Any] = []
                for ident in chunk:
                    args += [ident, list(names)]
                try:
                    res = self._run(self._app.read_property_multiple(self._addr(), args),
                                    timeout=slow, what="read object names of",
                                    identifier=dev)
                except FieldIOError as exc:
                    if isinstance(exc, FieldTimeout) or not _unsupported(exc):
                        raise
                    log.info("BACnet device %s: no ReadPropertyMultiple; one read per "
                             "object", self.address)
                    self._rpm = False
            if not self._rpm:
                for ident in chunk:
                    for prop in names:
                        try:
                            res.append((ident.split(","), prop, None,
                                        self.read_property(ident, prop)))
                        except FieldTimeout:
                            raise
                        except FieldIOError:
                            res.append((ident.split(","), prop, None, None))
            for objid, prop, _index, value in res:
                ident = f"{objid[0]},{objid[1]}"
                text = "" if value is None or type(value).__name__ == "ErrorType" else str(value)
                props.setdefault(ident, {})[str(prop)] = text
        return [ObjectInfo(identifier=i, name=props.get(i, {}).get("object-name", ""),
                           units=props.get(i, {}).get("units", ""),
                           description=props.get(i, {}).get("description", ""))
                for i in idents if not i.startswith("network-port")]

    def who_is(self, low: int | None = None, high: int | None = None,
               timeout: float = 1.0) -> list[int]:
        """Device instances answering a Who-Is sent to the device's address."""

        async def ask() -> list[Any]:
            return await self._app.who_is(low, high, self._addr(), timeout=timeout)

        i_ams = self._run(ask(), timeout=timeout + self.timeout_s, what="who-is to")
        return sorted({int(i.iAmDeviceIdentifier[1]) for i in i_ams})

    # -- writes -----------------------------------------------------------------------------
    def write(self, identifier: str, value: float, *, priority: int = DEFAULT_PRIORITY) -> None:
        """Write ``value`` to the object's present value at ``priority`` (1..16)."""
        from bacpypes3.primitivedata import ObjectIdentifier, Real

        check_priority(priority)
        self._run(self._app.write_property(self._addr(), ObjectIdentifier(identifier),
                                           "present-value", Real(float(value)), None, priority),
                  what=f"write {value:g} at priority {priority} to", identifier=identifier)

    def write_many(self, values: Sequence[tuple[str, float | None]], *,
                   priority: int = DEFAULT_PRIORITY) -> None:
        """Write present values in order, ``None`` = relinquish, all at ``priority``: one
        WritePropertyMultiple request, or one WriteProperty per object when the device does
        not support it. An error names the first object that failed."""
        check_priority(priority)
        if self._wpm:
            try:
                self._wpm_write(values, priority)
                return
            except FieldIOError as exc:
                if isinstance(exc, FieldTimeout) or not _unsupported(exc):
                    raise
                log.info("BACnet device %s: no WritePropertyMultiple; one write per object",
                         self.address)
                self._wpm = False
        for ident, v in values:
            if v is None:
                self.relinquish(ident, priority=priority)
            else:
                self.write(ident, v, priority=priority)

    def _wpm_write(self, values: Sequence[tuple[str, float | None]], priority: int) -> None:
        from bacpypes3.apdu import WritePropertyMultipleRequest
        from bacpypes3.basetypes import PropertyIdentifier, PropertyValue, WriteAccessSpecification
        from bacpypes3.constructeddata import Any as AnyValue
        from bacpypes3.primitivedata import Null, ObjectIdentifier, Real

        specs = []
        for ident, v in values:
            pv = PropertyValue(propertyIdentifier=PropertyIdentifier("present-value"),
                               value=AnyValue(Null(()) if v is None else Real(float(v))),
                               priority=priority)
            specs.append(WriteAccessSpecification(objectIdentifier=ObjectIdentifier(ident),
                                                  listOfProperties=[pv]))
        req = WritePropertyMultipleRequest(listOfWriteAccessSpecs=specs,
                                           destination=self._addr())

        async def send() -> None:
            await self._app.request(req)

        self._run(send(), what="write-property-multiple to",
                  identifier=f"{len(values)} objects")

    def relinquish(self, identifier: str, *, priority: int = DEFAULT_PRIORITY) -> None:
        """Write null at ``priority``: the device falls back to lower priorities or its
        relinquish default."""
        from bacpypes3.primitivedata import Null, ObjectIdentifier

        check_priority(priority)
        self._run(self._app.write_property(self._addr(), ObjectIdentifier(identifier),
                                           "present-value", Null(()), None, priority),
                  what=f"relinquish priority {priority} of", identifier=identifier)

    # -- life cycle -------------------------------------------------------------------------
    def close(self) -> None:
        if self._loop.is_closed():
            return
        if self._app is not None:
            app, self._app = self._app, None
            try:
                app.close()
                self._loop.run_until_complete(asyncio.sleep(0))
            except Exception:  # noqa: BLE001 - closing: nothing left to report to
                log.debug("BACnet client: close failed", exc_info=True)
        self._loop.close()

    def __enter__(self) -> BACnetClient:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _unsupported(exc: Exception) -> bool:
    """The device rejected the service itself (reject reason or error code
    unrecognized-service, in either of bacpypes3's spellings)."""
    return "unrecognizedservice" in str(exc).replace("-", "").replace("_", "").lower()


def check_priority(priority: int) -> None:
    if isinstance(priority, bool) or not isinstance(priority, int) or not 1 <= priority <= 16:
        raise PlantError(f"priority: expected an integer 1..16 (BACnet), got {priority!r}")


def _describe(exc: BaseException) -> str:
    et = getattr(exc, "errorType", None)
    ref = getattr(exc, "firstFailedWriteAttempt", None)
    if et is not None:  # WritePropertyMultiple-Error: names the first write that failed
        at = ""
        if ref is not None and ref.objectIdentifier is not None:
            oid = ref.objectIdentifier
            at = f" at {oid[0]},{oid[1]}"
        return f"{et.errorClass}: {et.errorCode}{at}"
    cls = getattr(exc, "errorClass", None)
    code = getattr(exc, "errorCode", None) or getattr(exc, "apduAbortRejectReason", None)
    if cls is not None or code is not None:
        return f"{cls}: {code}" if cls is not None else f"{type(exc).__name__}: {code}"
    return f"{type(exc).__name__}: {exc}"
