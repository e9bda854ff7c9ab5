"""Gear insertion: a gear with an internally toothed bore onto a splined shaft (fixed base).

Object frame (z up, origin on the table top at the shaft axis): a collar of height ``collar_height`` on
which the gear seats, a shaft (capsule, rounded top that centres the bore) and ``n_splines`` radial spline
keys starting at the collar and ending ``shaft_lead`` below the shaft top. The gear, rigidly held by the
tool, has a square bore (``clearance`` per side over the shaft radius) with one slot per spline. The
splines' phase is random per pose, so the gear must be turned about its axis until the slots line up before
it can slide down.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from netlfd.envs._mjcf import box, box_between, pedestal, pose_attrs, vec
from netlfd.envs.insertion import InsertionEnv, InsertionParams


@dataclass
class GearParams(InsertionParams):
    """Gear task parameters (lengths in m, angles in deg).

    Attributes
    ----------
    shaft_radius : float
        Radius of the round shaft.
    clearance : float
        Radial clearance between the round shaft and the bore, per side.
    spline_clearance : float
        Tangential clearance of each spline in its slot, per side.
    spline_half_width, spline_radius : float
        Half-width of a spline key and its outer radius.
    n_splines : int
        Number of splines (the gear has as many slots), evenly spaced.
    phase_range_deg : float
        Half-width of the uniform spline phase relative to the gear slots at the bottleneck. A gear put on
        the table lands at any angle, so the default is half the period of ``n_splines`` splines (45 deg for
        4): the phase is uniform over the whole period.
    collar_height, spline_length, shaft_lead : float
        Collar height (gear seat), length of the splines above the collar, round shaft above the splines.
    gear_half_size, gear_height : float
        Half of the gear's outer width and its height (bore part).
    seated_tolerance : float
        Gear bottom within this height above the collar counts as seated.
    """

    shaft_radius: float = 0.008
    clearance: float = 0.0003
    spline_clearance: float = 0.001
    spline_half_width: float = 0.0015
    spline_radius: float = 0.012
    n_splines: int = 4
    phase_range_deg: float = 45.0
    collar_height: float = 0.005
    spline_length: float = 0.018
    shaft_lead: float = 0.010
    gear_half_size: float = 0.025
    gear_height: float = 0.030
    seated_tolerance: float = 0.002
    time_limit_s: float = 30.0


class GearEnv(InsertionEnv):
    """Gear onto a splined shaft. Success: gear seated on the collar (and so necessarily aligned)."""

    name = "gear"
    task_id = 2
    params_class = GearParams

    def _draw_variation(self, u):
        #: Spline phase in the object frame relative to the gear slots at the nominal bottleneck, rad.
        self.phase = np.deg2rad(u * self.params.phase_range_deg)

    def entry_height(self) -> float:
        p = self.params
        return p.collar_height + p.spline_length + p.shaft_lead

    def _tool_xml(self):
        p = self.params
        a = p.shaft_radius + p.clearance
        w = p.spline_half_width + p.spline_clearance
        r = p.gear_half_size
        h = p.gear_height
        plate = 0.004
        rod = 0.04
        tcp_z = 0.07 + rod + plate + h
        z0, z1 = tcp_z - h, tcp_z
        geoms = []
        for sx in (-1, 1):
            for sy in (-1, 1):
                # Two boxes per quadrant leave the square bore and the slots on the x and y axes open.
                for lo, hi in (((a, w), (r, r)), ((w, a), (a, r))):
                    x = sorted((sx * lo[0], sx * hi[0]))
                    y = sorted((sy * lo[1], sy * hi[1]))
                    geoms.append(box_between((x[0], y[0], z0), (x[1], y[1], z1)))
        geoms.append(box((0, 0, z0 - plate / 2), (r, r, plate / 2)))
        geoms.append(
            f'<geom class="fixture" type="cylinder" fromto="0 0 0.07 0 0 {z0 - plate:.6g}" size="0.008"/>'
        )
        return "\n".join(geoms), tcp_z, 0.25

    def _world_xml(self):
        p = self.params
        ztop = self.entry_height()
        zs = p.collar_height + p.spline_length
        geoms = [
            pedestal(p.table_height),
            f'<geom class="fixture" type="cylinder" pos="0 0 {p.collar_height / 2:.6g}" '
            f'size="{p.gear_half_size * 0.6:.6g} {p.collar_height / 2:.6g}"/>',
            f'<geom class="fixture" type="capsule" fromto="0 0 0 0 0 {ztop - p.shaft_radius:.6g}" '
            f'size="{p.shaft_radius}"/>',
        ]
        r_in = p.shaft_radius - 0.001
        for k in range(p.n_splines):
            ang = self.phase + 2 * np.pi * k / p.n_splines
            mid = (r_in + p.spline_radius) / 2
            half = (p.spline_radius - r_in) / 2
            c = (mid * np.cos(ang), mid * np.sin(ang), (p.collar_height + zs) / 2)
            geoms.append(
                f'<geom class="fixture" type="box" pos="{vec(c)}" euler="0 0 {ang:.9g}" '
                f'size="{half:.6g} {p.spline_half_width:.6g} {(zs - p.collar_height) / 2:.6g}"/>'
            )
        body = f'<body name="object" {pose_attrs(self.object_base_pose)}>' + "\n".join(geoms)
        return body + "</body>", ""

    def progress(self) -> dict[str, float]:
        """``height``: gear bottom above the collar (m); ``offset``: gear axis from the shaft axis (m)."""
        t = self.tcp_in_object()
        return {"height": float(t[2, 3] - self.params.collar_height), "offset": float(np.hypot(*t[:2, 3]))}

    def success(self) -> bool:
        g = self.progress()
        return bool(g["height"] <= self.params.seated_tolerance and g["offset"] < 0.003)

    def alignment_yaws(self) -> np.ndarray:
        """Tool yaws in the object frame (rad) at which the slots line up with the splines, within +-pi."""
        step = 2 * np.pi / self.params.n_splines
        base = self.phase % step
        return np.array([base + k * step for k in range(-self.params.n_splines, self.params.n_splines)])

    def demo_script(self, guide):
        """Human strategy: centre over the shaft, slide the bore on, turn until the slots catch, seat."""
        p = self.params
        g = guide
        yaws = self.alignment_yaws()
        aim = yaws[np.argmin(np.abs(yaws - g.yaw))] + g.yaw_error
        xy = g.perception_error
        # Rough pre-alignment on the way: a person turns only part of the way before touching.
        pre = g.yaw + g.rng.uniform(0.3, 0.8) * (aim - g.yaw)
        yield from g.approach((xy[0], xy[1], self.entry_height() + 0.003), pre)
        yield from g.pause()
        seat = p.collar_height
        down = (xy[0] * 0.3, xy[1] * 0.3, seat - 0.004)
        seated = lambda: g.tcp()[2] <= seat + 0.0008  # noqa: E731
        while not seated():
            blocked = yield from g.move(down, speed=0.015, until=lambda: g.lagging(2, 0.003))
            if not blocked or seated():
                break
            z_block = g.tcp()[2]
            g.pos[2] = z_block - 0.004
            dropped = lambda zb=z_block: g.tcp()[2] < zb - 0.0015  # noqa: E731
            # Search by turning, widening the sweep around the aimed angle until the gear drops.
            for k in range(1, 12):
                amp = np.deg2rad(3.0 * k)
                for target in (aim + amp, aim - amp):
                    if (yield from g.move(g.pos, target, ang_speed=np.deg2rad(15), until=dropped)):
                        break
                else:
                    continue
                break
            yield from g.hold(0.1)
        yield from g.hold(0.3)
        yield from g.settle_release()
