"""The plant's inlined float RK4 against the generic one, bit for bit (no tolerance)."""

from __future__ import annotations

import math

import numpy as np
from uuv_msgs_py.vehicle import VehicleParams
from uuv_plant.model import model_constants, rk4_components, rk4_steps_floats


def test_rk4_steps_floats_is_rk4_components_to_the_bit():
    rng = np.random.default_rng(7)
    k = model_constants(VehicleParams())
    for _ in range(300):
        st = tuple(rng.standard_normal(6) * [10, 10, 3, 1.5, 0.5, 0.8])
        tau = tuple(rng.standard_normal(3) * [500, 500, 300])
        ws = (rng.standard_normal(9) * 2.5).tolist()
        h = 0.0025
        want = st
        for j in range(4):
            want = rk4_components(want, tau, ws[2 * j], ws[2 * j + 1], ws[2 * j + 2], h, k,
                                  math.cos, math.sin)
        got = rk4_steps_floats(st, tau, ws, h, k)
        assert got == tuple(want)  # exact equality of every float


def test_a_zero_state_stays_signed_as_the_generic_form():
    k = model_constants(VehicleParams())
    st = (0.0, -0.0, 0.0, -0.0, 0.0, -0.0)
    ws = [0.0, -0.0, 0.0]
    want = rk4_components(st, (0.0, -0.0, 0.0), *ws, 0.01, k, math.cos, math.sin)
    got = rk4_steps_floats(st, (0.0, -0.0, 0.0), ws, 0.01, k)
    assert [math.copysign(1.0, v) for v in got] == [math.copysign(1.0, v) for v in want]
    assert got == tuple(want)
