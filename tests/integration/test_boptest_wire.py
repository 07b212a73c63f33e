"""Kelvin on BOPTEST's wire (``integration.boptest_wire``): a degC double written in K by our
server and read back by our client is the same double, where ``(t + 273.15) - 273.15`` is not."""

from __future__ import annotations

import json
import pickle

import numpy as np
import pytest

from semantic_mpc.integration.boptest_wire import (
    Kelvin,
    WireFloat,
    celsius,
    dumps,
    kelvin_text,
    loads,
)


def test_round_trip_is_exact_where_float_arithmetic_is_not() -> None:
    temps = np.random.default_rng(13).uniform(-40.0, 60.0, 20000)
    back = [celsius(loads(dumps({"t": Kelvin(t)}))["t"]) for t in temps]
    assert back == temps.tolist()
    # the plain conversion loses the last bits for most of them (why this module exists)
    lossy = sum((t + 273.15) - 273.15 != t for t in temps.tolist())
    assert lossy > len(temps) // 2


def test_the_text_is_a_json_number_any_client_reads() -> None:
    text = dumps({"a": Kelvin(28.303706857278883), "b": [Kelvin(-273.15), 0.5, None],
                  "c": Kelvin(float("nan")), "s": "\x00K not a marker"})
    doc = json.loads(text)  # a standard parser: numbers, the nearest doubles
    assert text.startswith('{"a":301.453706857278883,')
    assert doc["a"] == pytest.approx(301.4537068572789, abs=1e-12)
    assert doc["b"] == [0.0, 0.5, None] and doc["c"] is None
    assert doc["s"] == "\x00K not a marker"
    assert kelvin_text(20.0) == "293.15"
    with pytest.raises(ValueError):
        dumps({"x": float("nan")})


def test_wire_values_pickle_and_read_as_floats() -> None:
    w = loads('{"x": 294.15000000000000001, "n": 3}')
    assert isinstance(w["x"], WireFloat) and w["x"].text == "294.15000000000000001"
    assert w["x"] == 294.15 and isinstance(w["n"], int)
    w2 = pickle.loads(pickle.dumps(w["x"]))
    assert isinstance(w2, WireFloat) and w2.text == w["x"].text
    assert celsius(w2) == 21.000000000000000  # decimal: 294.15000000000000001 - 273.15
    assert celsius(300) == 26.85 != 300 - 273.15  # an integer, exactly too
    assert pickle.loads(pickle.dumps(Kelvin(21.5))) == Kelvin(21.5)
    assert celsius(Kelvin(21.5)) == 21.5 and float(Kelvin(0.0)) == 273.15
