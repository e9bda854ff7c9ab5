"""Key insertion and turn: a flat key into the slot of a lock core, then a 90 deg turn; the lock is movable.

Object frame (z up, origin on the table top): a lock that slides on the table (x, y slide joints with dry
friction) holding a core on a hinge about z (dry friction). The core's slot (``clearance`` per side around the
blade) starts at a random angle, so the key must be turned to the slot before it goes in; a spring contact in
the slot grips the blade, so the key needs axial force to go in. Turning the inserted key turns the core.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from netlfd.envs._mjcf import box, box_between, pedestal, pose_attrs, spring_pad
from netlfd.envs.insertion import InsertionEnv, InsertionParams


@dataclass
class KeyParams(InsertionParams):
    """Key task parameters (lengths in m, angles in deg, forces in N).

    Attributes
    ----------
    blade_half_thickness, blade_half_width, blade_length : float
        Key blade half-thickness, half-width (along the tool x axis) and length.
    tip_length : float
        Length of the blade's rounded (half-ellipsoid) tip.
    clearance : float
        Slot half-size minus blade half-size, in thickness and width.
    slot_depth : float
        Depth of the slot (core height).
    slot_yaw_range_deg : float
        Half-width of the uniform start angle of the slot relative to the lock.
    spring_preload, spring_stiffness, spring_depth, spring_protrusion : float
        The contact spring in the slot (N, N/m, m below the core top, m into the slot).
    core_friction : float
        Dry friction of the core hinge, N m.
    lock_friction, lock_travel : float
        Dry friction (N) and travel (m) of the lock's sliding on the table.
    turn_deg : float
        Core angle that counts as turned; the core stops at 90 deg. A lock cam withdraws its bolt over the
        last part of the turn, so 80 deg (the bolt clear of the strike) is the default; a key let go
        short of that springs back in a real lock.
    inserted_depth : float
        Blade depth in the slot that counts as inserted.
    push_force : float
        Axial force the scripted demonstrator applies while inserting.
    """

    blade_half_thickness: float = 0.001
    blade_half_width: float = 0.004
    blade_length: float = 0.018
    tip_length: float = 0.004
    clearance: float = 0.0005
    slot_depth: float = 0.015
    slot_yaw_range_deg: float = 20.0
    spring_preload: float = 4.0
    spring_stiffness: float = 5000.0
    spring_depth: float = 0.004
    spring_protrusion: float = 0.001
    core_friction: float = 0.1
    lock_friction: float = 4.0
    lock_travel: float = 0.015
    turn_deg: float = 80.0
    inserted_depth: float = 0.012
    push_force: float = 20.0
    time_limit_s: float = 30.0


class KeyEnv(InsertionEnv):
    """Key into a movable lock, then a 90 deg turn. Success: core turned and the key in its slot."""

    name = "key"
    task_id = 3
    params_class = KeyParams

    def _draw_variation(self, u):
        #: Start angle of the slot about the lock z axis, rad.
        self.slot_yaw = np.deg2rad(u * self.params.slot_yaw_range_deg)

    #: Height of the lock frame (its base plate's underside rests on the table) above the table, m.
    lock_lift = 0.006

    def entry_height(self) -> float:
        return self.lock_lift + self.params.slot_depth

    def _tool_xml(self):
        p = self.params
        tcp_z = 0.07 + 0.03 + 0.012 + p.blade_length
        z0 = tcp_z - p.blade_length
        t, w = p.blade_half_thickness, p.blade_half_width
        tip = p.tip_length
        geoms = [
            f'<geom class="fixture" type="cylinder" fromto="0 0 0.07 0 0 {z0 - 0.012:.6g}" size="0.006"/>',
            box((0, 0, z0 - 0.006), (0.012, 0.003, 0.006)),
            box_between((-w, -t, z0), (w, t, tcp_z - tip)),
            # A rounded tip (half an ellipsoid below the blade) that centres the key in the slot's mouth.
            f'<geom class="fixture" type="ellipsoid" pos="0 0 {tcp_z - tip:.6g}" size="{w} {t} {tip}"/>',
        ]
        return "\n".join(geoms), tcp_z, 0.08

    def _world_xml(self):
        p = self.params
        h = p.slot_depth
        ws = p.blade_half_thickness + p.clearance
        ls = p.blade_half_width + p.clearance
        r = 0.008
        core = [
            box_between((-r, ws, 0), (r, r, h)),
            box_between((-r, -r, 0), (r, -ws, h)),
            box_between((ls, -ws, 0), (r, ws, h)),
            box_between((-r, -ws, 0), (-ls, ws, h)),
            box_between((-r, -r, -0.003), (r, r, 0)),
            spring_pad(
                "key_spring",
                (0, ws + 0.001 - p.spring_protrusion, h - p.spring_depth),
                (0, 1, 0),
                length=ls * 0.6,
                radius=0.001,
                preload=p.spring_preload,
                stiffness=p.spring_stiffness,
            ),
        ]
        ring = 0.013
        housing = [
            box_between((-0.02, -0.02, -0.006), (0.02, 0.02, -0.003)),
            box_between((ring, -0.02, -0.003), (0.02, 0.02, h)),
            box_between((-0.02, -0.02, -0.003), (-ring, 0.02, h)),
            box_between((-ring, ring, -0.003), (ring, 0.02, h)),
            box_between((-ring, -0.02, -0.003), (ring, -ring, h)),
        ]
        f, t = p.lock_friction, p.lock_travel
        c = np.cos(self.slot_yaw / 2), np.sin(self.slot_yaw / 2)
        lock = (
            f'<body name="lock" pos="0 0 {self.lock_lift}">'
            f'<joint name="lock_x" type="slide" axis="1 0 0" range="{-t} {t}" frictionloss="{f}" '
            'damping="5"/>'
            f'<joint name="lock_y" type="slide" axis="0 1 0" range="{-t} {t}" frictionloss="{f}" '
            'damping="5"/>'
            '<inertial pos="0 0 0.005" mass="0.4" diaginertia="2e-4 2e-4 2e-4"/>'
            + "\n".join(housing)
            + f'<body name="core" quat="{c[0]:.9g} 0 0 {c[1]:.9g}">'
            f'<joint name="core_hinge" type="hinge" axis="0 0 1" range="-0.1 {np.pi / 2 + 0.05:.6g}" '
            f'frictionloss="{p.core_friction}" damping="0.01" armature="1e-4"/>'
            '<inertial pos="0 0 0.007" mass="0.02" diaginertia="1e-6 1e-6 1e-6"/>'
            + "\n".join(core)
            + "</body></body>"
        )
        world = f'<body name="table" {pose_attrs(self.object_base_pose)}>{pedestal(p.table_height)}'
        return world + lock + "</body>", ""

    def object_pose(self) -> np.ndarray:
        """Current pose of the lock frame (the slot's top at z = ``slot_depth``)."""
        bid = self.model.body("lock").id
        t = np.eye(4)
        t[:3, :3] = self.data.xmat[bid].reshape(3, 3)
        t[:3, 3] = self.data.xpos[bid]
        return t

    def core_angle(self) -> float:
        """Angle the core has turned from its start, rad."""
        return float(self.data.qpos[self.model.joint("core_hinge").qposadr[0]])

    def progress(self) -> dict[str, float]:
        """``depth``: blade depth in the slot (m); ``turn``: core angle (rad); ``offset``: off axis (m)."""
        t = self.tcp_in_object()
        return {
            "depth": float(self.params.slot_depth - t[2, 3]),
            "turn": self.core_angle(),
            "offset": float(np.hypot(t[0, 3], t[1, 3])),
        }

    def success(self) -> bool:
        p = self.params
        g = self.progress()
        turned = g["turn"] >= np.deg2rad(p.turn_deg)
        return bool(turned and g["depth"] >= p.inserted_depth and g["offset"] < 0.003)

    def demo_script(self, guide):
        """Human strategy: align the blade with the slot, push it in, turn the key a quarter turn."""
        p = self.params
        g = guide
        top = p.slot_depth
        # The blade is symmetric under a half turn: aim at the nearer slot direction.
        cands = self.slot_yaw + np.array([-np.pi, 0.0, np.pi])
        aim = cands[np.argmin(np.abs(cands - g.yaw))] + g.yaw_error
        entered = lambda: g.tcp()[2] < top - 0.003  # noqa: E731
        for attempt in range(4):
            xy = g.perception_error
            if attempt == 0:
                yield from g.approach((xy[0], xy[1], top + 0.004), aim)
            else:
                # Missed: lift clear, look again (closer) and come down anew.
                g.pos[2] = top + 0.004
                yield from g.move(g.pos, speed=0.02)
                g.relook()
                xy = g.perception_error
                yield from g.move((xy[0], xy[1], top + 0.004), aim, speed=0.02)
            yield from g.pause()
            g.look()
            xy = g.pos[:2].copy()
            yield from g.move((xy[0], xy[1], top - 0.003), speed=0.012, until=lambda: g.lagging(2, 0.002))
            k = 0
            while not entered() and k < 600:
                # Search: wiggle the key about its axis and circle slightly, pressing lightly.
                k += 1
                s = k / 100.0
                g.yaw = aim + np.deg2rad(4.0) * np.sin(2 * np.pi * 1.3 * s)
                g.pos[:2] = xy + 0.0002 * s * np.array([np.cos(2 * np.pi * s), np.sin(2 * np.pi * s)])
                g.pos[2] = g.tcp()[2] - 0.002
                yield g.command()
            if entered():
                break
        push = np.array([0.0, 0.0, p.push_force])
        deep = lambda: top - g.tcp()[2] >= p.inserted_depth + 0.0015  # noqa: E731
        yield from g.move((g.pos[0], g.pos[1], top - p.blade_length), speed=0.01, wrench=push, until=deep)
        yield from g.hold(3.0, wrench=push, until=deep)
        # The hand is where the key went, a little further in, while the person regrips for the turn.
        g.pos[2] = g.tcp()[2] - 0.001
        yield from g.hold(g.rng.uniform(0.1, 0.4), wrench=push * 0.25)
        turned = lambda: self.core_angle() >= np.deg2rad(88.0)  # noqa: E731
        yield from g.move(
            g.pos, g.yaw + np.deg2rad(95.0), ang_speed=np.deg2rad(40), wrench=push * 0.25, until=turned
        )
        yield from g.hold(0.3, wrench=push * 0.25)
        yield from g.settle_release()
