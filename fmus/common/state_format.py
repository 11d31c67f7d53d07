"""The serialized FMU state (fmi2SerializeFMUstate / fmi2DeSerializeFMUstate, FMI 2.0 sec 2.1.8): data only.

A saved state is a file users move between machines, so its bytes are untrusted: they are parsed as JSON
and checked against a schema, never unpickled or evaluated. A blob is UTF-8 JSON::

    {"format": "tailsitter-fmu-state", "version": 1, "model": "<modelIdentifier>",
     "build": "<the FMU's package, ts_<model>_<sources hash>>", "state": {"values", "adapter", "model"}}

and is refused unless format, version, model and build are this FMU's (a state moves between instances of
one build, on any machine), it is at most :data:`MAX_BYTES` long and nested at most :data:`MAX_DEPTH` deep.
Values use JSON's types, plus tagged objects ``{"$": tag, ...}``:

- ``float``: a non-finite float64, ``bits`` its 16 hex digits (finite floats are JSON numbers, written with
  ``repr``: both round-trip to the bit);
- ``tuple``, ``deque`` (``items``, ``maxlen``), ``dict`` (``items``: key-value pairs, for keys that are not
  strings);
- ``ndarray``: ``dtype`` (one of :data:`DTYPES`), ``shape``, ``data`` (base64 of the little-endian bytes),
  ``scalar`` for a numpy scalar;
- ``rng``: a numpy Generator, ``state`` its bit generator's state (numpy checks it when it is set);
- ``object``: an object of the FMU's own classes, ``class`` (``module:Name`` below the FMU's package) and
  ``attrs``. It is decoded as a :class:`Record`, and only :func:`materialize` makes an object of it, without
  running any of the class's code, where the live model holds an object of that class, or anywhere for a
  dataclass (a value type).
"""

from __future__ import annotations

import base64
import binascii
import collections
import dataclasses
import json
import math
import re
import struct
import sys
from typing import Any

import numpy as np

FORMAT = "tailsitter-fmu-state"
VERSION = 1
#: Largest blob read or written: 32 MiB (a Sensors state at its largest delay, 100 000 steps, is about 10 MB).
MAX_BYTES = 32 * 2**20
#: Deepest nesting of values in a blob (the models' states nest about 8 deep).
MAX_DEPTH = 40
#: Array dtypes a state may hold (numpy's ``dtype.str``).
DTYPES = ("<f8", "<f4", "<i8", "<i4", "|b1")

_CLASS = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)*:[A-Za-z_]\w*")
_ADAPTER = {"_dirty": "Boolean", "_ready": "Boolean", "_initialized": "Boolean", "start_time": "Real"}


class StateFormatError(ValueError):
    """A state that cannot be written or read: one line saying what is wrong and where."""


@dataclasses.dataclass(frozen=True)
class Record:
    """An ``object`` of a blob, not built: the class it names (``module:Name``) and its attributes."""

    cls: str
    attrs: dict[str, Any]


@dataclasses.dataclass(frozen=True)
class RngState:
    """An ``rng`` of a blob: the state of a numpy bit generator, set only onto the live model's kind."""

    state: dict[str, Any]


def _short(text: object, limit: int = 40) -> str:
    """``repr`` of a value of the blob for a message, cut to ``limit`` characters."""
    r = repr(text)
    return r if len(r) <= limit else r[: limit - 3] + "..."


# -------------------------------------------------------------------------------------------- writing
def encode(value: Any, root: str, path: str = "state", depth: int = 0) -> Any:
    """``value`` as JSON data (see the module docstring); ``root`` is the FMU's package, whose objects it may hold."""
    if depth > MAX_DEPTH:
        raise StateFormatError(f"{path}: nested more than {MAX_DEPTH} deep (a cycle?)")
    down = depth + 1
    if value is None or isinstance(value, (bool, str)):
        return value
    kind = type(value)
    if kind is int:
        return value
    if kind is float:
        return value if math.isfinite(value) else {"$": "float", "bits": struct.pack(">d", value).hex()}
    if kind is list:
        return [encode(v, root, f"{path}[{i}]", down) for i, v in enumerate(value)]
    if kind is tuple or kind is collections.deque:
        items = [encode(v, root, f"{path}[{i}]", down) for i, v in enumerate(value)]
        return (
            {"$": "tuple", "items": items} if kind is tuple else {"$": "deque", "items": items, "maxlen": value.maxlen}
        )
    if kind is dict:
        if all(type(k) is str for k in value) and "$" not in value:
            return {k: encode(v, root, f"{path}[{k!r}]", down) for k, v in value.items()}
        items = [[encode(k, root, path, down), encode(v, root, f"{path}[{k!r}]", down)] for k, v in value.items()]
        return {"$": "dict", "items": items}
    if isinstance(value, (np.ndarray, np.generic)):
        array = np.asarray(value)
        dtype = array.dtype.newbyteorder("<") if array.dtype.byteorder == ">" else array.dtype
        if dtype.str not in DTYPES:
            raise StateFormatError(f"{path}: an array of dtype {array.dtype} (allowed: {', '.join(DTYPES)})")
        data = base64.b64encode(np.ascontiguousarray(array, dtype=dtype).tobytes()).decode("ascii")
        out = {"$": "ndarray", "dtype": dtype.str, "shape": list(array.shape), "data": data}
        return {**out, "scalar": True} if isinstance(value, np.generic) else out
    if isinstance(value, np.random.Generator):
        return {"$": "rng", "state": encode(value.bit_generator.state, root, f"{path}.bit_generator", down)}
    module = kind.__module__
    if (
        (module == root or module.startswith(root + "."))
        and hasattr(value, "__dict__")
        and "." not in kind.__qualname__
    ):
        attrs = {k: encode(v, root, f"{path}.{k}", down) for k, v in vars(value).items()}
        return {"$": "object", "class": f"{module[len(root) + 1 :]}:{kind.__qualname__}", "attrs": attrs}
    raise StateFormatError(f"{path}: a {module}.{kind.__qualname__} cannot be serialized (not data of the model)")


def dumps(model: str, build: str, state: dict[str, Any], root: str) -> bytes:
    """The blob of ``state`` (``values``, ``adapter``, ``model``) of FMU ``model`` of build ``build``."""
    doc = {"format": FORMAT, "version": VERSION, "model": model, "build": build, "state": encode(state, root)}
    blob = json.dumps(doc, allow_nan=False, separators=(",", ":")).encode("utf-8")
    if len(blob) > MAX_BYTES:
        raise StateFormatError(f"the state has {len(blob)} bytes serialized, more than the limit of {MAX_BYTES}")
    return blob


# -------------------------------------------------------------------------------------------- reading
def _no_constant(name: str) -> None:
    raise StateFormatError(f"{name} is not JSON (a non-finite float is written as a tagged bits value)")


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out = dict(pairs)
    if len(out) != len(pairs):
        raise StateFormatError("a JSON object names a key twice")
    return out


def _fields(node: dict[str, Any], tag: str, required: set[str], optional: set[str] = frozenset()) -> None:  # type: ignore[assignment]
    keys = set(node) - {"$"}
    if not required <= keys <= required | optional:
        raise StateFormatError(f"a {tag!r} value has keys {sorted(keys)}, expected {sorted(required | optional)}")


def _key(value: Any) -> Any:
    """A decoded dict key: a number, a string, None or a tuple of them (hashable data)."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, tuple) and all(_key(v) is v for v in value):
        return value
    raise StateFormatError(f"a dict key of type {type(value).__name__} (allowed: numbers, strings, tuples)")


def decode(node: Any, depth: int = 0) -> Any:
    """A value of a parsed blob (module docstring), checked; raises :class:`StateFormatError`."""
    if depth > MAX_DEPTH:
        raise StateFormatError(f"values nested more than {MAX_DEPTH} deep")
    down = depth + 1
    if node is None or isinstance(node, (bool, int, float, str)):
        return node
    if isinstance(node, list):
        return [decode(v, down) for v in node]
    if "$" not in node:
        return {k: decode(v, down) for k, v in node.items()}
    tag = node["$"]
    if tag == "float":
        _fields(node, tag, {"bits"})
        bits = node["bits"]
        if not (isinstance(bits, str) and re.fullmatch(r"[0-9a-f]{16}", bits)):
            raise StateFormatError(f"float bits {_short(bits)} are not 16 hex digits")
        return struct.unpack(">d", bytes.fromhex(bits))[0]
    if tag in ("tuple", "deque", "dict"):
        _fields(node, tag, {"items"}, {"maxlen"} if tag == "deque" else set())
        items = node["items"]
        if not isinstance(items, list):
            raise StateFormatError(f"the items of a {tag!r} value are not a list")
        if tag == "tuple":
            return tuple(decode(v, down) for v in items)
        if tag == "deque":
            maxlen = node.get("maxlen")
            if not (maxlen is None or (type(maxlen) is int and len(items) <= maxlen)):
                raise StateFormatError(f"a deque of {len(items)} items has maxlen {_short(maxlen)}")
            return collections.deque((decode(v, down) for v in items), maxlen=maxlen)
        if not all(isinstance(p, list) and len(p) == 2 for p in items):
            raise StateFormatError("the items of a 'dict' value are not key-value pairs")
        out = {_key(decode(k, down)): decode(v, down) for k, v in items}
        if len(out) != len(items):
            raise StateFormatError("a 'dict' value names a key twice")
        return out
    if tag == "ndarray":
        return _array(node)
    if tag == "rng":
        _fields(node, tag, {"state"})
        state = decode(node["state"], down)
        if not isinstance(state, dict):
            raise StateFormatError("the state of an 'rng' value is not an object")
        return RngState(state)
    if tag == "object":
        _fields(node, tag, {"class", "attrs"})
        cls, attrs = node["class"], node["attrs"]
        if not (isinstance(cls, str) and len(cls) <= 200 and _CLASS.fullmatch(cls)):
            raise StateFormatError(f"an object's class {_short(cls)} is not module:Name")
        if not isinstance(attrs, dict) or "$" in attrs:
            raise StateFormatError(f"the attributes of a {cls} are not an object")
        bad = [k for k in attrs if not k.isidentifier() or k.startswith("__")]
        if bad:
            raise StateFormatError(f"a {cls} has an attribute named {_short(bad[0])}")
        return Record(cls, {k: decode(v, down) for k, v in attrs.items()})
    raise StateFormatError(f"a value tagged {_short(tag)} (allowed: float, tuple, deque, dict, ndarray, rng, object)")


def _array(node: dict[str, Any]) -> np.ndarray | np.generic:
    _fields(node, "ndarray", {"dtype", "shape", "data"}, {"scalar"})
    dtype, shape, data, scalar = node["dtype"], node["shape"], node["data"], node.get("scalar", False)
    if dtype not in DTYPES:
        raise StateFormatError(f"an array of dtype {_short(dtype)} (allowed: {', '.join(DTYPES)})")
    if not (isinstance(shape, list) and len(shape) <= 8 and all(type(n) is int and 0 <= n <= MAX_BYTES for n in shape)):
        raise StateFormatError(f"an array's shape {_short(shape)} is not a list of at most 8 sizes")
    if scalar is not False and not (scalar is True and shape == []):
        raise StateFormatError("a numpy scalar has shape []")
    try:
        raw = base64.b64decode(data, validate=True) if isinstance(data, str) else None
    except binascii.Error:
        raw = None
    size = math.prod(shape) * np.dtype(dtype).itemsize
    if raw is None or len(raw) != size:
        raise StateFormatError(f"an array of shape {shape} and dtype {dtype} does not hold {size} bytes of base64")
    array = np.frombuffer(raw, dtype=dtype).reshape(shape).copy()
    return array[()] if scalar else array


def loads(blob: bytes, model: str, build: str) -> dict[str, Any]:
    """The ``state`` of a blob of FMU ``model``, build ``build``; raises :class:`StateFormatError` otherwise."""
    if len(blob) > MAX_BYTES:
        raise StateFormatError(f"the blob has {len(blob)} bytes, more than the limit of {MAX_BYTES}")
    if blob[:1] == b"\x80":
        raise StateFormatError(
            "the blob is a pickle (the format of earlier builds), which is never read: it can run code"
        )
    try:
        doc = json.loads(blob.decode("utf-8"), parse_constant=_no_constant, object_pairs_hook=_no_duplicates)
    except UnicodeDecodeError as exc:
        raise StateFormatError(f"the blob is not UTF-8 text (byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise StateFormatError(f"the blob is not JSON ({exc.msg} at byte {exc.pos})") from None
    except RecursionError:
        raise StateFormatError("the blob nests values too deep") from None
    except ValueError as exc:  # _no_constant, _no_duplicates, integers of more than 4300 digits
        raise StateFormatError(f"the blob is not a state: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise StateFormatError(f'the blob is not a {FORMAT} (no "format": "{FORMAT}")')
    if doc.get("version") != VERSION or type(doc.get("version")) is not int:
        raise StateFormatError(f"the blob is of format version {_short(doc.get('version'))}; this FMU reads {VERSION}")
    if set(doc) != {"format", "version", "model", "build", "state"}:
        raise StateFormatError(
            f"the blob has keys {_short(sorted(doc), 120)}, expected format, version, model, build, state"
        )
    if doc["model"] != model:
        raise StateFormatError(f"the blob is a state of {_short(doc['model'])}, not of {model}")
    if doc["build"] != build:
        raise StateFormatError(
            f"the blob is a state of build {_short(doc['build'])} of {model}, this FMU is build {build}: "
            "a state moves only between builds of the same sources"
        )
    state = decode(doc["state"])
    if not isinstance(state, dict) or set(state) != {"values", "adapter", "model"}:
        raise StateFormatError("the blob's state is not an object of values, adapter and model")
    if not isinstance(state["values"], dict) or not isinstance(state["adapter"], dict):
        raise StateFormatError("the blob's values and adapter are not objects")
    return state


# ------------------------------------------------------------------------------------------- checking
def _is_kind(value: Any, kind: str) -> bool:
    """Is ``value`` one of an FMI variable of type ``kind`` (Real, Integer, Boolean, String)?"""
    if kind == "Real":
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == "Integer":
        return type(value) is int
    return isinstance(value, bool) if kind == "Boolean" else isinstance(value, str)


def check_values(values: dict[str, Any], kinds: dict[str, str]) -> None:
    """Every port of ``kinds`` (name -> FMI type), and no other, holds a value of its type."""
    if set(values) != set(kinds):
        unknown, missing = sorted(set(values) - set(kinds)), sorted(set(kinds) - set(values))
        what = f"no variable {_short(unknown[0])}" if unknown else f"no value for {missing[0]}"
        raise StateFormatError(f"the state's values do not fit this FMU: it has {what}")
    for name, value in values.items():
        if not _is_kind(value, kinds[name]):
            raise StateFormatError(f"the state's {name} = {_short(value)} is not a {kinds[name]}")


def check_adapter(adapter: dict[str, Any], has_model: bool) -> None:
    """The adapter's flags (PortSlave._ADAPTER_STATE): booleans, a start time, a refusal or None."""
    if set(adapter) != {*_ADAPTER, "refusal"}:
        raise StateFormatError(f"the state's adapter has keys {_short(sorted(adapter), 120)}")
    for name, kind in _ADAPTER.items():
        if not _is_kind(adapter[name], kind):
            raise StateFormatError(f"the state's adapter {name} = {_short(adapter[name])} is not a {kind}")
    if not (adapter["refusal"] is None or isinstance(adapter["refusal"], str)):
        raise StateFormatError("the state's adapter refusal is neither text nor null")
    if has_model and not adapter["_ready"]:
        raise StateFormatError("the state holds a model's state but says the model is not built")


def check_shape(value: Any, template: Any, path: str = "model") -> None:
    """``value`` has the structure of ``template``, the live model's own state (:meth:`model_state`).

    Same dict keys, list and tuple lengths, array shapes and dtypes; a number (or None, which a model uses
    for "not yet") where the template has a number or None; a boolean, a string where it has one.
    """
    if isinstance(template, dict):
        if not (isinstance(value, dict) and set(value) == set(template)):
            raise StateFormatError(f"{path}: expected the keys {sorted(map(str, template))}")
        for k in template:
            check_shape(value[k], template[k], f"{path}[{k!r}]")
    elif isinstance(template, (list, tuple)):
        if type(value) is not type(template) or len(value) != len(template):
            raise StateFormatError(f"{path}: expected a {type(template).__name__} of {len(template)} items")
        for i, (v, t) in enumerate(zip(value, template, strict=True)):
            check_shape(v, t, f"{path}[{i}]")
    elif isinstance(template, np.ndarray):
        if not (isinstance(value, np.ndarray) and value.shape == template.shape and value.dtype == template.dtype):
            raise StateFormatError(f"{path}: expected an array of shape {template.shape} and dtype {template.dtype}")
    elif template is None or _is_kind(template, "Real") and not isinstance(template, bool):
        if not (value is None or _is_kind(value, "Real")):
            raise StateFormatError(f"{path}: {_short(value)} is not a number")
    elif isinstance(template, (bool, str)):
        if type(value) is not type(template):
            raise StateFormatError(f"{path}: {_short(value)} is not a {type(template).__name__}")
    else:
        raise StateFormatError(f"{path}: the model's state holds a {type(template).__name__}, not data")


def _resolve(name: str, root: str, path: str) -> type:
    """The class ``module:Name`` of the FMU's package ``root``, as imported already (nothing is imported)."""
    module_name, cls_name = name.split(":")
    module = sys.modules.get(f"{root}.{module_name}")
    cls = vars(module).get(cls_name) if module is not None else None
    if not (isinstance(cls, type) and cls.__module__ == module.__name__):  # type: ignore[union-attr]
        raise StateFormatError(f"{path}: {name} is not a class of this FMU")
    return cls


def materialize(value: Any, live: Any, root: str, path: str = "model") -> Any:
    """``value`` with its :class:`Record` and :class:`RngState` made objects, checked against ``live``.

    ``live`` is the live model's value at the same place (None where it has none). A record becomes an
    object only of a class of the FMU's package ``root``, and only where ``live`` is an object of that class
    (with the same attribute names), or anywhere for a dataclass (its fields). The object is made as copy
    and pickle make one, ``object.__new__`` and its ``__dict__``: no code of the class runs.
    """
    if isinstance(value, Record):
        cls = _resolve(value.cls, root, path)
        if type(live) is cls:
            names = set(vars(live))
        elif dataclasses.is_dataclass(cls):
            names = {f.name for f in dataclasses.fields(cls)}
        else:
            raise StateFormatError(f"{path}: the model holds no {value.cls} there (a {type(live).__name__})")
        if set(value.attrs) != names:
            raise StateFormatError(f"{path}: a {value.cls} has the attributes {sorted(names)}")
        try:
            obj = object.__new__(cls)
            inner = vars(live) if type(live) is cls else {}
            vars(obj).update({k: materialize(v, inner.get(k), root, f"{path}.{k}") for k, v in value.attrs.items()})
        except TypeError as exc:  # a class object.__new__ cannot make, or without a __dict__
            raise StateFormatError(f"{path}: a {value.cls} cannot be restored ({exc})") from None
        return obj
    if isinstance(value, RngState):
        if not isinstance(live, np.random.Generator):
            raise StateFormatError(f"{path}: the model holds no random generator there")
        bits = type(live.bit_generator)()
        try:
            bits.state = value.state
        except (TypeError, ValueError, KeyError) as exc:
            raise StateFormatError(f"{path}: not a state of numpy's {type(bits).__name__} ({exc})") from None
        return np.random.Generator(bits)
    if isinstance(value, (list, tuple, collections.deque)):
        twins = list(live) if type(live) is type(value) else []
        items = [
            materialize(v, twins[i] if i < len(twins) else None, root, f"{path}[{i}]") for i, v in enumerate(value)
        ]
        if isinstance(value, collections.deque):
            return collections.deque(items, maxlen=value.maxlen)
        return tuple(items) if isinstance(value, tuple) else items
    if isinstance(value, dict):
        twins = live if isinstance(live, dict) else {}
        return {k: materialize(v, twins.get(k), root, f"{path}[{k!r}]") for k, v in value.items()}
    return value
