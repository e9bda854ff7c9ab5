"""Jitted physics of the rubber-band testbed: band tension, band state machine, pillar and base contact.

Everything here is a function of plain float64 arrays so that the 1 kHz teleoperation kernel can call it;
the code lives in :mod:`netlfd.teleop._loop` (the loop computes the environment force each tick, and numba's
on-disk cache does not notice edits to helpers in other modules); this module gives it its world's name.
:mod:`netlfd.envs.rubber_band` builds the parameter vector (:data:`BAND_PARAMS`) from a
:class:`~netlfd.envs.rubber_band.RubberBandTask` and documents the geometry.

Model (all **[P]**, the paper gives no numbers)
-----------------------------------------------
* The band is a closed elastic loop of rest length ``L0`` and stiffness ``k`` around the anchor pillar and
  one holder: a pillar (start or target) or the tip hook. Its length ``L`` is the open-belt length around
  the two circles (radii ``r_a`` and ``r_holder``, centre distance ``d``), wrap arcs included::

      L = 2 sqrt(d^2 - (r_a - r_h)^2) + pi (r_a + r_h) + 2 (r_a - r_h) asin((r_a - r_h) / d)

  and its tension ``T = k max(0, L - L0)``. On the anchor the band sits at ``band_height`` above the base;
  on the tip, at the hook centre ``x_tip`` (so ``d`` is the 3-D distance there).
* Force of the band on the tip: ``F = -T dL/dx = 2 T cos(beta) u`` with ``u`` the unit vector from the
  hook centre to the anchor's band point and ``sin(beta) = (r_a - r_h) / d`` (both strands pull).
* Contact: the hook is a sphere of radius ``hook_radius`` centred on ``x_tip``; the three pillars are solid
  cylinders on the base plane ``z = z_base``; penalty force ``max(0, k_c delta - b_c v.n) n`` on the
  penetration ``delta`` along the outward normal ``n``, plus Coulomb friction ``mu_c f_n`` against the
  tangential velocity, smoothed by ``tanh(|v_t| / v_slip)`` (the letter's surface model).
* The band sees the hook where a rigid pillar would hold it: the hook centre projected radially out of any
  pillar it penetrates (the penalty lets it sink in by ``F / k_c``; a real pillar does not).

State machine (``state[MODE]``; rules in the order they are tested each tick)
-----------------------------------------------------------------------------
ON_START / ON_TARGET (the band on that pillar, at height ``state[BAND_Z]``):
  *hook* -> ON_TIP: the tip rises through the band's height (``z_prev < band_z <= z_tip``) inside the
  capture zone: horizontal distance to the pillar axis ``<= r_p + r_h + capture_tolerance`` and on the
  pillar's far side (angle to the direction anchor -> pillar ``<= capture_angle``), where the band wraps
  the pillar. The pillar is then *enclosed* by the loop.
ON_TIP (the band on the hook):
  1. *lift over the top*: an enclosed pillar is released when the hook centre rises above its top.
  2. *wrap*: a pillar (start or target) becomes enclosed when the hook is below its top and its axis lies
     between the strands: along the anchor -> tip line between the two, lateral offset ``< r_p + r_h``.
  3. *transfer* -> ON_START / ON_TARGET: the enclosed pillar takes the band once the loop around it is
     at least as long as the loop around the tip (``L_tip <= L_pillar``: the hook is inside the taut band
     and loses contact); the band stays on the pillar at the hook's height.
  4. *over-stretch* -> DROPPED (``REASON_OVERSTRETCH``): ``L > max_stretch * L0``, the band snaps off.
  5. *slack* -> DROPPED (``REASON_SLACK``): ``L <= L0``; only tension holds the band in the hook.
  6. *outside the hook* -> DROPPED (``REASON_HOOK``): the pull direction leaves the cone of half-angle
     ``hold_angle`` around the hook's holding direction (a unit vector fixed in the device frame: the
     follower is a 3-DoF point, its stylus does not turn), and the band slides out of the hook.
  7. *lost the anchor* -> DROPPED (``REASON_ANCHOR``): the strand pulls the band up the anchor pillar
     more steeply than its friction angle, ``z_tip - z_band_anchor > anchor_friction * d_xy``; the band
     climbs over the anchor's top and the pillars lose it.
DROPPED: absorbing; only contact forces remain.

A demonstration succeeds when it ends in ON_TARGET (the band stretched between anchor and target pillar).

Calling it from a 1 kHz loop
----------------------------
Hold ``params = task.environment_array()`` and ``state = initial_state(params, x0)``; each follower tick,
``band_update(params, state, x_f, v_f, dt, f_env)`` (in place, no allocation) gives the environment force
to add to the controller force before saturation, and ``state[MODE]``, ``state[TENSION]`` are what the
operator sees (the band on the video, its pull on the displayed force). This module imports nothing of
:mod:`netlfd`, so it can move as it is next to the loop's kernel (``netlfd.teleop`` must not import
``netlfd.envs``), which also keeps numba's cache correct.
"""

from netlfd.teleop._loop import (  # noqa: F401
    BAND_PARAMS,
    BAND_STATE,
    BAND_Z,
    DROPPED,
    ENCLOSED,
    KIND_RUBBER_BAND,
    LENGTH,
    MODE,
    MODES,
    N_BAND_PARAMS,
    N_BAND_STATE,
    ON_START,
    ON_TARGET,
    ON_TIP,
    REASON,
    REASON_ANCHOR,
    REASON_HOOK,
    REASON_NONE,
    REASON_OVERSTRETCH,
    REASON_SLACK,
    REASONS,
    TENSION,
    Z_PREV,
    _contact,
    band_replay,
    band_step,
    band_update,
    belt_length,
    impedance_rollout,
    initial_state,
)

__all__ = [
    "BAND_PARAMS",
    "BAND_STATE",
    "KIND_RUBBER_BAND",
    "MODES",
    "REASONS",
    "ON_START",
    "ON_TIP",
    "ON_TARGET",
    "DROPPED",
    "belt_length",
    "band_update",
    "band_step",
    "band_replay",
    "impedance_rollout",
    "initial_state",
]
