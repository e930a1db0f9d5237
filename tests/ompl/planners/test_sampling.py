"""ompl_slip.ompl.planners.sampling: the Python planners' seeded draws."""

from __future__ import annotations

import math

import numpy as np

from ompl_slip.ompl.planners.sampling import Sampler, UniformStream


def test_same_seed_same_draws_and_reseed_restarts():
    a, b = Sampler(7), Sampler(7)
    for s in (a, b):
        s.configure((0.0, -1.0), (20.0, 1.0), (-2.0, -2.0), (4.0, 4.0), 4, 40)
    draws = [(a.se2(), a.control([0.0, 0.0]), a.steps()) for _ in range(100)]
    assert draws == [(b.se2(), b.control([0.0, 0.0]), b.steps()) for _ in range(100)]
    a.reseed(7)
    assert a.se2() == draws[0][0] and a.seed == 7


def test_draws_stay_within_their_bounds():
    s = Sampler(0)
    s.configure((0.0, -1.0), (20.0, 1.0), (-2.0, 0.5), (4.0, 1.0), 4, 40)
    xyt = np.array([s.se2() for _ in range(2000)])
    assert xyt[:, 0].min() >= 0.0 and xyt[:, 0].max() < 20.0 and xyt[:, 1].min() >= -1.0 and xyt[:, 1].max() < 1.0
    assert xyt[:, 2].min() >= -math.pi and xyt[:, 2].max() < math.pi
    ctrl = [0.0, 0.0]
    u = np.array([s.control(ctrl) for _ in range(2000)])
    assert ctrl == list(u[-1])                                         # written into the control
    assert u[:, 0].min() >= -2.0 and u[:, 0].max() < 2.0 and u[:, 1].min() >= 0.5 and u[:, 1].max() < 1.5
    steps = {s.steps() for _ in range(5000)}
    assert steps == set(range(4, 41))                                  # every duration 4..40, no other


def test_uniform_stream_is_the_generator_in_blocks():
    # the stream hands out the generator's own sequence, block after block
    stream = UniformStream(np.random.default_rng(3), block=5)
    assert [stream() for _ in range(12)] == np.random.default_rng(3).random(15)[:12].tolist()
