"""Screw fastening: a cross-slotted screw on a screw joint, turned by a cross bit with axial force.

Object frame (z up, origin on the table top): a fixed block holding the screw, whose head sits in a
counterbore. The screw body has a slide and a hinge joint about z, coupled by an equality constraint
(advance = pitch x turns / 2 pi, a right-hand thread: turning clockwise seen from above drives it down) and
dry friction on the hinge. The head's cross recess (:attr:`ScrewParams.recess`) is by default the ISO 4757
type H recess of size 3 with the matching PH3 bit (:func:`iso4757_recess`); ``"v-groove"`` is the project's
earlier cross of 90 deg V grooves across the whole head, turned by two crossed rounded blades. The slot's
phase is random per pose. The screw is a sourced part (:data:`SCREW_PARTS`): an M6 cross-recessed
pan-head screw (ISO 7045: head 12 mm across, 4.8 mm high, H recess size 3) with the ISO 261 coarse pitch of
M6, 1.0 mm; the task is its last turn, which seats the head (1.0 mm advance, 360 deg; a screw started by
hand). That is more than a wrist stroke: the demonstrator turns a quarter, lifts the bit, turns back and
re-seats it, as a person does with a screwdriver. ``SCREW_PARTS["legacy"]`` keeps the project's earlier
screw (8 mm per turn, 3.5 mm advance = 158 deg), which no machine screw has.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from netlfd.envs._mjcf import box_between, oriented_box, pedestal, pose_attrs, vec
from netlfd.envs.grasp import FRANKA_PAD_HALF_SIZE, GraspFace
from netlfd.envs.insertion import InsertionEnv, InsertionParams

#: The recesses :class:`ScrewParams` can build.
RECESSES = ("iso4757", "v-groove")

#: ISO 4757 cross recess type H, size 3 (the recess of an M6 pan head, ISO 7045), as quoted by
#: https://www.fasteners.eu/tech-info/ISO/4757/ ("Cross recessed SCREW - ISO 4757", table "Cross recess H"):
#: b (0/-0.03), e, g (+0.05/0), f, r (nominal), t1 (reference) in m, alpha (0/-15') and beta (+15'/0) in deg.
#: The page gives no figure; :func:`iso4757_recess` says which of them the model uses and how.
ISO4757_H3 = {
    "b": 2.41e-3,
    "e": (1.98e-3, 2.03e-3),
    "g": 3.81e-3,
    "f": (0.79e-3, 0.86e-3),
    "r": 0.8e-3,
    "t1": 1.01e-3,
    "alpha_deg": 146.0,
    "beta_deg": 5.75,
}
#: ISO 7045 M6 pan head, type H recess no. 3, as quoted by
#: https://fullerfasteners.com/tech/iso-7045-specifications-pan-head-screws-with-cross-recess/: recess
#: diameter m (reference) and gauge penetration depth (min, max), m.
ISO7045_M6_H = {"m": 6.9e-3, "penetration": (3.1e-3, 3.6e-3)}
#: Clearance of each PH3 bit wing in its recess wing, per side, m: an assumption (ISO 8764-1's bit
#: dimensions were not found): half the tolerance band of the recess's wing width b (0/-0.03 mm).
BIT_WING_CLEARANCE = 0.015e-3

#: Named screw parts (pitch and the advance that seats the head, m). ``"iso-m6"`` (default): ISO 261 coarse
#: pitch of M6 (1.0 mm), the last turn; ``"legacy"``: the project's earlier 8 mm per turn over 3.5 mm.
SCREW_PARTS = {"iso-m6": {"pitch": 0.001, "advance": 0.001}, "legacy": {"pitch": 0.008, "advance": 0.0035}}


@dataclass
class ScrewParams(InsertionParams):
    """Screw task parameters (lengths in m, angles in deg, forces in N).

    Attributes
    ----------
    pitch : float
        Advance per revolution.
    advance : float
        Advance that counts as fastened (the head down on its seat: the whole travel of the screw).
    thread_friction : float
        Dry friction torque of the thread (hinge), N m.
    head_radius, head_height : float
        Half-width of the square head and its height above the block at the start.
    groove_depth : float
        Depth (= half-width at the top) of each 90 deg V groove of the cross recess.
    counterbore_gap : float
        Gap between the head and the fixed counterbore around it (smaller than the bit's diameter). The
        bit's blades reach over the head to 0.5 mm from the counterbore wall, which guides a bit that
        lines up with the slot onto the screw axis.
    bit_radius, bit_half_length : float
        Radius and half-length of each of the bit's two crossed rounded blades.
    phase_range_deg : float
        Half-width of the uniform slot phase relative to the bit at the bottleneck (45 deg: uniform over the
        cross's quarter-turn period, as a screw stops at any angle).
    push_force : float
        Axial force the scripted demonstrator applies while turning.
    bottleneck_tool_yaw_deg : float
        Nominal tool angle at the bottleneck, chosen to leave wrist range for the clockwise strokes.
    recess : {"iso4757", "v-groove"}
        The head's cross recess and the bit that turns it: ``"iso4757"`` (default), the ISO 4757 type H
        recess of size 3 and a PH3 bit (:func:`iso4757_recess`); ``"v-groove"``, the project's earlier
        cross of 90 deg V grooves (``groove_depth``) turned by two crossed capsules (``bit_radius``,
        ``bit_half_length``).
    recess_scale : float
        Factor on every length of the ISO recess and its bit together, about the screw axis (1: the
        standard's size); the head grows where the scaled recess needs room. Unused by ``"v-groove"``.
    recess_friction : float
        Friction coefficient of the ISO recess and bit (steel on steel; the value the V-groove head and bit
        have always had). Unused by ``"v-groove"``.
    """

    pitch: float = SCREW_PARTS["iso-m6"]["pitch"]
    advance: float = SCREW_PARTS["iso-m6"]["advance"]
    thread_friction: float = 0.05
    head_radius: float = 0.006
    head_height: float = 0.004
    groove_depth: float = 0.002
    counterbore_gap: float = 0.0015
    bit_radius: float = 0.0015
    bit_half_length: float = 0.0055
    phase_range_deg: float = 45.0
    push_force: float = 12.0
    bottleneck_tool_yaw_deg: float = 60.0
    time_limit_s: float = 45.0
    recess: str = "iso4757"
    recess_scale: float = 1.0
    recess_friction: float = 0.3

    def __post_init__(self) -> None:
        if self.recess not in RECESSES:
            raise ValueError(f"ScrewParams.recess must be one of {RECESSES}, got {self.recess!r}")
        for name in ("recess_scale", "recess_friction"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(f"ScrewParams.{name} must be a positive number, got {value!r}")


def iso4757_recess(scale: float = 1.0) -> dict[str, float]:
    """The model's ISO 4757 H size-3 recess (and PH3 bit), derived from :data:`ISO4757_H3` and
    :data:`ISO7045_M6_H`, every length times ``scale`` (m; angles unscaled).

    The standard's figure was not available, so the shape is built from the values whose meaning the
    quoted tables make plain:

    - four wings (slots) of width ``b`` at the head's top, whose side flanks lean ``beta`` from the screw
      axis (the slot narrows with depth: half-width ``b / 2 - depth tan(beta)``);
    - each wing's floor runs straight from the deepest point, on the axis at the mean gauge penetration of
      ISO 7045 (3.35 mm), up to the head's top at the recess diameter ``m`` (radius 3.45 mm): a floor
      rising ``atan(depth / (m / 2))`` = 44 deg from the head's top, the four floors together a pyramid
      that the bit's tip centres in;
    - the central cone: the four corners between the wings are cut, at the top, back to the circle of
      diameter ``g`` (read as the recess's central cone at the top surface), by a plane down to where a
      cone from that circle to the deepest point meets the corner (0.47 mm deep; the plane about 60 deg
      steep): a lead-in that guides the wings in.

    ``e``, ``f``, ``r``, ``t1`` and ``alpha`` are not used (their place in the figure is not known here);
    no fillets are modelled. The bit is the recess less :data:`BIT_WING_CLEARANCE` on each flank and at
    the rim: four wings with the same leaning flanks and floors, meeting in the floors' pyramid point on
    the axis, so that a seated bit reaches the bottom.

    Returns
    -------
    dict
        ``half_b`` (slot half-width at the top), ``tan_beta``, ``depth`` (on the axis), ``rim`` (radius
        where the floor meets the top), ``cone`` (radius of the cone at the top), ``clearance``, m.
    """
    s = float(scale)
    return {
        "half_b": s * ISO4757_H3["b"] / 2,
        "tan_beta": float(np.tan(np.deg2rad(ISO4757_H3["beta_deg"]))),
        "depth": s * float(np.mean(ISO7045_M6_H["penetration"])),
        "rim": s * ISO7045_M6_H["m"] / 2,
        "cone": s * ISO4757_H3["g"] / 2,
        "clearance": s * BIT_WING_CLEARANCE,
    }


def _hull(name: str, points) -> tuple[str, str]:
    """A mesh asset (MuJoCo collides its convex hull) and the geom that places it unmoved, from (n, 3) m."""
    pts = np.asarray(points, dtype=float)
    return (
        f'<mesh name="{name}" vertex="{vec(pts.ravel())}"/>',
        f'<geom class="fixture" type="mesh" mesh="{name}"/>',
    )


def _turned(points, arm: int) -> np.ndarray:
    """Points (n, 3) turned by ``arm`` quarter turns about z."""
    c, s = np.cos(arm * np.pi / 2), np.sin(arm * np.pi / 2)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points, dtype=float) @ rot.T


class ScrewEnv(InsertionEnv):
    """Cross-slotted screw on a screw joint. Success: the screw advanced by ``advance``."""

    name = "screw"
    task_id = 4
    params_class = ScrewParams

    def _draw_variation(self, u):
        p = self.params
        #: Angle of the slot cross about the object z axis at the start, rad.
        self.phase = np.deg2rad(p.bottleneck_tool_yaw_deg + u * p.phase_range_deg)

    def _head_base(self) -> float:
        """Height of the head's underside above the block at the start, m."""
        return self.params.advance + 0.001

    def _head_size(self) -> tuple[float, float]:
        """Half-width and height of the head, m: the parameters, grown where a scaled ISO recess needs room
        (0.5 mm of wall around its rim and under its deepest point)."""
        p = self.params
        if p.recess != "iso4757":
            return p.head_radius, p.head_height
        dims = iso4757_recess(p.recess_scale)
        return max(p.head_radius, dims["rim"] + 0.0005), max(p.head_height, dims["depth"] + 0.0005)

    def entry_height(self) -> float:
        return self._head_base() + self._head_size()[1]

    def _grasp_face(self):
        # The fingers hold the bit by two opposite flats of its 1/4 in hex shank (ISO 1173: 6.35 mm across
        # the flats, each flat 6.35 / sqrt(3) = 3.67 mm wide), the pads' whole height on the shank.
        across = 0.00635
        return GraspFace(
            z=0.07 + FRANKA_PAD_HALF_SIZE,
            half_gap=across / 2,
            half_width=across / np.sqrt(3.0) / 2,
            half_height=FRANKA_PAD_HALF_SIZE,
            surface="two flats of the bit's 1/4 in hex shank",
            section="hexagon",
        )

    def _tool_xml(self):
        p = self.params
        tcp_z = 0.07 + 0.06
        if p.recess == "iso4757":
            return self._ph_bit_xml(tcp_z), tcp_z, 0.1
        zc = tcp_z - p.bit_radius
        r, L = p.bit_radius, p.bit_half_length
        geoms = [
            f'<geom class="fixture" type="cylinder" fromto="0 0 0.07 0 0 {zc:.6g}" size="0.003"/>',
            f'<geom class="fixture" type="capsule" fromto="{-L} 0 {zc:.6g} {L} 0 {zc:.6g}" size="{r}" '
            'friction="0.3 0.005 0.0001"/>',
            f'<geom class="fixture" type="capsule" fromto="0 {-L} {zc:.6g} 0 {L} {zc:.6g}" size="{r}" '
            'friction="0.3 0.005 0.0001"/>',
        ]
        # The tool also touches the block (collision bit 2), which the screw head sinks into.
        return "\n".join(g.replace("/>", ' conaffinity="3"/>') for g in geoms), tcp_z, 0.1

    def _ph_bit_mesh_xml(self) -> tuple[list[str], list[str]]:
        """Mesh assets and geoms (tool frame, tip at the origin, +z up the shank) of the PH3 bit's wings."""
        d = iso4757_recess(self.params.recess_scale)
        c, tb, depth = d["clearance"], d["tan_beta"], d["depth"]
        rho = d["rim"] - c
        # Height above the tip of the wing's floor edge at radius r, and the wing's half-width at height z
        # above the tip (the recess's slot at that depth, less the clearance; not leaning above the head).
        floor = lambda r: r * depth / d["rim"]  # noqa: E731
        half = lambda z: d["half_b"] - max(depth - z, 0.0) * tb - c  # noqa: E731
        top = depth + 0.003
        # The point: the four floors meet in a pyramid, so across a wing near the tip the edge rises with
        # the distance from the axis along the other wings too (height max(|x|, |y|) depth / rim).
        z1 = half(0.0) * depth / d["rim"]
        h1 = half(z1)
        assets, geoms = [], []
        for arm in range(4):
            pts = [(0.0, 0.0, 0.0), (0.0, -h1, z1), (0.0, h1, z1), (h1, -h1, z1), (h1, h1, z1)]
            for r, z in ((0.0, depth), (0.0, top), (rho, floor(rho)), (rho, depth), (rho, top)):
                pts += [(r, -half(z), z), (r, half(z), z)]
            a, g = _hull(f"ph_bit_wing{arm}", _turned(pts, arm))
            assets.append(a)
            geoms.append(g)
        return assets, geoms

    def _ph_bit_xml(self, tcp_z: float) -> str:
        # The bit's wing meshes are drawn tip up; the hand frame has the tool axis along +z, tip at tcp_z.
        _, wings = self._ph_bit_mesh_xml()
        depth = iso4757_recess(self.params.recess_scale)["depth"]
        shank_end = tcp_z - depth - 0.003
        body = (
            f'<body name="ph_bit" pos="0 0 {tcp_z:.9g}" quat="0 1 0 0">'
            + "".join(
                g.replace("/>", f' friction="{self.params.recess_friction} 0.005 0.0001"/>') for g in wings
            )
            + "</body>"
        )
        shank = f'<geom class="fixture" type="cylinder" fromto="0 0 0.07 0 0 {shank_end:.6g}" size="0.003"/>'
        # The tool also touches the block (collision bit 2), which the screw head sinks into.
        return (shank + body).replace("/>", ' conaffinity="3"/>')

    def _iso_head(self, z0: float, R: float, h: float) -> tuple[list[str], list[str]]:
        """Mesh assets and geoms (screw body frame) of the head with the ISO 4757 recess at its top ``h``."""
        d = iso4757_recess(self.params.recess_scale)
        w0, tb, depth, rim, cone = d["half_b"], d["tan_beta"], d["depth"], d["rim"], d["cone"]
        zb = h - depth
        wd = w0 - depth * tb
        assets = []
        geoms = [box_between((-R, -R, z0), (R, R, zb))]
        # The floor of each wing: a prism under the line from the deepest point to the rim, as wide as the
        # slot's top (its sides lie in the corner pieces).
        for arm in range(4):
            prof = [(0.0, zb), (rim, h), (R, h), (R, zb)]
            pts = [(x, y, z) for x, z in prof for y in (-w0, w0)]
            a, g = _hull(f"iso_floor{arm}", _turned(pts, arm))
            assets.append(a)
            geoms.append(g)
        # The corner between two wings, its flanks leaning beta; its inner edge cut by a plane from the
        # cone's circle at the top down to where the cone (top radius ``cone``, apex at the deepest point)
        # meets the corner edge (at depth zc: cone (1 - zc / depth) = sqrt(2) (w0 - zc tan(beta))).
        zc = (cone - np.sqrt(2) * w0) / (cone / depth - np.sqrt(2) * tb)
        wc = w0 - zc * tb
        ya = np.sqrt(max(cone**2 - w0**2, w0**2))
        for arm in range(4):
            pts = [(w0, ya, h), (w0, R, h), (R, R, h), (R, w0, h), (ya, w0, h), (wc, wc, h - zc)]
            pts += [(wd, wd, zb), (wd, R, zb), (R, R, zb), (R, wd, zb)]
            a, g = _hull(f"iso_corner{arm}", _turned(pts, arm))
            assets.append(a)
            geoms.append(g)
        return assets, geoms

    def _world_xml(self):
        p = self.params
        base_top = self._head_base()
        R, h = self._head_size()
        # The head is a column down to the block top, so nothing can slip under it; it sinks into the
        # block as the screw advances (collision bits: screw 4 vs block 2 never collide, the tool sees both).
        z0 = -base_top
        if p.recess == "iso4757":
            assets, head = self._iso_head(z0, R, h)
            bit_assets, _ = self._ph_bit_mesh_xml()
            assets += bit_assets
            friction = f"{p.recess_friction} 0.005 0.0001"
        else:
            assets, head = [], self._v_groove_head(z0, R, h)
            friction = "0.3 0.005 0.0001"
        return self._screw_world(base_top, R, head, friction, assets)

    def _v_groove_head(self, z0: float, R: float, h: float) -> list[str]:
        """Geoms of the head with the V-groove cross (the project's earlier recess)."""
        dv = self.params.groove_depth
        head = []
        for sx in (-1, 1):
            for sy in (-1, 1):
                x = sorted((sx * dv, sx * R))
                y = sorted((sy * dv, sy * R))
                head.append(box_between((x[0], y[0], z0), (x[1], y[1], h)))
        head.append(box_between((-dv, -dv, z0), (dv, dv, h - dv)))
        # Each arm of the cross is a 90 deg V groove: two boxes turned 45 deg about the arm, whose faces
        # run from the groove bottom (depth dv) to the top edge. A blade pressed in centres itself; under
        # torque it rides up the faces (cam-out) unless pushed down.
        t = 0.002
        half_u = (R - dv) / 2
        for arm in range(4):
            ca, sa = np.cos(arm * np.pi / 2), np.sin(arm * np.pi / 2)
            u, v = np.array([ca, sa, 0.0]), np.array([-sa, ca, 0.0])
            for side in (-1, 1):
                slope = (side * v + np.array([0.0, 0.0, 1.0])) / np.sqrt(2)
                normal = (side * v - np.array([0.0, 0.0, 1.0])) / np.sqrt(2)
                face = (dv + half_u) * u + side * (dv / 2) * v + np.array([0.0, 0.0, h - dv / 2])
                rot = np.column_stack([u, slope, np.cross(u, slope)])
                head.append(oriented_box(face + t * normal, (half_u, dv / np.sqrt(2), t), rot))
        return head

    def _screw_world(self, base_top: float, R: float, head: list[str], friction: str, assets: list[str]):
        """The block, counterbore and screw body around the head's geoms, and the thread's equality."""
        p = self.params
        head = [g.replace("/>", ' contype="4" conaffinity="1"/>') for g in head]
        coef = p.pitch / (2 * np.pi)
        c, s = np.cos(self.phase / 2), np.sin(self.phase / 2)
        screw = (
            f'<body name="screw" pos="0 0 {base_top:.6g}" quat="{c:.9g} 0 0 {s:.9g}">'
            # The head seats a tenth of a turn past the mark (36 deg).
            f'<joint name="screw_slide" type="slide" axis="0 0 1" range="{-p.advance - 0.1 * p.pitch:.6g} '
            '0.0005"/>'
            f'<joint name="screw_hinge" type="hinge" axis="0 0 1" frictionloss="{p.thread_friction}" '
            'damping="0.005" armature="0.01"/>'
            '<inertial pos="0 0 0.002" mass="0.5" diaginertia="1e-4 1e-4 1e-4"/>'
            + "\n".join(head).replace('class="fixture"', f'class="fixture" friction="{friction}"')
            + "</body>"
        )
        # A counterbore around the head, so that a bit that skids off the head cannot drop beside it.
        top, a, b = self.entry_height(), R + p.counterbore_gap, R + p.counterbore_gap + 0.006
        collar = [
            box_between((a, -b, 0), (b, b, top)),
            box_between((-b, -b, 0), (-a, b, top)),
            box_between((-a, a, 0), (a, b, top)),
            box_between((-a, -b, 0), (a, -a, top)),
        ]
        fixed = box_between((-0.02, -0.02, -0.004), (0.02, 0.02, 0.0)) + pedestal(p.table_height)
        fixed += "".join(collar)
        fixed = fixed.replace("/>", ' contype="2" conaffinity="2"/>')
        world = f'<body name="object" {pose_attrs(self.object_base_pose)}>{fixed}{screw}</body>'

        extra = (
            '<equality><joint joint1="screw_slide" joint2="screw_hinge" '
            f'polycoef="0 {coef:.9g} 0 0 0" solref="0.002 1" solimp="0.9999 0.9999 0.001"/></equality>'
        )
        if assets:
            extra += "<asset>" + "".join(assets) + "</asset>"
        return world, extra

    def screw_turn(self) -> float:
        """Angle the screw has turned, rad (negative = clockwise from above = fastening)."""
        return float(self.data.qpos[self.model.joint("screw_hinge").qposadr[0]])

    def screw_advance(self) -> float:
        """How far the screw has gone in, m."""
        return -float(self.data.qpos[self.model.joint("screw_slide").qposadr[0]])

    def progress(self) -> dict[str, float]:
        """``advance``: how far the screw went in (m); ``turn``: its rotation (rad, negative = clockwise)."""
        return {"advance": self.screw_advance(), "turn": self.screw_turn()}

    def success(self) -> bool:
        return self.screw_advance() >= self.params.advance

    def slot_yaw(self) -> float:
        """Current angle of the slot cross about the object z axis, rad."""
        return self.phase + self.screw_turn()

    def demo_script(self, guide):
        """Human strategy: seat the bit in the cross, press and turn a quarter, lift, turn back, repeat."""
        p = self.params
        g = guide
        quarter = np.pi / 2
        home = g.yaw
        # Turn on a little past the mark (18 deg): the thread springs back slightly when the push is released.
        far = lambda: self.screw_advance() >= p.advance + 0.05 * p.pitch  # noqa: E731
        # Enough quarter strokes for the whole advance and two re-seats.
        n_strokes = int(np.ceil(4 * p.advance / p.pitch)) + 4
        for stroke_no in range(n_strokes):
            if far():
                break
            # Seat: aim at the slot direction nearest to a start a little anticlockwise of the bottleneck
            # angle (the cross repeats every quarter turn), which leaves wrist range for the stroke.
            top = self.entry_height() - self.screw_advance()
            cands = self.slot_yaw() + quarter * np.arange(-4, 5)
            aim = cands[np.argmin(np.abs(cands - (home + np.deg2rad(30))))] + g.yaw_error
            xy = g.perception_error
            above = (xy[0], xy[1], top + 0.003)
            yield from (g.approach(above, aim) if stroke_no == 0 else g.move(above, aim, speed=0.02))
            yield from g.move((xy[0], xy[1], top - 0.002), speed=0.01, until=lambda: g.lagging(2, 0.0015))
            engaged = lambda t=top: g.tcp()[2] < t - 0.0008  # noqa: E731
            k = 0
            while not engaged() and k < 400:
                # Feel for the slot: turn the bit back and forth and circle, a little wider each time.
                k += 1
                amp = np.deg2rad(min(3.0 + 0.05 * k, 12.0))
                g.yaw = aim + amp * np.sin(2 * np.pi * k / 60.0)
                r = min(0.000004 * k, 0.0015)
                g.pos[:2] = xy + r * np.array([np.cos(2 * np.pi * k / 90.0), np.sin(2 * np.pi * k / 90.0)])
                g.pos[2] = g.tcp()[2] - 0.0015
                yield g.command()
            if not engaged():
                g.pos[2] = g.tcp()[2] + 0.003
                yield from g.move(g.pos, speed=0.02)
                g.relook()
                continue
            yield from g.pause()
            # Stroke: press and turn clockwise (negative yaw about the object z axis).
            push = np.array([0.0, 0.0, p.push_force])
            start = self.screw_turn()
            stroke = lambda s=start: self.screw_turn() <= s - quarter or far()  # noqa: E731
            g.pos[2] = g.tcp()[2] - 0.002
            yield from g.move(
                g.pos, g.yaw - quarter - np.deg2rad(25), ang_speed=np.deg2rad(45), wrench=push, until=stroke
            )
            if far():
                break
            # Lift off and turn back for the next stroke.
            g.pos[2] = g.tcp()[2] + 0.006
            yield from g.move(g.pos, speed=0.02)
        yield from g.hold(0.2)
        yield from g.settle_release()
