"""
The struct-built CDR of the per-sample messages against rclpy's own (de)serialization.

The reference bytes come from ``rclpy.serialization.serialize_message`` of the
message object :mod:`uuv_msgs_py.messages` builds. rmw_fastrtps leaves the
alignment padding uninitialised (its bytes vary from call to call), so the
comparison is byte for byte on every data byte, and the padding positions,
found by an independent walk over the message's introspected fields, must be
zero in the fast form.
"""

from __future__ import annotations

import math
import struct

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, WrenchStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import TimeReference
from std_msgs.msg import String
from uuv_msgs_py import cdr, messages, names

_SIZES = {
    'boolean': 1,
    'octet': 1,
    'uint8': 1,
    'int8': 1,
    'char': 1,
    'int16': 2,
    'uint16': 2,
    'int32': 4,
    'uint32': 4,
    'float': 4,
    'int64': 8,
    'uint64': 8,
    'double': 8,
}


def _padding(msg, pos: int = 0, out: list[int] | None = None) -> tuple[int, list[int]]:
    """Walk ``msg``'s fields in CDR order: (body length, padding offsets); rosidl introspection."""
    out = [] if out is None else out

    def align(p: int, size: int) -> int:
        while p % size:
            out.append(p)
            p += 1
        return p

    for field, typ in msg.get_fields_and_field_types().items():
        value = getattr(msg, field)
        if typ == 'string':
            pos = align(pos, 4) + 4 + len(value.encode()) + 1
        elif '[' in typ and typ.split('[')[0] in _SIZES:  # fixed-size primitive array
            base = typ.split('[')[0]
            pos = align(pos, _SIZES[base]) + _SIZES[base] * len(value)
        elif typ in _SIZES:
            pos = align(pos, _SIZES[typ]) + _SIZES[typ]
        else:  # nested message
            pos, _ = _padding(value, pos, out)
    return pos, out


def _check_bytes(fast: bytes, msg) -> None:
    ref = serialize_message(msg)
    body_len, pad = _padding(msg)
    assert len(fast) == len(ref) == 4 + body_len
    assert fast[:4] == cdr.CDR_HEADER == ref[:4]
    pad_abs = {4 + p for p in pad}
    assert all(fast[p] == 0 for p in pad_abs)
    data = [k for k in range(len(ref)) if k not in pad_abs]
    assert bytes(fast[k] for k in data) == bytes(ref[k] for k in data)
    # And rclpy reads the fast bytes back as the same message.
    assert deserialize_message(fast, type(msg)) == msg


def test_rmw_padding_is_really_uninitialised_or_zero():
    """Documents why padding is masked: only padding may differ between two serializations."""
    msg = messages.odometry(10, 1.25, [1.0, 2.0, 3.0], [4.0, 5.0, 6.0])
    _, pad = _padding(msg)
    a, b = serialize_message(msg), serialize_message(msg)
    assert [k for k in range(len(a)) if a[k] != b[k] and (k - 4) not in pad] == []


VEHICLES = (1, 3, 10, 123)  # 16-, 17- and 18-byte frame ids: every padding case after the strings
TIMES = (0.0, 0.01, 4.0, 17.33, 1234.56789, 3e5 + 1e-9)
STATES = [
    ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
    ([-8.0, 8.0, 0.4], [0.3, -0.2, 0.05], [1.5, -2.0, 0.1]),
    ([1e5, -3.25e4, -3.0], [-2.5, 1e-300, -0.7], [-800.0, 800.0, -400.0]),
    ([1.0, 2.0, math.pi - 1e-12], [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]),
    ([1.0, 2.0, 7.5], [-0.0, 0.0, -0.0], [1e-12, -1e-12, 3.0]),
]


@pytest.mark.parametrize('i', VEHICLES)
@pytest.mark.parametrize('t', TIMES)
def test_odometry_bytes_and_parse(i, t):
    for eta, nu, _ in STATES:
        msg = messages.odometry(i, t, eta, nu)
        fast = cdr.odometry_cdr(cdr.odometry_cdr_prefix(i), t, eta, nu)
        _check_bytes(fast, msg)
        stamp, e, n = cdr.odometry_from_cdr(serialize_message(msg))
        e_ref, n_ref = messages.odometry_arrays(msg)
        assert stamp == messages.stamp_ns(msg.header.stamp)
        assert np.array_equal(e, e_ref) and np.array_equal(n, n_ref)
        # numpy rows (what the plant holds) give the same bytes as Python floats
        assert cdr.odometry_cdr(cdr.odometry_cdr_prefix(i), t, np.array(eta), np.array(nu)) == fast


@pytest.mark.parametrize('i', VEHICLES)
@pytest.mark.parametrize('t', TIMES)
def test_accel_and_wrench_bytes_and_parse(i, t):
    prefix = cdr.stamped_cdr_prefix(names.base_frame(i))
    for _, _, v in STATES:
        for make, make_cdr, read_cdr, read, typ in (
            (
                messages.accel,
                cdr.accel_cdr,
                cdr.accel_from_cdr,
                messages.accel_array,
                AccelStamped,
            ),
            (
                messages.wrench,
                cdr.wrench_cdr,
                cdr.wrench_from_cdr,
                messages.wrench_array,
                WrenchStamped,
            ),
        ):
            msg = make(i, t, v)
            assert isinstance(msg, typ)
            _check_bytes(make_cdr(prefix, t, v), msg)
            stamp, arr = read_cdr(serialize_message(msg))
            assert stamp == messages.stamp_ns(msg.header.stamp)
            assert np.array_equal(arr, read(msg))


@pytest.mark.parametrize('i', VEHICLES)
@pytest.mark.parametrize('source', ['ready', 'done', '', 'x', 'abcd'])
def test_sync_bytes_and_parse(i, source):
    for t, tw in ((0.0, 0.0), (4.0, 3.99), (1234.56789, 17.33)):
        msg = messages.sync_message(i, t, tw, source)
        assert isinstance(msg, TimeReference)
        _check_bytes(cdr.sync_cdr(i, t, tw, source), msg)
        stamp, ref, src = cdr.sync_from_cdr(serialize_message(msg))
        assert (stamp, ref, src) == (
            messages.stamp_ns(msg.header.stamp),
            messages.stamp_ns(msg.time_ref),
            source,
        )


@pytest.mark.parametrize('frame', ['', 'uuv_1', 'abc'])
@pytest.mark.parametrize('source', ['recorder', '', 'xy'])
def test_time_reference_bytes(frame, source):
    """The recorder's progress report (/recorder/taken) against rclpy's own bytes."""
    for stamp_ns, ref_ns in ((0, 1_000_000_000), (12_340_000_000, 0), (5, 3_000_000_007)):
        msg = TimeReference(source=source)
        msg.header.frame_id = frame
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.time_ref.sec, msg.time_ref.nanosec = divmod(ref_ns, 1_000_000_000)
        _check_bytes(cdr.time_reference_cdr(stamp_ns, frame, ref_ns, source), msg)
        assert cdr.sync_from_cdr(serialize_message(msg)) == (stamp_ns, ref_ns, source)


@pytest.mark.parametrize('i', VEHICLES)
@pytest.mark.parametrize('cause', ['initial', 'chi>=L', 'time', ''])
def test_trigger_event_bytes(i, cause):
    """The controller's trigger events as CDR bytes read back as messages.trigger_event's."""
    for args in ((0.0, 1, 0.5, 10.0, 0.0, 0.0), (12.34, 17, -3.25e4, 1e-3, 0.51, 123.456),
                 (3e5 + 1e-9, 1234, float('nan'), 5.0, 1.0, float('inf'))):
        t, index, chi, L, inter, e0 = args
        msg = messages.trigger_event(i, t, index, chi, L, inter, e0, cause)
        fast = cdr.trigger_event_cdr(i, t, index, chi, L, inter, e0, cause)
        ref = serialize_message(msg)
        assert len(fast) == len(ref) and fast[:4] == cdr.CDR_HEADER
        assert deserialize_message(fast, DiagnosticArray) == msg


@pytest.mark.parametrize('sizes', [[], [1], [724, 96, 724, 96], [3, 0, 5]])
def test_bundle_bytes_and_parts(sizes):
    """/plant/samples: a std_msgs/UInt8MultiArray rclpy reads, its parts given back exactly."""
    from std_msgs.msg import UInt8MultiArray

    parts = [bytes((k * 7 + j) % 256 for j in range(n)) for k, n in enumerate(sizes)]
    data = cdr.bundle_cdr(parts)
    msg = deserialize_message(data, UInt8MultiArray)
    assert msg.layout.dim == [] and msg.layout.data_offset == 0
    assert bytes(msg.data) == b''.join(struct.pack('<I', len(p)) + p for p in parts)
    assert data == serialize_message(msg)  # no padding in this type: the same bytes
    assert cdr.bundle_parts(data) == parts
    with pytest.raises(ValueError):
        cdr.bundle_parts(data + b'\x00')


@pytest.mark.parametrize('t', TIMES)
def test_clock_bytes(t):
    msg = Clock()
    msg.clock = messages.to_time(t)
    _check_bytes(cdr.clock_cdr(t), msg)


def test_odometry_parse_of_other_frame_ids():
    """The parser finds the pose from the string lengths, whatever the frame ids are."""
    msg = messages.odometry(2, 1.5, [1.0, -2.0, 0.3], [0.1, 0.2, 0.3])
    for frame, child in (('', ''), ('w', 'abc'), ('odom_frame', 'a/very/long/child_frame_id')):
        msg.header.frame_id, msg.child_frame_id = frame, child
        stamp, e, n = cdr.odometry_from_cdr(serialize_message(msg))
        e_ref, n_ref = messages.odometry_arrays(msg)
        assert stamp == 1_500_000_000
        assert np.array_equal(e, e_ref) and np.array_equal(n, n_ref)
    m2 = deserialize_message(serialize_message(msg), Odometry)
    assert m2.child_frame_id == 'a/very/long/child_frame_id'


def test_parsers_refuse_big_endian_cdr():
    data = bytearray(serialize_message(messages.wrench(1, 1.0, [1.0, 2.0, 3.0])))
    data[1] = 0  # CDR_BE
    for parse in (
        cdr.wrench_from_cdr,
        cdr.accel_from_cdr,
        cdr.odometry_from_cdr,
        cdr.sync_from_cdr,
    ):
        with pytest.raises(ValueError, match='little-endian'):
            parse(bytes(data))


# --- the latched topics: read by the offline analysis ----------------------------------------

_PAPER_T = list(np.arange(0, 154.25, 0.01))  # a path as long as the paper's run, 100 Hz
PATHS = [
    ([], []),  # an empty path
    ([0.0], [(0.0, 0.0, 0.0)]),
    (
        [0.0, 0.1, 0.2, 17.33],
        [(0.0, 0.0, 0.0), (0.05, -1.0, 0.4), (1e5, -3.25e4, -3.0), (1.0, 2.0, math.pi - 1e-12)],
    ),
    (_PAPER_T, [(0.5 * t, math.sin(t), 0.3 * t) for t in _PAPER_T]),
]


@pytest.mark.parametrize('t0', [0.0, 2.5, 1234.56789])
@pytest.mark.parametrize('times, poses', PATHS)
def test_path_parse_matches_rclpy(times, poses, t0):
    msg = messages.path_message(times, poses, t0_s=t0)
    t, p = cdr.path_from_cdr(serialize_message(msg))
    t_ref, p_ref = messages.path_arrays(msg)
    assert t.shape == (len(times),) and p.shape == (len(times), 3)
    assert np.array_equal(t, t_ref) and np.array_equal(p, p_ref)
    if times:
        assert np.allclose(t, t0 + np.asarray(times), atol=1e-9)
        assert np.allclose(p[:, :2], np.asarray(poses)[:, :2], atol=0.0)


def test_path_parse_of_other_frame_ids():
    """Frame ids of every length: the parser follows the string lengths and the 4/8 alignment."""
    msg = messages.path_message(
        [0.0, 1.0, 2.0], [(1.0, 2.0, 0.1), (3.0, 4.0, -0.2), (5.0, 6.0, 3.0)]
    )
    for k, frame in enumerate(('', 'w', 'ab', 'abc', 'abcd', 'a/longer/frame_id')):
        msg.header.frame_id = frame
        msg.poses[k % 3].header.frame_id = frame[::-1]
        t, p = cdr.path_from_cdr(serialize_message(msg))
        t_ref, p_ref = messages.path_arrays(msg)
        assert np.array_equal(t, t_ref) and np.array_equal(p, p_ref)


@pytest.mark.parametrize(
    'offsets',
    [
        [],
        [(0.0, 5.0, 0.0)],
        [(0.0, 5.0, 0.0), (0.0, -5.0, 3.0), (-4.0, 0.0, -1.5)],
        [(float(i), -float(i), 0.01 * i) for i in range(1, 124)],
    ],
)
def test_formation_parse_matches_rclpy(offsets):
    msg = messages.formation_message(offsets)
    out = cdr.formation_from_cdr(serialize_message(msg))
    assert out.shape == (len(offsets), 3)
    assert np.array_equal(out, messages.formation_offsets(msg))
    if offsets:
        assert np.allclose(out, np.asarray(offsets), atol=1e-15)
    msg.header.frame_id = 'abc'  # 4-byte string: the sequence length is then unaligned
    assert np.array_equal(
        cdr.formation_from_cdr(serialize_message(msg)), messages.formation_offsets(msg)
    )


@pytest.mark.parametrize(
    'text', ['', 'x', 'abc', 'abcd', '{"name": "paper", "L": 0.5}', 'ünïcødé ✓', 'a' * 10000]
)
def test_string_parse_matches_rclpy(text):
    assert cdr.string_from_cdr(serialize_message(String(data=text))) == text


def test_latched_parsers_refuse_corrupt_bytes():
    """A length that does not fit the message raises ValueError before anything is allocated."""
    path = bytearray(serialize_message(messages.path_message([0.0, 1.0], [(0.0, 0.0, 0.0)] * 2)))
    at = 4 + 8 + 4 + len('world') + 1  # body: stamp, frame_id; then the (aligned) pose count
    at += -(at - 4) % 4
    assert struct.unpack_from('<I', path, at)[0] == 2
    struct.pack_into('<I', path, at, 2**31)
    with pytest.raises(ValueError, match='does not fit'):
        cdr.path_from_cdr(bytes(path))
    formation = bytearray(serialize_message(messages.formation_message([(1.0, 2.0, 0.0)])))
    struct.pack_into('<I', formation, at, 10**9)
    with pytest.raises(ValueError, match='does not fit'):
        cdr.formation_from_cdr(bytes(formation))
    text = bytearray(serialize_message(String(data='hello')))
    struct.pack_into('<I', text, 4, 1000)
    with pytest.raises(ValueError, match='does not fit'):
        cdr.string_from_cdr(bytes(text))
    with pytest.raises(ValueError):
        cdr.string_from_cdr(b'\x00\x01\x00\x00\x02\x00\x00\x00\xff\x00')  # not UTF-8
    for parse in (cdr.path_from_cdr, cdr.formation_from_cdr, cdr.string_from_cdr):
        with pytest.raises(ValueError, match='little-endian'):
            parse(b'\x00\x00\x00\x00' + bytes(path[4:]))


def test_the_bundle_is_on_unless_the_measurement_setting_says_off(monkeypatch):
    monkeypatch.delenv(names.BUNDLE_ENV, raising=False)
    assert names.samples_bundled()
    assert names.bundled_topics(2) == ['/uuv_1/odom', '/uuv_1/accel', '/uuv_2/odom',
                                       '/uuv_2/accel']
    monkeypatch.setenv(names.BUNDLE_ENV, 'off')
    assert not names.samples_bundled()
