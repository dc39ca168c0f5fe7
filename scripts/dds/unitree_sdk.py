"""Unitree's own Python SDK (PyPI unitree-sdk2 1.0.1, `unitree_sdk2py`) on
Cyclone DDS 0.10.2's Python binding, as the reference peer of randpol's
message tests (crates/randpol-go2-sdk/tests/unitree_sdk.rs and
crates/randpol-dds/tests/unitree_sdk.rs).

Run with third_party/unitree-sdk2-1.0.1/bin/python (scripts/setup-unitree-sdk.sh
writes it), never with the 11.0.1 binding on the path.

Everything about the messages comes from Unitree's classes: this module
only walks their declarations to fill them with the leaf pattern that
randpol's tests reproduce (the same formula as unitree_go.pattern_value and
the tests' `Leaf` impls), and reaches Unitree's CRC helper.
"""

import dataclasses
import importlib
import os
import platform
import sys
import types as pytypes
import typing
from unittest import mock


def _import_sdk():
    """Imports unitree_sdk2py's subpackages without its top-level
    __init__.py: in the 1.0.1 wheel that file imports a `b2` subpackage the
    wheel does not ship, so `import unitree_sdk2py.<anything>` fails. An
    empty package object on the installed folder lets the subpackages
    (idl, core, utils) load as they are."""
    if "unitree_sdk2py" in sys.modules:
        return
    spec = importlib.util.find_spec("unitree_sdk2py")
    if spec is None or not spec.submodule_search_locations:
        raise SystemExit("unitree_sdk2py is not importable: run scripts/setup-unitree-sdk.sh "
                         "and use third_party/unitree-sdk2-1.0.1/bin/python")
    package = pytypes.ModuleType("unitree_sdk2py")
    package.__path__ = list(spec.submodule_search_locations)
    package.__file__ = os.path.join(package.__path__[0], "__init__.py")
    sys.modules["unitree_sdk2py"] = package


_import_sdk()

import cyclonedds.idl.types as t  # noqa: E402
from unitree_sdk2py.idl.unitree_api.msg import dds_ as api  # noqa: E402
from unitree_sdk2py.idl.unitree_go.msg import dds_ as go  # noqa: E402
from unitree_sdk2py.utils import crc as _crc  # noqa: E402

PRIMITIVES = (t.uint8, t.int8, t.uint16, t.int16, t.uint32, t.int32, t.float32)


def _resolve(kind):
    """Unitree's classes name nested types by dotted string."""
    if isinstance(kind, str):
        module, name = kind.rsplit(".", 1)
        return getattr(importlib.import_module(module), name)
    return kind


def _shape(annotation):
    """(element type, count, is_array) of a field's annotation."""
    if any(annotation == p for p in PRIMITIVES):
        return annotation, 1, False
    if isinstance(annotation, (str, type)):
        return _resolve(annotation), 1, False
    holder = typing.get_args(annotation)[1]  # Annotated[Sequence[T], ArrayHolder]
    return _resolve(holder.subtype), holder.length, True


def pattern_value(kind, k):
    """Leaf number k (1-based) of the pattern filling; the same formula as
    the `Leaf` impls of randpol's tests."""
    if kind == t.uint8:
        return (k * 37 + 11) % 256
    if kind == t.int8:
        return (k * 37 + 11) % 256 - 128
    if kind == t.uint16:
        return (k * 1009 + 7) % 65536
    if kind == t.int16:
        return (k * 1009 + 7) % 65536 - 32768
    if kind == t.uint32:
        return (k * 2654435761 + 12345) % 2**32
    if kind == t.int32:
        return (k * 2654435761 + 12345) % 2**32 - 2**31
    if kind == t.float32:
        return k * 0.5 - 100.0  # exact in f32 for these k
    raise TypeError(kind)


def _build(cls, counter, value):
    fields = {}
    for f in dataclasses.fields(cls):
        kind, n, is_array = _shape(f.type)
        items = []
        for _ in range(n):
            if any(kind == p for p in PRIMITIVES):
                counter[0] += 1
                items.append(value(kind, counter[0]))
            else:
                items.append(_build(kind, counter, value))
        fields[f.name] = items if is_array else items[0]
    return cls(**fields)


def pattern(cls):
    """An instance of Unitree's class `cls`, leaf k set to pattern_value."""
    return _build(cls, [0], pattern_value)


def zero(cls):
    return _build(cls, [0], lambda kind, _k: 0.0 if kind == t.float32 else 0)


def plain(value):
    """A sample as nested dicts and lists, for comparing values: Cyclone's
    deserializer hands octet arrays back as `bytes` where a constructed
    sample holds a list of ints."""
    if dataclasses.is_dataclass(value):
        return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple, bytes, bytearray)):
        return [plain(v) for v in value]
    return value


def crc_safe_low_state(state):
    """Unitree's CRC helper packs LowState_'s temperature and NTC octets as
    signed chars ('b' in its struct format) although the IDL declares them
    uint8, so any value above 127 makes it raise. Real readings in deg C
    stay below that; the pattern's do not, so the tests clear their top
    bit (randpol's side does the same)."""
    state.imu_state.temperature &= 0x7F
    for m in state.motor_state:
        m.temperature &= 0x7F
    state.bms_state.bq_ntc = [v & 0x7F for v in state.bms_state.bq_ntc]
    state.bms_state.mcu_ntc = [v & 0x7F for v in state.bms_state.mcu_ntc]
    state.temperature_ntc1 &= 0x7F
    state.temperature_ntc2 &= 0x7F
    return state


def unitree_crc():
    """Unitree's CRC helper (unitree_sdk2py.utils.crc.CRC). On Linux its
    constructor loads utils/lib/crc_amd64.so, which the 1.0.1 wheel does not
    contain; on any other system it computes the CRC in Python
    (CRC._crc_py) over the same packing. Telling the constructor it is not
    on Linux selects that path of Unitree's own code."""
    with mock.patch.object(platform, "system", return_value="unitree-sdk-pure-python"):
        return _crc.CRC()


# The request/response types with the values of golden.rs's RPC tests.
def request():
    return api.Request_(
        header=api.RequestHeader_(
            identity=api.RequestIdentity_(id=0x0102030405060708, api_id=1003),
            lease=api.RequestLease_(id=-7),
            policy=api.RequestPolicy_(priority=5, noreply=True),
        ),
        parameter='{"k":1}',
        binary=[1, 2, 3],
    )


def response():
    # Unitree declares Response_.binary as uint8 where randpol has i8: the
    # same bytes, 0xFF being randpol's -1.
    return api.Response_(
        header=api.ResponseHeader_(
            identity=api.RequestIdentity_(id=-2, api_id=1001),
            status=api.ResponseStatus_(code=3),
        ),
        data='{"form":"0","name":"normal"}',
        binary=[0xFF, 2],
    )
