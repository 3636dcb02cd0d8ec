"""
The graph side of ``content: path`` without the graph: slices, wire forms, the node's objects.

The controller node builds its error source and broadcast trigger from its slice
(uuv_ft_controller.node_path); the batch core builds them from the scenario
(uuv_bringup.sim.path_network): both must be the same objects, fed the same way.
"""

from __future__ import annotations

from dataclasses import replace
import json
import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from uuv_bringup.experiments.path_results import variant
from uuv_bringup.sim.path_network import path_knowledge
from uuv_ft_controller.node_path import frame_from_odometry, frame_to_odometry, path_scheme
from uuv_ft_controller.node_path import to_world
from uuv_ft_controller.path_consensus import (CoordinatedPathFollowing, PathBroadcastTrigger,
                                              PathFrame)
from uuv_ft_controller.slice import ControllerSlice, slice_for, SLICE_KEYS
from uuv_msgs_py import names
from uuv_msgs_py.contacts import contacts_message, contacts_readings, scanned
from uuv_msgs_py.coordination import CoordinationSpec, SpeedSegment
from uuv_msgs_py.schema import MissionError
from uuv_plant.range_sensor import RangeBearingSensor

MIXED = (SpeedSegment(1.0, 3.0, 0.8, True), SpeedSegment(4.0, 6.0, 1.2, False))
"""One announced segment (every slice holds it) and one unannounced (the pinned only)."""


@pytest.fixture(scope='module')
def ring():
    sc = variant('consensus_ring3', announced=False, safety=True, duration=10.0)
    return replace(sc, speed_profile=MIXED)


def test_a_path_slice_round_trips_and_holds_the_plan_it_may_know(ring):
    comm = ring.communication
    for i in range(1, ring.n_vehicles + 1):
        sl = slice_for(ring, i)
        d = json.loads(json.dumps(sl.to_dict(), allow_nan=False))
        assert set(d) == set(SLICE_KEYS) and ControllerSlice.from_dict(d) == sl
        assert sl.path_scheme and sl.reference == ring.path
        assert sl.speed_profile == (MIXED if comm.pinning_gain(i) > 0 else MIXED[:1])
        assert sl.listeners == tuple(comm.listeners(i)) and sl.safety == ring.safety
        assert '"eta0"' not in json.dumps(d) and 'disturbance_delta' not in json.dumps(d)
    assert scanned(comm, ring.safety)
    assert not scanned(comm, replace(ring.safety, enabled=False))


def test_the_node_builds_the_batch_cores_source_and_trigger(ring):
    """The same sequence of samples and frames gives the same references and frames."""
    dt = ring.sample_period_s
    for i in range(1, ring.n_vehicles + 1):
        node_src, node_trig = path_scheme(slice_for(ring, i))
        batch_src = CoordinatedPathFollowing(**path_knowledge(ring, i))
        batch_trig = PathBroadcastTrigger(
            ring.coordination or CoordinationSpec(), ring.communication.channel, i,
            ring.n_vehicles, dt, ring.path.speed_mps, ring.communication.listeners(i))
        j = ring.communication.neighbours(i)[0][0]
        heard = PathFrame(j, 1, 2.0, 2.05, 1.0, 0, 0.0, 1.0, 0.0, 0.0).quantised()
        sensed = [np.array([1.0, 0.5])]
        said = []
        for k in range(700):
            eta = np.array([0.1 * k * dt, 0.2, 0.05])
            if k == 300:
                assert node_src.receive(heard) and batch_src.receive(heard)
            if k == 100:
                node_src.sensed, batch_src.sensed = sensed, list(sensed)
            a, b = node_src.errors(k * dt, eta), batch_src.errors(k * dt, eta)
            assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
            fa, fb = node_trig.speak(k, node_src, eta), batch_trig.speak(k, batch_src, eta)
            assert fa == fb
            said += [fa] if fa is not None else []
        assert said and node_src.gamma == batch_src.gamma
        assert node_src.safe.acted == batch_src.safe.acted > 0


@pytest.mark.parametrize('seq, prev', [(1, (0, 0.0, 1.0)), (300, (1, 15.0, 0.9))])
def test_a_frame_crosses_the_wire_unchanged(seq, prev):
    frame = PathFrame(3, seq, 12.34, 12.3456789, 0.8, 2, 20.5, 1.2, -4.25, 7.5,
                      *prev).quantised()
    stamp_ns = 12_340_000_000
    m = frame_to_odometry(frame, stamp_ns)
    back = deserialize_message(serialize_message(m), type(m))
    assert back.child_frame_id == names.base_frame(3)
    assert back.header.stamp.sec * 1_000_000_000 + back.header.stamp.nanosec == stamp_ns
    assert (back.pose.pose.position.x, back.pose.pose.position.y) == (-4.25, 7.5)
    assert frame_from_odometry(back) == frame


def test_a_frame_sent_under_another_name_is_refused():
    m = frame_to_odometry(PathFrame.plan(2), 0)
    m.child_frame_id = names.base_frame(3)
    with pytest.raises(ValueError, match='sent as uuv_3'):
        frame_from_odometry(m)


def test_a_frame_with_non_finite_values_is_refused():
    m = frame_to_odometry(PathFrame.plan(2), 0)
    m.pose.covariance[3] = math.nan  # gamma
    with pytest.raises(ValueError, match='non-finite'):
        frame_from_odometry(m)


def test_a_scan_crosses_the_wire_and_lands_where_the_sensor_puts_it():
    eta = np.array([[0.0, 0.0, 0.4], [3.0, 1.0, -0.2], [-2.0, 4.0, 2.9], [40.0, 0.0, 0.0]])
    sensor = RangeBearingSensor(10.0, 5.0, 0.05, 0.0175, 0.01, seed=7)
    scans = sensor.scan(20, eta)
    assert [j for j, _, _ in scans[0]] == [1, 2] and scans[3] == []
    for i, readings in enumerate(scans):
        m = contacts_message(i + 1, 0.2, readings)
        assert m.header.frame_id == names.base_frame(i + 1) and len(m.poses) == len(readings)
        back = contacts_readings(deserialize_message(serialize_message(m), type(m)))
        mine, theirs = to_world(eta[i], back), RangeBearingSensor.to_world(eta[i], readings)
        assert len(mine) == len(theirs)
        for p, q in zip(mine, theirs):
            assert np.abs(p - q).max() < 1e-12


def test_the_recorder_lists_the_scans_only_when_asked():
    with_scans = dict(names.recorded_topics(2, True, contacts=True))
    assert with_scans['/uuv_2/contacts'] == 'geometry_msgs/msg/PoseArray'
    assert '/uuv_1/contacts' not in dict(names.recorded_topics(2, True))


def test_a_path_slice_without_the_path_is_refused_in_one_line(ring):
    sl = replace(slice_for(ring, 2), reference=None)
    with pytest.raises(MissionError, match='content path needs the path') as err:
        path_scheme(sl)
    assert '\n' not in str(err.value)


def test_path_graph_refuses_an_unknown_case_in_one_line(capsys):
    from uuv_bringup.experiments import path_graph
    assert path_graph.main(['--cases', 'ring3_unannounced,nope']) == 2
    out = capsys.readouterr().out
    assert "'nope'" in out and 'ring3_unannounced' in out and len(out.strip().splitlines()) == 1
