"""The Go2's low-level DDS types, declared for Eclipse Cyclone DDS's Python
binding, to serve as an independent reference for randpol's Rust wire format.

The declarations follow Unitree's `unitree_go` IDL field for field (every
struct @final, keyless, registered as `unitree_go::msg::dds_::<Name>_`).
Nothing here is derived from the Rust code: the C layout used for the CRC
is computed from the C alignment rules by walking these declarations, and
the CRC is written out from its definition.

Also here: a deterministic "pattern" filling of every field, which the Rust
tests reproduce field by field (crates/randpol-dds/tests/golden.rs), so a
golden sample pins every byte offset, not only the total size.
"""

import struct
from dataclasses import dataclass, fields

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
import cyclonedds.idl.types as t

MODULE = "unitree_go.msg.dds_."


@dataclass
@final
class MotorCmd_(IdlStruct, typename=MODULE + "MotorCmd_"):
    mode: t.uint8
    q: t.float32
    dq: t.float32
    tau: t.float32
    kp: t.float32
    kd: t.float32
    reserve: t.array[t.uint32, 3]


@dataclass
@final
class BmsCmd_(IdlStruct, typename=MODULE + "BmsCmd_"):
    off: t.uint8
    reserve: t.array[t.uint8, 3]


@dataclass
@final
class LowCmd_(IdlStruct, typename=MODULE + "LowCmd_"):
    head: t.array[t.uint8, 2]
    level_flag: t.uint8
    frame_reserve: t.uint8
    sn: t.array[t.uint32, 2]
    version: t.array[t.uint32, 2]
    bandwidth: t.uint16
    motor_cmd: t.array[MotorCmd_, 20]
    bms_cmd: BmsCmd_
    wireless_remote: t.array[t.uint8, 40]
    led: t.array[t.uint8, 12]
    fan: t.array[t.uint8, 2]
    gpio: t.uint8
    reserve: t.uint32
    crc: t.uint32


@dataclass
@final
class IMUState_(IdlStruct, typename=MODULE + "IMUState_"):
    quaternion: t.array[t.float32, 4]
    gyroscope: t.array[t.float32, 3]
    accelerometer: t.array[t.float32, 3]
    rpy: t.array[t.float32, 3]
    temperature: t.uint8


@dataclass
@final
class MotorState_(IdlStruct, typename=MODULE + "MotorState_"):
    mode: t.uint8
    q: t.float32
    dq: t.float32
    ddq: t.float32
    tau_est: t.float32
    q_raw: t.float32
    dq_raw: t.float32
    ddq_raw: t.float32
    temperature: t.uint8
    lost: t.uint32
    reserve: t.array[t.uint32, 2]


@dataclass
@final
class BmsState_(IdlStruct, typename=MODULE + "BmsState_"):
    version_high: t.uint8
    version_low: t.uint8
    status: t.uint8
    soc: t.uint8
    current: t.int32
    cycle: t.uint16
    bq_ntc: t.array[t.uint8, 2]
    mcu_ntc: t.array[t.uint8, 2]
    cell_vol: t.array[t.uint16, 15]


@dataclass
@final
class LowState_(IdlStruct, typename=MODULE + "LowState_"):
    head: t.array[t.uint8, 2]
    level_flag: t.uint8
    frame_reserve: t.uint8
    sn: t.array[t.uint32, 2]
    version: t.array[t.uint32, 2]
    bandwidth: t.uint16
    imu_state: IMUState_
    motor_state: t.array[MotorState_, 20]
    bms_state: BmsState_
    foot_force: t.array[t.int16, 4]
    foot_force_est: t.array[t.int16, 4]
    tick: t.uint32
    wireless_remote: t.array[t.uint8, 40]
    bit_flag: t.uint8
    adc_reel: t.float32
    temperature_ntc1: t.uint8
    temperature_ntc2: t.uint8
    power_v: t.float32
    power_a: t.float32
    fan_frequency: t.array[t.uint16, 4]
    reserve: t.uint32
    crc: t.uint32


@dataclass
@final
class WirelessController_(IdlStruct, typename=MODULE + "WirelessController_"):
    lx: t.float32
    ly: t.float32
    rx: t.float32
    ry: t.float32
    keys: t.uint16


@dataclass
@final
class TimeSpec_(IdlStruct, typename=MODULE + "TimeSpec_"):
    sec: t.int32
    nanosec: t.uint32


@dataclass
@final
class PathPoint_(IdlStruct, typename=MODULE + "PathPoint_"):
    t_from_start: t.float32
    x: t.float32
    y: t.float32
    yaw: t.float32
    vx: t.float32
    vy: t.float32
    vyaw: t.float32


@dataclass
@final
class SportModeState_(IdlStruct, typename=MODULE + "SportModeState_"):
    stamp: TimeSpec_
    error_code: t.uint32
    imu_state: IMUState_
    mode: t.uint8
    progress: t.float32
    gait_type: t.uint8
    foot_raise_height: t.float32
    position: t.array[t.float32, 3]
    body_height: t.float32
    velocity: t.array[t.float32, 3]
    yaw_speed: t.float32
    range_obstacle: t.array[t.float32, 4]
    foot_force: t.array[t.int16, 4]
    foot_position_body: t.array[t.float32, 12]
    foot_speed_body: t.array[t.float32, 12]
    path_point: t.array[PathPoint_, 10]


# ---- Walking the declarations --------------------------------------------

# struct format code and size of each primitive
PRIMITIVES = {
    t.uint8: ("B", 1),
    t.int8: ("b", 1),
    t.uint16: ("H", 2),
    t.int16: ("h", 2),
    t.uint32: ("I", 4),
    t.int32: ("i", 4),
    t.float32: ("f", 4),
}


def _shape(annotation):
    """(element type, count) of a field's annotation; count 1 for a scalar."""
    if annotation in PRIMITIVES or isinstance(annotation, type):
        return annotation, 1
    # cyclonedds's array[T, n] annotation: Annotated[Sequence[T], ArrayHolder]
    holder = annotation.__metadata__[0]
    return holder.subtype, holder.length


def leaves(cls):
    """Every primitive leaf of `cls` in wire order: (path, primitive type)."""
    out = []
    for f in fields(cls):
        kind, n = _shape(f.type)
        for i in range(n):
            path = f.name if n == 1 else f"{f.name}[{i}]"
            if kind in PRIMITIVES:
                out.append((path, kind))
            else:
                out.extend((f"{path}.{p}", k) for p, k in leaves(kind))
    return out


def pattern_value(kind, k):
    """The value of leaf number k (1-based) in the pattern filling."""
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


def _build(cls, counter):
    values = {}
    for f in fields(cls):
        kind, n = _shape(f.type)
        items = []
        for _ in range(n):
            if kind in PRIMITIVES:
                counter[0] += 1
                items.append(pattern_value(kind, counter[0]))
            else:
                items.append(_build(kind, counter))
        values[f.name] = items[0] if n == 1 and f.type is kind else items
    return cls(**values)


def pattern(cls):
    """An instance of `cls` with leaf number k set to pattern_value(kind, k)."""
    return _build(cls, [0])


def zero(cls):
    """An instance of `cls` with every field zero."""
    values = {}
    for f in fields(cls):
        kind, n = _shape(f.type)
        item = (lambda: 0.0 if kind == t.float32 else 0) if kind in PRIMITIVES else (lambda: zero(kind))
        values[f.name] = item() if n == 1 and f.type is kind else [item() for _ in range(n)]
    return cls(**values)


# ---- The C layout and the CRC ----------------------------------------------


def _c_align(cls):
    return max(PRIMITIVES[k][1] if k in PRIMITIVES else _c_align(k) for k in (_shape(f.type)[0] for f in fields(cls)))


def _c_write(obj, out):
    """Appends obj's C struct bytes (natural alignment, zero padding) to out."""
    start = len(out)
    for f in fields(type(obj)):
        kind, n = _shape(f.type)
        value = getattr(obj, f.name)
        items = [value] if n == 1 and f.type is kind else list(value)
        for item in items:
            if kind in PRIMITIVES:
                code, size = PRIMITIVES[kind]
                out.extend(b"\0" * (-(len(out) - start) % size))
                out.extend(struct.pack("<" + code, item))
            else:
                out.extend(b"\0" * (-(len(out) - start) % _c_align(kind)))
                _c_write(item, out)
    out.extend(b"\0" * (-(len(out) - start) % _c_align(type(obj))))


def c_layout(obj):
    out = bytearray()
    _c_write(obj, out)
    return bytes(out)


def _crc_bitwise(words):
    """The checksum's definition: CRC-32 with polynomial 0x04C11DB7, initial
    value 0xFFFFFFFF, no reflection, no final XOR, each 32-bit word fed most
    significant bit first."""
    crc = 0xFFFFFFFF
    for word in words:
        for bit in range(31, -1, -1):
            top = crc & 0x80000000
            crc = (crc << 1) & 0xFFFFFFFF
            if top:
                crc ^= 0x04C11DB7
            if (word >> bit) & 1:
                crc ^= 0x04C11DB7
    return crc


def _table():
    table = []
    for byte in range(256):
        crc = byte << 24
        for _ in range(8):
            crc = ((crc << 1) ^ 0x04C11DB7 if crc & 0x80000000 else crc << 1) & 0xFFFFFFFF
        table.append(crc)
    return table


_TABLE = _table()


def _crc_bytewise(data):
    """The same CRC a byte at a time over the words' big-endian bytes (the
    usual table-driven CRC-32/MPEG-2), about 30 times faster in Python."""
    crc = 0xFFFFFFFF
    for b in data:
        crc = ((crc << 8) & 0xFFFFFFFF) ^ _TABLE[(crc >> 24) ^ b]
    return crc


def unitree_crc(obj, bitwise=False):
    """Unitree's checksum of a LowCmd_ or LowState_ over its C layout's
    little-endian 32-bit words, all but the last (the crc field itself)."""
    c = c_layout(obj)[:-4]
    words = [w for (w,) in struct.iter_unpack("<I", c)]
    if bitwise:
        return _crc_bitwise(words)
    return _crc_bytewise(struct.pack(f">{len(words)}I", *words))
