"""A light planar point-robot world for executor tests (pure numpy, 100 Hz).

The robot tracks its target like a stiff impedance (first order, speed limited); horizontal walls stop it and
push back (the contact force enters d). d = (x, y, 0, 0, 0, 0, F_x, F_y, 0) in m and N.
"""

from __future__ import annotations

import numpy as np

DT = 0.01


class PointWorld:
    def __init__(self, walls=(), gain=8.0, v_max=0.05, stiffness=1000.0):
        self.walls = [tuple(map(float, w)) for w in walls]  # (x_min, x_max, y)
        self.gain, self.v_max, self.stiffness = gain, v_max, stiffness

    def reset(self):
        self.p = np.zeros(2)
        self.f = np.zeros(2)
        return self.observe()

    def observe(self):
        return np.array([self.p[0], self.p[1], 0, 0, 0, 0, self.f[0], self.f[1], 0.0])

    def step(self, target):
        target = np.asarray(target, float)[:2]
        v = self.gain * (target - self.p)
        speed = np.linalg.norm(v)
        if speed > self.v_max:
            v *= self.v_max / speed
        new = self.p + v * DT
        self.f = np.zeros(2)
        for x0, x1, y in self.walls:
            crosses = (self.p[1] - y) * (new[1] - y) <= 0 and self.p[1] != y
            if crosses and x0 <= new[0] <= x1:
                side = np.sign(self.p[1] - y)
                new[1] = y + side * 1e-4
                self.f[1] = side * self.stiffness * abs(target[1] - new[1])
        self.p = new
        return self.observe()


L_ROUTE = [(0.0, 0.0), (-0.02, 0.02), (-0.02, 0.08), (0.0, 0.1)]
R_ROUTE = [(0.0, 0.0), (0.02, 0.02), (0.02, 0.08), (0.0, 0.1)]
GOAL = np.array([0.0, 0.1])
#: Blocks the vertical part of the left route.
LEFT_WALL = (-0.05, 0.012, 0.05)


def demonstrate(route, rng, speed=0.03):
    """Guide the point along a route at a person's speed with tremor; returns d_t, shape (T, 9)."""
    world = PointWorld()
    out = [world.reset()]
    pts = np.asarray(route, float)
    speed = speed * rng.uniform(0.8, 1.2)
    tremor = np.zeros(2)
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = int(np.ceil(np.linalg.norm(b - a) / (speed * DT)))
        for s in np.linspace(0, 1, n + 1)[1:]:
            tremor = 0.9 * tremor + 0.4e-4 * rng.normal(size=2)
            out.append(world.step(a + s * (b - a) + tremor))
    for _ in range(30):
        out.append(world.step(pts[-1]))
    return np.asarray(out)
