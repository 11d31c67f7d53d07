"""The data-only FMU state format (fmus/common/state_format.py): exact round trips, and refusals that say why."""

from __future__ import annotations

import collections
import json
import math
import struct
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fmus.common import state_format as sf
from fmus.common.fmu_state import BUILD, SavedState
from fmus.common.seeded import NormalStream
from fmus.reference.slave import Reference
from fmus.wind.dryden import ChainStep
from fmus.wind.slave import Wind


def _bits(value: Any) -> Any:
    """``value`` with every float replaced by its 64 bits: equal results are equal to the bit (NaNs included)."""
    if isinstance(value, float):
        return ("f", struct.pack(">d", value))
    if isinstance(value, np.ndarray):
        return ("a", value.dtype.str, value.shape, value.tobytes())
    if isinstance(value, (list, tuple, collections.deque)):
        return (type(value).__name__, [_bits(v) for v in value], getattr(value, "maxlen", None))
    if isinstance(value, dict):
        return ("d", [(_bits(k), _bits(v)) for k, v in value.items()])
    return (type(value).__name__, value)


def _round_trip(value: Any) -> Any:
    return sf.decode(json.loads(json.dumps(sf.encode(value, "fmus"), allow_nan=False)))


NAN_NEGATIVE_PAYLOAD = struct.unpack(">d", bytes.fromhex("fff8000000000123"))[0]


def test_special_values_round_trip_to_the_bit() -> None:
    value = {
        "floats": [-0.0, 0.0, 5e-324, 1.7976931348623157e308, math.inf, -math.inf, math.nan, NAN_NEGATIVE_PAYLOAD],
        "ints": [0, -1, 2**127 + 5],  # PCG64's state is a 128-bit integer
        "tuple": (1.5, None, True, "s"),
        "deque": collections.deque([(0.1, 0.2)], maxlen=3),
        "float keys": {0.01: (1.0, 2.0), 0.02: ()},
        "$": "a dict key that looks like a tag",
        "array": np.array([[1.0, math.nan], [-0.0, math.inf]]),
        "ints array": np.arange(4, dtype=np.int64),
        "scalar": np.float64(-0.0),
    }
    back = _round_trip(value)
    assert _bits(back) == _bits(value)
    assert type(back["scalar"]) is np.float64 and back["deque"].maxlen == 3


_LEAF = st.one_of(st.none(), st.booleans(), st.integers(-(2**70), 2**70), st.floats(), st.text(max_size=8))
_TREE = st.recursive(
    _LEAF,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4),
        st.lists(inner, max_size=4).map(tuple),
        st.dictionaries(st.text(max_size=4), inner, max_size=4),
        st.dictionaries(st.floats(allow_nan=False), inner, max_size=3),
    ),
    max_leaves=20,
)


@settings(max_examples=200, deadline=None)
@given(_TREE)
def test_any_tree_of_data_round_trips_to_the_bit(value: Any) -> None:
    assert _bits(_round_trip(value)) == _bits(value)


@pytest.mark.parametrize(
    ("node", "says"),
    [
        ({"$": "exec", "code": "1"}, "a value tagged 'exec' (allowed: float, tuple"),
        ({"$": "float", "bits": "7ff8"}, "float bits '7ff8' are not 16 hex digits"),
        ({"$": "deque", "items": [1, 2], "maxlen": 1}, "a deque of 2 items has maxlen 1"),
        ({"$": "dict", "items": [[1, 2], [1, 3]]}, "a 'dict' value names a key twice"),
        ({"$": "dict", "items": [[[1], 2]]}, "a dict key of type list"),
        ({"$": "tuple", "items": [], "extra": 1}, "a 'tuple' value has keys ['extra', 'items']"),
        ({"$": "ndarray", "dtype": "|O", "shape": [1], "data": ""}, "an array of dtype '|O'"),
        ({"$": "ndarray", "dtype": "<f8", "shape": [2], "data": "AAAAAAAAAAA="}, "does not hold 16 bytes"),
        ({"$": "ndarray", "dtype": "<f8", "shape": [1], "data": "not base64!"}, "does not hold 8 bytes"),
        ({"$": "object", "class": "os.system", "attrs": {}}, "an object's class 'os.system' is not module:Name"),
        ({"$": "object", "class": "a:B", "attrs": {"__class__": 1}}, "a a:B has an attribute named '__class__'"),
        ({"$": "rng", "state": [1]}, "the state of an 'rng' value is not an object"),
    ],
)
def test_a_malformed_value_is_refused_with_what_is_wrong(node: dict, says: str) -> None:
    with pytest.raises(sf.StateFormatError) as info:
        sf.decode(node)
    assert says in str(info.value)


def test_nesting_is_bounded_both_ways() -> None:
    deep: list = []
    for _ in range(sf.MAX_DEPTH + 5):
        deep = [deep]
    with pytest.raises(sf.StateFormatError, match=f"nested more than {sf.MAX_DEPTH} deep"):
        sf.encode(deep, "fmus")
    with pytest.raises(sf.StateFormatError, match=f"values nested more than {sf.MAX_DEPTH} deep"):
        sf.decode(json.loads(json.dumps(deep)))


def _blob(**changes: Any) -> bytes:
    doc = {"format": sf.FORMAT, "version": 1, "model": "M", "build": "b", "state": {}, **changes}
    return json.dumps(doc).encode()


@pytest.mark.parametrize(
    ("blob", "says"),
    [
        (_blob(version=True), "the blob is of format version True; this FMU reads 1"),
        (_blob(format="other"), 'the blob is not a tailsitter-fmu-state (no "format"'),
        (_blob(extra=1), "the blob has keys ['build', 'extra', 'format', 'model', 'state', 'version']"),
        (_blob(state={"values": {}, "adapter": {}}), "the blob's state is not an object of values, adapter and model"),
        (b'{"format": 1, "format": 2}', "a JSON object names a key twice"),
        (b"[" + b"1" * 5000 + b"]", "the blob is not a state: Exceeds the limit (4300 digits)"),
        (b"\x80\x05N.", "the blob is a pickle"),
    ],
)
def test_a_blob_that_is_not_a_state_of_this_fmu_is_refused(blob: bytes, says: str) -> None:
    with pytest.raises(sf.StateFormatError) as info:
        sf.loads(blob, "M", "b")
    assert says in str(info.value)


def test_only_data_is_written() -> None:
    """A function, a module, a class of another package in a state: serialization refuses it, naming where."""
    for value, kind in ((print, "builtins.builtin_function_or_method"), (math, "builtins.module"), (len, "")):
        with pytest.raises(sf.StateFormatError, match=rf"^state\['f'\]: a {kind}.* cannot be serialized"):
            sf.encode({"f": value}, "fmus")
    with pytest.raises(sf.StateFormatError, match=r"^state\.most_common: a collections.Counter cannot"):
        sf.encode(collections.Counter(), "fmus", "state.most_common")
    with pytest.raises(sf.StateFormatError, match="an array of dtype object"):
        sf.encode(np.array([None]), "fmus")


# ------------------------------------------------------------------------------------ objects of the model
def test_an_object_is_made_only_where_the_live_model_holds_its_class() -> None:
    stream = NormalStream(7, 1)
    stream.take(5)
    record = sf.decode(json.loads(json.dumps(sf.encode(stream, "fmus"))))
    assert record.cls == "common.seeded:NormalStream"
    again = sf.materialize(record, NormalStream(7, 1), "fmus")
    assert type(again) is NormalStream and again.take(2000) == stream.take(2000)  # its generator's state, too
    with pytest.raises(sf.StateFormatError, match=r"^model: the model holds no common.seeded:NormalStream there"):
        sf.materialize(record, None, "fmus")
    with pytest.raises(sf.StateFormatError, match=r"^model: wind.slave:Wind is not a class"):
        sf.materialize(sf.Record("wind.slave:Wind", {}), None, "tests")  # not this FMU's package
    with pytest.raises(sf.StateFormatError, match=r"^model: common.seeded:np is not a class of this FMU"):
        sf.materialize(sf.Record("common.seeded:np", {}), None, "fmus")  # a module's name, not a class of it
    with pytest.raises(sf.StateFormatError, match=r"has the attributes \['_buffer', '_generator', '_next'\]"):
        sf.materialize(sf.Record("common.seeded:NormalStream", {"_next": 0}), NormalStream(7, 1), "fmus")
    step = sf.materialize(sf.Record("wind.dryden:ChainStep", vars(ChainStep(1.0, 2.0, 3.0, 4.0, 5.0))), None, "fmus")
    assert step == ChainStep(1.0, 2.0, 3.0, 4.0, 5.0)  # a dataclass, a value: made anywhere


def test_a_random_generator_state_is_checked_by_numpy() -> None:
    with pytest.raises(sf.StateFormatError, match=r"^model: not a state of numpy's PCG64"):
        sf.materialize(sf.RngState({"bit_generator": "MT19937"}), np.random.default_rng(1), "fmus")
    with pytest.raises(sf.StateFormatError, match="^model: the model holds no random generator there"):
        sf.materialize(sf.RngState({}), 1.0, "fmus")


def test_check_shape_holds_a_declared_state_to_the_live_models_structure() -> None:
    template = {"t": None, "k": [0.0, 0.0], "started": False}
    sf.check_shape({"t": 1.5, "k": [1.0, 2], "started": True}, template)
    for value, says in (
        ({"t": 1.0, "k": [1.0], "started": True}, "model['k']: expected a list of 2 items"),
        ({"t": "x", "k": [1.0, 2.0], "started": True}, "model['t']: 'x' is not a number"),
        ({"t": 1.0, "k": [1.0, 2.0], "started": 1}, "model['started']: 1 is not a bool"),
        ({"t": 1.0, "k": [1.0, True], "started": True}, "model['k'][1]: True is not a number"),
        ({"k": [1.0, 2.0], "started": True}, "model: expected the keys ['k', 'started', 't']"),
    ):
        with pytest.raises(sf.StateFormatError) as info:
            sf.check_shape(value, template)
        assert str(info.value) == says


# ----------------------------------------------------------------------------------- through the adapter
def _wind(steps: int) -> Wind:
    s = Wind(instance_name="w")
    vr = {name: i for i, name in enumerate(s._names)}
    s.set_real([vr["W20"]], [15.0])
    s.setup_experiment(0.0)
    s.exit_initialization_mode()
    for k in range(steps):
        s.do_step(k * 0.01, 0.01)
    return s


def _errors(s: Any) -> list[str]:
    return [m.msg for m in s.log_queue if int(m.status) >= 3]


def test_a_blob_says_whose_state_it_is_and_holds_no_code() -> None:
    s = _wind(3)
    blob = Wind._fmu_state_to_bytes(s._get_fmu_state())
    doc = json.loads(blob)
    assert (doc["format"], doc["version"], doc["model"], doc["build"]) == ("tailsitter-fmu-state", 1, "Wind", BUILD)
    turbulence = doc["state"]["model"]["field"]["attrs"]["turbulence"]
    assert turbulence["class"] == "wind.dryden:DrydenTurbulence"
    assert turbulence["attrs"]["noise"]["attrs"]["_generator"]["$"] == "rng"


def test_a_tampered_wind_state_is_refused_and_the_wind_goes_on() -> None:
    """A class swapped for another of the FMU (a Wind object where the field's generator is): refused when set."""
    a, b = _wind(5), _wind(2)
    doc = json.loads(Wind._fmu_state_to_bytes(a._get_fmu_state()))
    noise = doc["state"]["model"]["field"]["attrs"]["turbulence"]["attrs"]["noise"]
    noise["class"] = "wind.field:WindField"
    expected = _wind(2)
    state = Wind._fmu_state_from_bytes(json.dumps(doc).encode())
    assert isinstance(state, SavedState) and state.refusal is None  # well formed: checked against the model when set
    b._set_fmu_state(state)
    assert _errors(b) == [
        "Wind: fmi2SetFMUstate refused: model['field'].turbulence.noise: the model holds no wind.field:WindField "
        "there (a NormalStream); the instance keeps its state"
    ]
    outputs = list(range(len(b._names)))
    for k in range(2, 6):
        assert b.get_real(outputs) == expected.get_real(outputs)
        b.do_step(k * 0.01, 0.01)
        expected.do_step(k * 0.01, 0.01)


def test_a_state_with_other_parameters_rebuilds_the_model_or_is_refused_whole() -> None:
    """A Reference state of 'output-tracking' set into a 'state-tracking' instance: rebuilt, continues its run."""
    src = Reference(instance_name="src")
    src.set_string([src._names.index("trajectory")], ["output-tracking"])
    src.setup_experiment(0.0)
    src.exit_initialization_mode()
    src.do_step(0.0, 31.0)
    doc = json.loads(Reference._fmu_state_to_bytes(src._get_fmu_state()))
    dst = Reference(instance_name="dst")
    dst.setup_experiment(0.0)
    dst.exit_initialization_mode()
    dst._set_fmu_state(Reference._fmu_state_from_bytes(json.dumps(doc).encode()))
    x = dst._names.index("x_user")
    assert dst.get_real([x]) == [13.0] and not _errors(dst)  # (67) at 31 s
    doc["state"]["values"]["trajectory"] = "no-such-trajectory"
    dst._set_fmu_state(Reference._fmu_state_from_bytes(json.dumps(doc).encode()))
    assert _errors(dst)[-1].startswith("Reference: fmi2SetFMUstate refused: the model refuses the state's parameters")
    assert dst.values["trajectory"] == "output-tracking" and dst.get_real([x]) == [13.0]  # kept, whole
    dst.do_step(31.0, 1.0)
    assert dst.get_real([x]) == [13.0]
