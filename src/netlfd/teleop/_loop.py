"""The jitted 1 kHz teleoperation loop (the only numba module of :mod:`netlfd.teleop`).

All kernels live here because numba's on-disk cache does not notice edits to helpers in other modules.
The layout of the parameter vector (:data:`PARAMS`) and of the per-tick log (:data:`SIGNALS`) is defined
here for the same reason; :mod:`netlfd.teleop.session` fills the former and reads the latter.

Order within one tick ``k`` (Sec. 9 of the specification):

* leader: receive R2L -> ``F_l* = sat(-F_f_hat)`` -> observers ports 1/2 -> PC1 -> saturation -> operator
  (perception, delay belief, move-and-wait correction, pace, force loop, co-contraction, arm) -> leader
  dynamics -> deadband on ``(x_l, v_l)`` -> send L2R;
* follower: receive L2R -> PD ``F_f`` -> observers ports 3/4 -> PC2 -> TDPA-ER grant -> VE contact ->
  saturation -> follower dynamics -> deadband on ``F_f`` -> send R2L.

Signals logged at tick ``k`` are the states at the start of the tick and the forces computed during it.
A packet sent at tick ``k`` carries the values logged at row ``k``; receivers read them from the log.

The operator (Sec. 6 v2.1 of the specification; parameters in :mod:`netlfd.teleop.operator`) sees the
follower only on the delayed video (``T_vis + tau_v``) and through the displayed force (``tau_h``): the
signed cross-track distance of the seen pen to the nearest outline point, and the stroke's grey. Its delay
belief relaxes (``tau_adapt``) toward ``rho`` times the lag it observes at the approach and at each
sub-movement onset; gains, waits and pace come from that belief, never from the channel's delay.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# --- parameter vector ---------------------------------------------------------------------------------------
PARAMS = (
    "dt",
    "substeps",
    "kp",
    "kd",
    "f_max",
    "m_dev",
    "b_dev",
    "f_coul",
    "v_coul",
    "quant",
    "vel_window",  # ticks; 0 = true velocity
    "dbp",
    "floors",
    "x_floor",
    "v_floor",
    "f_floor",
    "de_th",
    "pc_mode",  # 0 off, 1 standard TDPA, 2 TDPA-ER
    "gamma",
    "v_eps",
    "per_axis",
    "damp_max",
    "visual_delay",  # 1: the video of the remote side suffers the R2L delay, 0: local screen
    "hold_end",  # s after lift-off start at which the demonstration ends
    "db_position",  # 1: the L2R deadband also triggers on position (OR with velocity), 0: velocity only
    # operator (Participant fields, Sec. 6.5)
    "tau_v",
    "tau_h",
    "tau_p",
    "t_n",
    "t_plan",
    "e_th",
    "e_stop",
    "t_sub",
    "t_r",
    "patience",
    "stall_timeout",
    "tau_adapt",
    "belief_share",
    "lag_perception_sd",
    "d_0",
    "d_g",
    "k_h",
    "b_h",
    "cocontraction_gain",
    "osc_force",
    "osc_position",
    "w_h",
    "weber",
    "remnant_ratio",
    "sigma_sdn",
    "sigma_ind",
    "m_h",
    "v_app",
    "f_contact",
    "tau_lift",
    "crossover",
    "integral_limit",
    # per demonstration (TrialState)
    "k_loop_hat",  # loop stiffness learned at the warm-up times this demonstration's error, N/m
    "belief0",  # delay belief at the start, s
    "path_mode",  # 1: follow a 3-D via-point path without a contact force goal (rubber band), 0: surface
)
P = {name: i for i, name in enumerate(PARAMS)}
N_PARAMS = len(PARAMS)
_DT, _NSUB, _KP, _KD, _FMAX, _MDEV, _BDEV, _FCOUL, _VCOUL, _QUANT, _VWIN = range(11)
_DBP, _FLOORS, _XFL, _VFL, _FFL, _DETH, _PCMODE, _GAMMA, _VEPS, _PERAXIS, _DMAX = range(11, 22)
_VISD, _HOLD, _DBPOS = range(22, 25)
_TAUV, _TAUH, _TAUP, _TN, _TPLAN, _ETH, _ESTOP, _TSUB, _TR, _KAPPA, _STALL = range(25, 36)
_TADAPT, _RHO, _LAGSD, _D0, _DG, _KH, _BH, _CCG, _OSCF, _OSCX, _WH, _WEBER = range(36, 48)
_REM, _SSDN, _SIND, _MH, _VAPP, _FCON, _TLIFT, _XOVER, _ILIM, _KLOOP, _BEL0 = range(48, 59)
_PATHM = 59
assert N_PARAMS == 60

# environment (layout netlfd.teleop.task.ENV_PARAMS)
_EKIND, _EZS, _EKENV, _EBENV, _EMU, _EVS, _EFSAT, _EFDEP = range(8)
# path table columns: the outline on the screen, its normal, the remembered plan and force profile, and the
# heights of a 3-D path (zero on a surface)
PATH_COLUMNS = (
    "x",
    "y",
    "nx",
    "ny",
    "plan_x",
    "plan_y",
    "force_remembered",
    "z",
    "plan_z",
    "next_gate",
    "expected_fx",
    "expected_fy",
    "expected_fz",
)
#: ``next_gate`` is the progress of the next via-point at which the operator waits until it sees the tip
#: there (> 1: none ahead); ``expected_f*`` the environment force it expects on a 3-D path (N).

# --- per-tick log -------------------------------------------------------------------------------------------
# (name, width, unit, description)
SIGNALS: tuple[tuple[str, int, str, str], ...] = (
    ("t", 1, "s", "time of the tick"),
    ("x_l", 3, "m", "leader stylus position"),
    ("v_l", 3, "m/s", "leader stylus velocity"),
    ("v_l_est", 3, "m/s", "leader velocity estimate used by observer, PC1 and the L2R packet"),
    ("f_h", 3, "N", "human hand force on the leader stylus"),
    ("f_l_des", 3, "N", "desired leader force F_l* = sat(-F_f_hat), before PC1"),
    ("f_l", 3, "N", "displayed leader force F_l, after PC1 and saturation"),
    ("x_f", 3, "m", "follower pencil-tip position"),
    ("v_f", 3, "m/s", "follower velocity"),
    ("v_f_est", 3, "m/s", "follower velocity estimate used by PD, observer and PC2"),
    ("f_f", 3, "N", "follower PD force F_f, before PC2 (sent R2L)"),
    ("f_c", 3, "N", "follower controller force F_c, after PC2, before saturation"),
    ("f_env", 3, "N", "virtual-environment contact force (normal + friction), before saturation"),
    ("sat_scale", 1, "1", "force-limit factor at the follower: on F_c + F_env (virtual), on F_c (band)"),
    ("f_n", 1, "N", "normal contact force F_n"),
    ("intensity", 1, "1", "pencil intensity I = clip(F_n / F_sat, 0, 1), 0 below the deposit force"),
    ("x_l_hat", 3, "m", "leader position held at the follower (deadband + delay, ZOH)"),
    ("v_l_hat", 3, "m/s", "leader velocity held at the follower"),
    ("f_f_hat", 3, "N", "follower force held at the leader"),
    ("e1", 3, "J", "E_1: port-1 input energy (L2R, leader)"),
    ("e2_des", 3, "J", "E_2^R2L: port-2 output energy before PC1"),
    ("e2_out", 3, "J", "E_2,out: port-2 output energy after PC1"),
    ("w1", 3, "J", "W_diss^PC1: energy dissipated by PC1"),
    ("e3", 3, "J", "E_3: port-3 input energy (R2L, follower)"),
    ("e4_des", 3, "J", "E_4^L2R: port-4 output energy before PC2"),
    ("e4_out", 3, "J", "E_4,out: port-4 output energy after PC2"),
    ("w2", 3, "J", "W_diss^PC2: energy dissipated by PC2"),
    ("g", 3, "J", "G: cumulative energy grant of the follower to the leader"),
    ("g_hat", 3, "J", "grant held at the leader"),
    ("e1_hat", 3, "J", "E_1 held at the follower"),
    ("e2_hat", 3, "J", "E_2,out held at the follower"),
    ("pending_pc1", 3, "J", "excess of E_2,out over its bound that PC1 could not dissipate yet"),
    ("pending_pc2", 3, "J", "excess of E_4,out over its bound that PC2 could not dissipate yet"),
    ("sent_l2r", 1, "1", "1 if the leader sent a packet at this tick"),
    ("sent_r2l", 1, "1", "1 if the follower sent a packet at this tick"),
    ("held_l2r_tsend", 1, "s", "send time of the L2R packet held at the follower (-1: initial value)"),
    ("held_r2l_tsend", 1, "s", "send time of the R2L packet held at the leader (-1: initial value)"),
    ("progress", 1, "1", "operator's planned progress s in [0, 1]"),
    ("progress_seen", 1, "1", "progress of the outline point nearest to the seen pen"),
    ("e_perp", 1, "m", "perceived signed cross-track error of the seen pen (remnant included)"),
    ("delay_belief", 1, "s", "operator's belief of the one-way delay"),
    ("correction", 2, "m", "operator's accumulated visual correction of the hand (x, y)"),
    ("submovement", 1, "1", "1 while a corrective sub-movement is in flight"),
    ("waiting", 1, "1", "1 while the operator waits for a correction's consequences"),
    ("stalled", 1, "1", "1 while the pace is stopped by a large perceived error"),
    ("cocontraction", 1, "1", "factor on the arm's stiffness and damping"),
    ("z_int", 1, "m", "operator's intended stylus height"),
    ("x_eq", 3, "m", "operator's arm equilibrium point"),
    ("k_z", 1, "m/(N s)", "force-loop proportional gain from the believed round trip"),
    ("phase", 1, "1", "operator phase: 0 approach, 1 writing, 2 lift-off"),
    ("f_perceived", 1, "N", "operator's fused normal-force estimate"),
    ("env_mode", 1, "1", "world state code (rubber band: 0 on start, 1 on tip, 2 on target, 3 dropped)"),
    ("env_tension", 1, "N", "band tension (rubber band; 0 on a surface)"),
)
OFFSET: dict[str, int] = {}
_o = 0
for _name, _w, _u, _d in SIGNALS:
    OFFSET[_name] = _o
    _o += _w
N_COLS = _o
del _o, _name, _w, _u, _d

C_T = OFFSET["t"]
C_XL = OFFSET["x_l"]
C_VL = OFFSET["v_l"]
C_VLE = OFFSET["v_l_est"]
C_FH = OFFSET["f_h"]
C_FLD = OFFSET["f_l_des"]
C_FL = OFFSET["f_l"]
C_XF = OFFSET["x_f"]
C_VF = OFFSET["v_f"]
C_VFE = OFFSET["v_f_est"]
C_FF = OFFSET["f_f"]
C_FC = OFFSET["f_c"]
C_FENV = OFFSET["f_env"]
C_SAT = OFFSET["sat_scale"]
C_FN = OFFSET["f_n"]
C_INT = OFFSET["intensity"]
C_XLH = OFFSET["x_l_hat"]
C_VLH = OFFSET["v_l_hat"]
C_FFH = OFFSET["f_f_hat"]
C_E1 = OFFSET["e1"]
C_E2D = OFFSET["e2_des"]
C_E2O = OFFSET["e2_out"]
C_W1 = OFFSET["w1"]
C_E3 = OFFSET["e3"]
C_E4D = OFFSET["e4_des"]
C_E4O = OFFSET["e4_out"]
C_W2 = OFFSET["w2"]
C_G = OFFSET["g"]
C_GH = OFFSET["g_hat"]
C_E1H = OFFSET["e1_hat"]
C_E2H = OFFSET["e2_hat"]
C_PEND1 = OFFSET["pending_pc1"]
C_PEND2 = OFFSET["pending_pc2"]
C_SL2R = OFFSET["sent_l2r"]
C_SR2L = OFFSET["sent_r2l"]
C_HL2R = OFFSET["held_l2r_tsend"]
C_HR2L = OFFSET["held_r2l_tsend"]
C_S = OFFSET["progress"]
C_SSEEN = OFFSET["progress_seen"]
C_EPERP = OFFSET["e_perp"]
C_BELIEF = OFFSET["delay_belief"]
C_CORR = OFFSET["correction"]
C_SUB = OFFSET["submovement"]
C_WAIT = OFFSET["waiting"]
C_STALL = OFFSET["stalled"]
C_CC = OFFSET["cocontraction"]
C_ZINT = OFFSET["z_int"]
C_XEQ = OFFSET["x_eq"]
C_KZ = OFFSET["k_z"]
C_PHASE = OFFSET["phase"]
C_FHAT = OFFSET["f_perceived"]
C_ENVM = OFFSET["env_mode"]
C_ENVT = OFFSET["env_tension"]


# --- small kernels ------------------------------------------------------------------------------------------
@njit(cache=True)
def db_trigger(s, s_tx, dbp, floors, floor):
    """Weber deadband test of sample ``s`` (n,) against the last transmitted ``s_tx`` (n,).

    Transmit iff the sample changed and ``||s - s_tx|| >= max(dbp ||s_tx||, floor)`` (``floors``) or
    ``>= dbp (||s_tx|| + 1e-5)`` (reference code, no floors).
    """
    d2 = 0.0
    n2 = 0.0
    for i in range(s.shape[0]):
        d2 += (s[i] - s_tx[i]) ** 2
        n2 += s_tx[i] ** 2
    if d2 <= 0.0:
        return False
    d = math.sqrt(d2)
    n = math.sqrt(n2)
    if floors:
        thr = max(dbp * n, floor)
    else:
        thr = dbp * (n + 1e-5)
    return d >= thr


@njit(cache=True)
def deadband_encode(signal, dbp, floors, floor):
    """Run the deadband codec over a whole signal (T, n): returns (sent (T,) bool, ZOH output (T, n))."""
    n_t = signal.shape[0]
    sent = np.zeros(n_t, dtype=np.bool_)
    out = np.empty_like(signal)
    s_tx = signal[0].copy()
    sent[0] = True
    out[0] = s_tx
    for k in range(1, n_t):
        if db_trigger(signal[k], s_tx, dbp, floors, floor):
            s_tx[:] = signal[k]
            sent[k] = True
        out[k] = s_tx
    return sent, out


@njit(cache=True)
def _sat(f, fmax):
    n = math.sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2])
    if n > fmax:
        c = fmax / n
        for i in range(3):
            f[i] *= c


@njit(cache=True)
def _quant(x, q):
    if q > 0.0:
        return np.round(x / q) * q
    return x


@njit(cache=True)
def _power(f, v, c, per_axis):
    if per_axis:
        return f[c] * v[c]
    return f[0] * v[0] + f[1] * v[1] + f[2] * v[2]


@njit(cache=True)
def _observe(f, v, per_axis, nch, dt, e_in, e_des, e_out):
    """Sign-separated port observers: output power accumulates in e_des and e_out, input in e_in."""
    for c in range(nch):
        p = _power(f, v, c, per_axis)
        if p > 0.0:
            e_des[c] += p * dt
            e_out[c] += p * dt
        else:
            e_in[c] -= p * dt


@njit(cache=True)
def _pc(f, v, c, per_axis, bound, active, v_eps, dt, dmax, e_out, w, pend):
    """Impedance-type passivity controller on channel ``c``: damp ``f`` so that ``e_out <= bound``."""
    excess = e_out[c] - bound
    if active and excess > 0.0:
        if per_axis:
            vsq = v[c] * v[c]
        else:
            vsq = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
        if vsq > v_eps * v_eps:
            alpha = excess / (dt * vsq)
            if alpha > dmax:
                alpha = dmax
            diss = alpha * dt * vsq
            if per_axis:
                f[c] -= alpha * v[c]
            else:
                for i in range(3):
                    f[i] -= alpha * v[i]
            e_out[c] -= diss
            w[c] += diss
    pend[c] = max(0.0, e_out[c] - bound)


@njit(cache=True)
def _path_at(path, s, col):
    """Column ``col`` of the path table at progress ``s`` (linear interpolation)."""
    n = path.shape[0]
    u = min(max(s, 0.0), 1.0) * (n - 1)
    i = int(u)
    if i >= n - 1:
        i = n - 2
    a = u - i
    return path[i, col] + a * (path[i + 1, col] - path[i, col])


@njit(cache=True)
def _nearest(path, px, py, pz, i0, window):
    """Nearest point of the path (columns 0, 1, 7) to ``(px, py, pz)``: ``(index, progress, ex, ey, ez)``
    with ``e`` the vector from that point to the given one.

    Searches vertices ``i0 +- window`` (all of them when ``i0 < 0``), then projects onto the two segments
    beside the nearest vertex. On a surface (heights 0) call it with ``pz = 0``: the in-plane result.
    """
    n = path.shape[0]
    lo, hi = 0, n
    if i0 >= 0:
        lo = max(0, i0 - window)
        hi = min(n, i0 + window + 1)
    best = -1
    bd = 1e300
    for i in range(lo, hi):
        d = (path[i, 0] - px) ** 2 + (path[i, 1] - py) ** 2 + (path[i, 7] - pz) ** 2
        if d < bd:
            bd = d
            best = i
    u_best = float(best)
    bd = 1e300
    for j in (best - 1, best):
        if j < 0 or j >= n - 1:
            continue
        ax, ay, az = path[j, 0], path[j, 1], path[j, 7]
        bx, by, bz = path[j + 1, 0] - ax, path[j + 1, 1] - ay, path[j + 1, 7] - az
        bb = bx * bx + by * by + bz * bz
        a = ((px - ax) * bx + (py - ay) * by + (pz - az) * bz) / bb if bb > 0.0 else 0.0
        a = min(max(a, 0.0), 1.0)
        d = (ax + a * bx - px) ** 2 + (ay + a * by - py) ** 2 + (az + a * bz - pz) ** 2
        if d < bd:
            bd = d
            u_best = j + a
    s = u_best / (n - 1)
    return (
        best,
        s,
        px - _path_at(path, s, 0),
        py - _path_at(path, s, 1),
        pz - _path_at(path, s, 7),
    )


@njit(cache=True)
def _minjerk(tau):
    if tau <= 0.0:
        return 0.0
    if tau >= 1.0:
        return 1.0
    return tau * tau * tau * (10.0 - 15.0 * tau + 6.0 * tau * tau)


@njit(cache=True)
def _sos_step(sos, z, x):
    """One sample of a second-order-sections filter (direct form II transposed, as scipy's sosfilt)."""
    for j in range(sos.shape[0]):
        y = sos[j, 0] * x + z[j, 0]
        z[j, 0] = sos[j, 1] * x - sos[j, 4] * y + z[j, 1]
        z[j, 1] = sos[j, 2] * x - sos[j, 5] * y
        x = y
    return x


@njit(cache=True)
def _integrate(x, v, f, mass, b, fc, vc, h, nsub):
    for _ in range(nsub):
        for i in range(3):
            a = (f[i] - b * v[i] - fc * math.tanh(v[i] / vc)) / mass
            v[i] += a * h
            x[i] += v[i] * h


# --- rubber-band world (environment kind 1) ----------------------------------------------------------------
# The physics and rules of netlfd.envs.rubber_band, which documents the model; they live here because the
# loop computes the environment force each tick and numba's cache sees edits only within one module.
#: Code of the rubber-band world in ``params[0]`` (the letter's penalty plane is 0).
KIND_RUBBER_BAND = 1.0

#: Layout of the parameter vector (m, N/m, N s/m, rad; hold direction a unit vector).
BAND_PARAMS = (
    "kind",
    "z_base",
    "anchor_x",
    "anchor_y",
    "anchor_r",
    "anchor_h",
    "start_x",
    "start_y",
    "start_r",
    "start_h",
    "target_x",
    "target_y",
    "target_r",
    "target_h",
    "band_height",
    "rest_length",
    "stiffness",
    "max_stretch",
    "hook_radius",
    "capture_tolerance",
    "capture_angle",
    "hold_angle",
    "hold_x",
    "hold_y",
    "hold_z",
    "anchor_friction",
    "k_contact",
    "b_contact",
    "mu_contact",
    "v_slip",
)
N_BAND_PARAMS = len(BAND_PARAMS)
(_KIND, _ZB, _AX, _AY, _AR, _AH) = range(6)
_PILLAR0 = 6  # start pillar x, y, r, h at 6..9, target at 10..13
(_HB, _L0, _KB, _LAM, _RH, _CTOL, _CANG, _HANG, _HX, _HY, _HZ, _MU, _KC, _BC, _MUC, _VSL) = range(14, 30)
assert N_BAND_PARAMS == 30

#: Layout of the state vector: mode code, enclosed pillar (-1 none, 0 start, 1 target), the band's height
#: on the pillar holding it (m), the tip height of the previous tick (m), failure reason code, band length
#: L (m) and tension T (N) (the last two are outputs).
BAND_STATE = ("mode", "enclosed", "band_z", "z_prev", "reason", "length", "tension")
N_BAND_STATE = len(BAND_STATE)
MODE, ENCLOSED, BAND_Z, Z_PREV, REASON, LENGTH, TENSION = range(7)

ON_START, ON_TIP, ON_TARGET, DROPPED = 0, 1, 2, 3
MODES = ("on_start", "on_tip", "on_target", "dropped")
REASON_NONE, REASON_OVERSTRETCH, REASON_SLACK, REASON_HOOK, REASON_ANCHOR = 0, 1, 2, 3, 4
REASONS = (
    "",
    "over-stretched: the band snapped off",
    "slack: the band fell out of the hook",
    "pulled outside the hook: the band slid off the tip",
    "lost the anchor: the band climbed over the anchor pillar",
)


@njit(cache=True)
def belt_length(d: float, r1: float, r2: float) -> float:
    """Length (m) of a taut loop around two circles of radii ``r1``, ``r2`` (m), centres ``d`` apart."""
    dr = r1 - r2
    if d <= abs(dr) + 1e-12:  # one circle inside the other: the loop hugs the larger one
        d = abs(dr) + 1e-12
    return 2.0 * math.sqrt(d * d - dr * dr) + math.pi * (r1 + r2) + 2.0 * dr * math.asin(dr / d)


@njit(cache=True)
def _contact(cx, cy, z0, r, h, rh, kc, bc, mu, vs, x, v, f):
    """Add the penalty force of a solid cylinder (axis (cx, cy), base z0, radius r, height h) on the hook,
    with Coulomb friction ``mu`` smoothed over the slip speed ``vs`` (the letter surface's friction law)."""
    dx = x[0] - cx
    dy = x[1] - cy
    rho = math.sqrt(dx * dx + dy * dy)
    top = z0 + h
    # distance and outward normal from the nearest surface point, case by case (a normal taken from the
    # difference of two nearly equal points would point anywhere when the hook touches the surface)
    if rho > r:
        er = rho - r
        ez = x[2] - min(max(x[2], z0), top)  # 0 beside the side, > 0 above the rim, < 0 below the base
        dist = math.sqrt(er * er + ez * ez)
        if dist >= rh:
            return
        delta = rh - dist
        if dist > 0.0:
            nx, ny, nz = dx / rho * er / dist, dy / rho * er / dist, ez / dist
        else:
            nx, ny, nz = dx / rho, dy / rho, 0.0
    elif x[2] > top:
        dist = x[2] - top
        if dist >= rh:
            return
        delta = rh - dist
        nx, ny, nz = 0.0, 0.0, 1.0
    elif x[2] < z0:
        dist = z0 - x[2]
        if dist >= rh:
            return
        delta = rh - dist
        nx, ny, nz = 0.0, 0.0, -1.0
    else:
        # the hook centre is inside the pillar: push it out through the nearer face
        side = r - rho
        up = top - x[2]
        if up <= side or rho == 0.0:
            nx, ny, nz = 0.0, 0.0, 1.0
            delta = rh + up
        else:
            nx, ny, nz = dx / rho, dy / rho, 0.0
            delta = rh + side
    vn = v[0] * nx + v[1] * ny + v[2] * nz
    fn = kc * delta - bc * vn
    if fn > 0.0:
        f[0] += fn * nx
        f[1] += fn * ny
        f[2] += fn * nz
        _friction(fn, mu, vs, v[0] - vn * nx, v[1] - vn * ny, v[2] - vn * nz, f)


@njit(cache=True)
def _friction(fn, mu, vs, tx, ty, tz, f):
    """Add smoothed Coulomb friction ``-mu fn tanh(|v_t| / vs) v_t / |v_t|`` for tangential velocity v_t."""
    vt = math.sqrt(tx * tx + ty * ty + tz * tz)
    if vt > 0.0 and mu > 0.0:
        ft = mu * fn * math.tanh(vt / vs) / vt
        f[0] -= ft * tx
        f[1] -= ft * ty
        f[2] -= ft * tz


@njit(cache=True)
def _outside_pillars(params, x_tip):
    """Hook centre (x, y) pushed radially out of any pillar whose top is above it, to ``r_p + r_h``."""
    px = x_tip[0]
    py = x_tip[1]
    rh = params[_RH]
    z0 = params[_ZB]
    for p in range(3):
        if p == 2:
            cx, cy, r, h = params[_AX], params[_AY], params[_AR], params[_AH]
        else:
            o = _PILLAR0 + 4 * p
            cx, cy, r, h = params[o], params[o + 1], params[o + 2], params[o + 3]
        if x_tip[2] >= z0 + h:
            continue
        dx = px - cx
        dy = py - cy
        rho = math.sqrt(dx * dx + dy * dy)
        if 0.0 < rho < r + rh:
            px = cx + dx * (r + rh) / rho
            py = cy + dy * (r + rh) / rho
    return px, py


@njit(cache=True)
def band_update(params, state, x_tip, v_tip, dt, force):
    """Advance the band by one tick in place and write the force on the tip.

    Parameters
    ----------
    params : ndarray, shape (len(BAND_PARAMS),)
        World parameters, layout :data:`BAND_PARAMS`.
    state : ndarray, shape (len(BAND_STATE),)
        Band state, layout :data:`BAND_STATE`; updated in place.
    x_tip, v_tip : ndarray, shape (3,)
        Hook-centre position (m) and velocity (m/s) in the device frame.
    dt : float
        Tick length, s (the quasi-static band does not need it; kept for the loop's calling convention).
    force : ndarray, shape (3,)
        Output: band tension (when on the tip) plus pillar and base contact, N.
    """
    z0 = params[_ZB]
    rh = params[_RH]
    kc = params[_KC]
    bc = params[_BC]
    mu = params[_MUC]
    vs = params[_VSL]
    ax = params[_AX]
    ay = params[_AY]
    ra = params[_AR]
    za = z0 + params[_HB]
    l0 = params[_L0]
    kb = params[_KB]
    force[0] = 0.0
    force[1] = 0.0
    force[2] = 0.0
    # contact: anchor, start and target pillars, base plane
    _contact(ax, ay, z0, ra, params[_AH], rh, kc, bc, mu, vs, x_tip, v_tip, force)
    for p in range(2):
        o = _PILLAR0 + 4 * p
        cx, cy, r, h = params[o], params[o + 1], params[o + 2], params[o + 3]
        _contact(cx, cy, z0, r, h, rh, kc, bc, mu, vs, x_tip, v_tip, force)
    pen = z0 + rh - x_tip[2]
    if pen > 0.0:
        fn = kc * pen - bc * v_tip[2]
        if fn > 0.0:
            force[2] += fn
            _friction(fn, mu, vs, v_tip[0], v_tip[1], 0.0, force)

    mode = int(state[MODE])
    if mode == ON_START or mode == ON_TARGET:
        p = 0 if mode == ON_START else 1
        o = _PILLAR0 + 4 * p
        cx, cy, rp = params[o], params[o + 1], params[o + 2]
        ux = cx - ax
        uy = cy - ay
        dap = math.sqrt(ux * ux + uy * uy)
        rx = x_tip[0] - cx
        ry = x_tip[1] - cy
        rho = math.sqrt(rx * rx + ry * ry)
        zb = state[BAND_Z]
        hooked = (
            rho > 0.0
            and rho <= rp + rh + params[_CTOL]
            and (rx * ux + ry * uy) >= math.cos(params[_CANG]) * rho * dap
            and state[Z_PREV] < zb <= x_tip[2]
        )
        if hooked:
            mode = ON_TIP
            state[ENCLOSED] = p
        else:
            lp = belt_length(dap, ra, rp)
            state[LENGTH] = lp
            state[TENSION] = kb * max(0.0, lp - l0)

    if mode == ON_TIP:
        # the band sees the hook where a rigid pillar would hold it: the penalty contact lets the hook sink
        # into a pillar by F / k_c (millimetres under the band's pull), a real pillar does not
        hx_, hy_ = _outside_pillars(params, x_tip)
        wx = ax - hx_
        wy = ay - hy_
        wz = za - x_tip[2]
        dxy = math.sqrt(wx * wx + wy * wy)
        d = math.sqrt(dxy * dxy + wz * wz)
        length = belt_length(d, ra, rh)
        e = int(state[ENCLOSED])
        if e >= 0 and x_tip[2] > z0 + params[_PILLAR0 + 4 * e + 3]:
            e = -1  # rule 1: lifted over the top
        if e < 0 and dxy > 0.0:
            for p in range(2):
                o = _PILLAR0 + 4 * p
                if x_tip[2] < z0 + params[o + 3]:
                    sx = params[o] - ax
                    sy = params[o + 1] - ay
                    along = -(sx * wx + sy * wy) / dxy
                    lateral = abs(sx * wy - sy * wx) / dxy
                    if 0.0 < along < dxy and lateral < params[o + 2] + rh:
                        e = p  # rule 2: the strands wrap the pillar
                        break
        state[ENCLOSED] = e
        transferred = False
        if e >= 0:
            o = _PILLAR0 + 4 * e
            sx = params[o] - ax
            sy = params[o + 1] - ay
            lp = belt_length(math.sqrt(sx * sx + sy * sy), ra, params[o + 2])
            if length <= lp:  # rule 3: the pillar holds the band, the hook comes free
                transferred = True
                mode = ON_START if e == 0 else ON_TARGET
                state[BAND_Z] = min(max(x_tip[2], z0), z0 + params[o + 3])
                state[ENCLOSED] = -1.0
                state[LENGTH] = lp
                state[TENSION] = kb * max(0.0, lp - l0)
        if not transferred:
            hx, hy, hz = params[_HX], params[_HY], params[_HZ]
            cos_hold = (wx * hx + wy * hy + wz * hz) / d if d > 0.0 else 1.0
            reason = REASON_NONE
            if length > params[_LAM] * l0:
                reason = REASON_OVERSTRETCH
            elif length <= l0:
                reason = REASON_SLACK
            elif cos_hold < math.cos(params[_HANG]):
                reason = REASON_HOOK
            elif -wz > params[_MU] * dxy:
                reason = REASON_ANCHOR
            if reason != REASON_NONE:
                mode = DROPPED
                state[REASON] = reason
                state[ENCLOSED] = -1.0
                state[LENGTH] = 0.0
                state[TENSION] = 0.0
            else:
                tension = kb * (length - l0)
                dr = ra - rh
                scale = 2.0 * tension * math.sqrt(max(d * d - dr * dr, 0.0)) / (d * d)
                force[0] += scale * wx
                force[1] += scale * wy
                force[2] += scale * wz
                state[LENGTH] = length
                state[TENSION] = tension
    state[MODE] = mode
    state[Z_PREV] = x_tip[2]


@njit(cache=True)
def band_step(params, state, x_tip, v_tip, dt):
    """One tick without side effects: ``(force (3,) N, new_state)`` (see :func:`band_update`)."""
    new_state = state.copy()
    force = np.zeros(3)
    band_update(params, new_state, x_tip, v_tip, dt, force)
    return force, new_state


@njit(cache=True)
def initial_state(params, x_tip):
    """State at the start of a demonstration: the band on the start pillar at ``band_height``.

    Parameters
    ----------
    params : ndarray, shape (len(BAND_PARAMS),)
    x_tip : ndarray, shape (3,)
        Tip position at the start, m (its height starts the hook's crossing test).

    Returns
    -------
    state : ndarray, shape (len(BAND_STATE),)
    """
    state = np.zeros(N_BAND_STATE)
    state[MODE] = ON_START
    state[ENCLOSED] = -1.0
    state[BAND_Z] = params[_ZB] + params[_HB]
    state[Z_PREV] = x_tip[2]
    sx = params[_PILLAR0] - params[_AX]
    sy = params[_PILLAR0 + 1] - params[_AY]
    state[LENGTH] = belt_length(math.sqrt(sx * sx + sy * sy), params[_AR], params[_PILLAR0 + 2])
    state[TENSION] = params[_KB] * max(0.0, state[LENGTH] - params[_L0])
    return state


@njit(cache=True)
def band_replay(params, state0, x_tip, dt, forces, states):
    """Replay a tip trajectory through :func:`band_update` (velocity by backward difference).

    Parameters
    ----------
    params : ndarray, shape (len(BAND_PARAMS),)
    state0 : ndarray, shape (len(BAND_STATE),)
        State before the first sample (not modified).
    x_tip : ndarray, shape (T, 3)
        Tip positions at a fixed rate, m.
    dt : float
        Sample period, s.
    forces : ndarray, shape (T, 3)
        Output: force on the tip at each sample, N.
    states : ndarray, shape (T, len(BAND_STATE))
        Output: state after each sample.
    """
    state = state0.copy()
    v = np.zeros(3)
    f = np.zeros(3)
    for t in range(x_tip.shape[0]):
        if t > 0:
            for i in range(3):
                v[i] = (x_tip[t, i] - x_tip[t - 1, i]) / dt
        band_update(params, state, x_tip[t], v, dt, f)
        for i in range(3):
            forces[t, i] = f[i]
        for i in range(N_BAND_STATE):
            states[t, i] = state[i]


@njit(cache=True)
def impedance_rollout(params, state, attractor, stiffness, damping, device, x_out, v_out, f_out, states_out):
    """The follower alone in the rubber-band world, driven by a variable impedance (NetLfD Eq. 13).

    Each tick the command is ``u = K_t (y_t - x) - D_t v``, saturated to the device's force limit; the
    world adds the band and contact force; the device integrates both with its damping and friction.

    Parameters
    ----------
    params : ndarray, shape (len(BAND_PARAMS),)
    state : ndarray, shape (len(BAND_STATE),)
        Band state at the start; updated in place.
    attractor : ndarray, shape (T, 3)
        Attractor y_t per tick, m; the tip starts at rest at ``attractor[0]``.
    stiffness, damping : ndarray, shape (T, 3, 3)
        K_t (N/m) and D_t (N s/m) per tick.
    device : ndarray, shape (7,)
        dt (s), mass (kg), damping (N s/m), Coulomb friction (N) and its smoothing speed (m/s), force limit
        (N), substeps per tick.
    x_out, v_out, f_out : ndarray, shape (T, 3)
        Output: tip position (m) and velocity (m/s) at the start of each tick and the environment force
        on the tip during it (N).
    states_out : ndarray, shape (T, len(BAND_STATE))
        Output: band state after each tick.
    """
    dt, mass, b, fcoul, vcoul, fmax = device[0], device[1], device[2], device[3], device[4], device[5]
    nsub = int(device[6])
    h = dt / nsub
    x = attractor[0].copy()
    v = np.zeros(3)
    fenv = np.zeros(3)
    u = np.zeros(3)
    ftot = np.zeros(3)
    for t in range(attractor.shape[0]):
        for i in range(3):
            x_out[t, i] = x[i]
            v_out[t, i] = v[i]
        band_update(params, state, x, v, dt, fenv)
        for i in range(3):
            u[i] = 0.0
            for j in range(3):
                u[i] += stiffness[t, i, j] * (attractor[t, j] - x[j]) - damping[t, i, j] * v[j]
        _sat(u, fmax)
        for i in range(3):
            ftot[i] = u[i] + fenv[i]
            f_out[t, i] = fenv[i]
        for i in range(state.shape[0]):
            states_out[t, i] = state[i]
        _integrate(x, v, ftot, mass, b, fcoul, vcoul, h, nsub)


# --- the loop -----------------------------------------------------------------------------------------------
@njit(cache=True)
def run_session(
    par,
    path,
    env,
    env_state,
    delay_l2r,
    delay_r2l,
    arrival_l2r,
    arrival_r2l,
    noise,
    lag_draws,
    osc_sos,
    x0,
    log,
):
    """Simulate up to ``log.shape[0]`` ticks; returns the number of ticks used.

    Parameters
    ----------
    par : (N_PARAMS,) float64
        Parameters, layout :data:`PARAMS`.
    path : (Np, 9) float64
        Outline and plan table at uniform progress ``s``, columns :data:`PATH_COLUMNS`.
    env : (E,) float64
        Environment: kind 0, the plane of :data:`netlfd.teleop.task.ENV_PARAMS`; kind 1, the rubber band
        of :data:`BAND_PARAMS`.
    env_state : (N_BAND_STATE,) float64
        State of the rubber band (updated in place; unused on the plane).
    delay_l2r, delay_r2l : (T,) float64
        Delay (s) of a packet sent at each tick.
    arrival_l2r, arrival_r2l : (T,) int64
        Processing tick of a packet sent at each tick, ``-1`` if it is lost.
    noise : (13, T) float64
        Operator noise (:data:`netlfd.teleop.operator.NOISE_COLUMNS`).
    lag_draws : (L,) float64
        Standard normal draws, one per lag observation of the operator.
    osc_sos : (n_sections, 6) float64
        Band-pass (2-8 Hz) of the operator's oscillation detector, second-order sections.
    x0 : (3,) float64
        Start position of both devices, m.
    log : (T, N_COLS) float64
        Output, written row by row (layout :data:`SIGNALS`).
    """
    n = log.shape[0]
    dt = par[_DT]
    nsub = int(par[_NSUB])
    h = dt / nsub
    kp, kd, fmax = par[_KP], par[_KD], par[_FMAX]
    mdev, bdev, fcoul, vcoul, q = par[_MDEV], par[_BDEV], par[_FCOUL], par[_VCOUL], par[_QUANT]
    nwin = int(par[_VWIN])
    dbp, floors = par[_DBP], par[_FLOORS] > 0.5
    xfl, vfl, ffl, deth = par[_XFL], par[_VFL], par[_FFL], par[_DETH]
    pcmode = int(par[_PCMODE])
    pc_on = pcmode > 0
    gamma, veps, dmax = par[_GAMMA], par[_VEPS], par[_DMAX]
    per_axis = par[_PERAXIS] > 0.5
    nch = 3 if per_axis else 1
    visd, hold_end, db_pos = par[_VISD] > 0.5, par[_HOLD], par[_DBPOS] > 0.5
    band = int(env[_EKIND]) == 1
    zs, kenv, benv, mu, vs, fsat, fdep = 0.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0
    if not band:
        zs, kenv, benv, mu, vs = env[_EZS], env[_EKENV], env[_EBENV], env[_EMU], env[_EVS]
        fsat, fdep = env[_EFSAT], env[_EFDEP]
    path_mode = par[_PATHM] > 0.5
    path_window = max(1, path.shape[0] // 6)
    tau_v, tau_h, t_n, t_plan = par[_TAUV], par[_TAUH], par[_TN], par[_TPLAN]
    e_th, e_stop, t_sub, t_r, kappa = par[_ETH], par[_ESTOP], par[_TSUB], par[_TR], par[_KAPPA]
    t_stall, tau_adapt, rho, lag_sd = par[_STALL], par[_TADAPT], par[_RHO], par[_LAGSD]
    d_0, d_g, k_h, b_h, cc_gain = par[_D0], par[_DG], par[_KH], par[_BH], par[_CCG]
    osc_f, osc_x, w_h, weber, rem = par[_OSCF], par[_OSCX], par[_WH], par[_WEBER], par[_REM]
    s_sdn, s_ind, m_h, v_app, f_con = par[_SSDN], par[_SIND], par[_MH], par[_VAPP], par[_FCON]
    tau_lift, xover, ilim, k_loop = par[_TLIFT], par[_XOVER], par[_ILIM], par[_KLOOP]
    n_h = int(round(tau_h / dt))
    m_l = mdev + m_h
    n_lag = lag_draws.shape[0]
    z_osc_f = np.zeros((osc_sos.shape[0], 2))
    z_osc_e = np.zeros((osc_sos.shape[0], 2))

    # device states
    xl = x0.copy()
    vl = np.zeros(3)
    xf = x0.copy()
    vf = np.zeros(3)
    vle = np.zeros(3)
    vfe = np.zeros(3)
    # held values and sequence numbers (= send ticks)
    xh = np.empty(3)
    for i in range(3):
        xh[i] = _quant(x0[i], q)
    vh = np.zeros(3)
    e1h = np.zeros(3)
    e2h = np.zeros(3)
    ffh = np.zeros(3)
    gh = np.zeros(3)
    seq_l2r = -1
    seq_r2l = -1
    # energies (per channel)
    e1 = np.zeros(3)
    e2d = np.zeros(3)
    e2o = np.zeros(3)
    w1 = np.zeros(3)
    e3 = np.zeros(3)
    e4d = np.zeros(3)
    e4o = np.zeros(3)
    w2 = np.zeros(3)
    g = np.zeros(3)
    pend1 = np.zeros(3)
    pend2 = np.zeros(3)
    e1_sent = 0.0
    g_sent = 0.0
    # deadband state
    xtx = np.zeros(3)
    vtx = np.zeros(3)
    ftx = np.zeros(3)
    # delivery buckets: highest send tick processed at each tick
    slot_l2r = np.full(n + 1, -1, dtype=np.int64)
    slot_r2l = np.full(n + 1, -1, dtype=np.int64)
    # operator state
    belief = par[_BEL0]
    lag_obs = belief / rho if rho > 0.0 else 0.0
    i_lag = 0
    plan_clock = 0.0
    s = 0.0
    i_near = -1
    cx = 0.0
    cy = 0.0
    cz = 0.0
    sub_on = False
    sub_t0 = 0.0
    sub_dx = 0.0
    sub_dy = 0.0
    sub_dz = 0.0
    sub_cx0 = 0.0
    sub_cy0 = 0.0
    sub_cz0 = 0.0
    ex = 0.0
    ey = 0.0
    ez = 0.0
    wait_until = 0.0
    stall_time = 0.0
    stall_override = False
    gate_time = 0.0
    ff_on = False
    ms_e = 0.0
    ms_f = 0.0
    osc_ms_f = 0.0
    osc_ms_e = 0.0
    osc_time = 0.0
    cc = 1.0
    xeq = x0.copy()
    xint = x0.copy()
    z_int = x0[2]
    z_up = x0[2]
    z_pi = 0.0
    z_ref = x0[2]
    i_f = 0.0
    k_z = 0.0
    phase = 0
    t_contact = -1.0
    t_lift = 0.0
    # scratch
    fdes = np.zeros(3)
    fl = np.zeros(3)
    fh = np.zeros(3)
    ff = np.zeros(3)
    fc = np.zeros(3)
    fenv = np.zeros(3)
    ftot = np.zeros(3)
    xfm = np.zeros(3)
    xlm = np.zeros(3)

    n_used = n
    for k in range(n):
        t = k * dt
        row = log[k]
        row[C_T] = t
        # ================= leader =================
        j = slot_r2l[k]
        if j > seq_r2l:
            seq_r2l = j
            for i in range(3):
                ffh[i] = log[j, C_FF + i]
                gh[i] = log[j, C_G + i]
        if nwin > 0:
            jw = k - nwin
            for i in range(3):
                old = log[jw, C_XL + i] if jw >= 0 else x0[i]
                vle[i] = (_quant(xl[i], q) - _quant(old, q)) / (nwin * dt)
        else:
            for i in range(3):
                vle[i] = vl[i]
        for i in range(3):
            fdes[i] = -ffh[i]
        _sat(fdes, fmax)
        _observe(fdes, vle, per_axis, nch, dt, e1, e2d, e2o)
        for i in range(3):
            fl[i] = fdes[i]
        for c in range(nch):
            _pc(fl, vle, c, per_axis, gh[c], pc_on, veps, dt, dmax, e2o, w1, pend1)
        _sat(fl, fmax)

        # ---- operator: perception (delayed video and force; never the simulator's delay) ----
        d_f = delay_l2r[k]
        t_vis = delay_r2l[k] if visd else 0.0
        kv = k - int(round((t_vis + tau_v) / dt))
        if kv >= 0:
            pen_x = log[kv, C_XF]
            pen_y = log[kv, C_XF + 1]
            pen_z = log[kv, C_XF + 2]
            grey = log[kv, C_INT]
        else:
            pen_x = x0[0]
            pen_y = x0[1]
            pen_z = x0[2]
            grey = 0.0
        kh = k - n_h
        if path_mode:
            # a 3-D path: the seen error is the distance to the nearest point of the stretch of path the
            # operator is executing (the plan's index +- a window), the felt force its pull. A window that
            # followed the previous nearest point would stick where the path's points bunch at a via-point
            # (the path is tabulated uniformly in time and the hand rests there).
            i_plan = int(min(max(s, 0.0), 1.0) * (path.shape[0] - 1))
            _i, s_seen, ex, ey, ez = _nearest(path, pen_x, pen_y, pen_z, i_plan, path_window)
            e_perp = math.sqrt(ex * ex + ey * ey + ez * ez)
            f_hap = 0.0
            if kh >= 0:
                f_hap = math.sqrt(log[kh, C_FL] ** 2 + log[kh, C_FL + 1] ** 2 + log[kh, C_FL + 2] ** 2)
            f_hat = f_hap * (1.0 + weber * noise[0, k])
        else:
            i_near, s_seen, ex, ey, _ez = _nearest(path, pen_x, pen_y, 0.0, i_near, 40)
            e_perp = ex * _path_at(path, s_seen, 2) + ey * _path_at(
                path, s_seen, 3
            )  # signed along the normal
            f_hap = log[kh, C_FL + 2] if kh >= 0 else 0.0
            f_hat = w_h * f_hap * (1.0 + weber * noise[0, k]) + (1.0 - w_h) * fsat * grey * (
                1.0 + weber * noise[1, k]
            )
        ms_e += (e_perp * e_perp - ms_e) * dt
        e_seen = e_perp + rem * math.sqrt(ms_e) * noise[2, k]
        f_goal = _path_at(path, s, 6)
        e_f = f_goal - f_hat
        ms_f += (e_f * e_f - ms_f) * dt
        e_f += rem * math.sqrt(ms_f) * noise[3, k]
        # ---- operator: delay belief (lag between own motion onset and seen pen onset, incomplete) ----
        if k == 0:
            lag_obs = max(0.0, 0.5 * (d_f + t_vis) * (1.0 + lag_sd * lag_draws[i_lag % n_lag]))
            i_lag += 1
        belief += (rho * lag_obs - belief) * dt / tau_adapt
        # ---- operator: intermittent visual correction (move and wait) ----
        if sub_on:
            a = _minjerk((t - sub_t0) / t_sub)
            cx = sub_cx0 + a * sub_dx
            cy = sub_cy0 + a * sub_dy
            cz = sub_cz0 + a * sub_dz
            if t - sub_t0 >= t_sub:
                sub_on = False
                wait_until = t + t_r + kappa * (2.0 * belief + tau_v)
        elif phase < 2 and t >= wait_until and abs(e_seen) > e_th:
            gain = 1.0 / (1.0 + belief / d_g)
            if path_mode:
                # along the seen error vector (its length with the remnant)
                scale = 1.0 / e_perp if e_perp > 0.0 else 0.0
                nx, ny, nz = ex * scale, ey * scale, ez * scale
            else:
                nx = _path_at(path, s_seen, 2)
                ny = _path_at(path, s_seen, 3)
                nz = 0.0
            sub_on = True
            sub_t0 = t
            sub_cx0 = cx
            sub_cy0 = cy
            sub_cz0 = cz
            sub_dx = -gain * e_seen * nx
            sub_dy = -gain * e_seen * ny
            sub_dz = -gain * e_seen * nz
            lag_obs = max(0.0, 0.5 * (d_f + t_vis) * (1.0 + lag_sd * lag_draws[i_lag % n_lag]))
            i_lag += 1
        # ---- operator: pace, force loop, phases ----
        stalled = False
        done = False
        if phase == 0 and path_mode:
            # no contact to find: the path starts at the start position
            phase = 1
            t_contact = t
        if phase == 0:
            z_int -= v_app * dt
            if f_hat > f_con:
                phase = 1
                t_contact = t
                z_ref = z_int
        elif phase == 1:
            if abs(e_seen) >= e_stop and not stall_override:
                stall_time += dt
                if stall_time >= t_stall:
                    stall_override = True
                else:
                    stalled = True
            elif abs(e_seen) < e_stop:
                stall_time = 0.0
                stall_override = False
            if not stalled:
                clock_next = plan_clock + dt / (1.0 + belief / d_0)
                if path_mode:
                    # a via-point gate: the plan goes past it once the seen tip has reached it
                    gate = path[int(min(s, 1.0) * (path.shape[0] - 1)), 9]
                    s_next = _minjerk(clock_next / t_plan)
                    if gate <= 1.0 and s_next >= gate:
                        gx = pen_x - _path_at(path, gate, 0)
                        gy = pen_y - _path_at(path, gate, 1)
                        gz = pen_z - _path_at(path, gate, 7)
                        if gx * gx + gy * gy + gz * gz > e_stop * e_stop:
                            gate_time += dt
                            if gate_time < t_stall:
                                stalled = True
                                clock_next = plan_clock
                    elif gate_time > 0.0 and s_next < gate:
                        gate_time = 0.0
                if not stalled:
                    plan_clock = clock_next
            s = _minjerk(plan_clock / t_plan)
            if path_mode:
                z_int = _path_at(path, s, 8) + cz
            else:
                omega = xover / (tau_h + 2.0 * belief + t_n)
                k_z = omega / k_loop
                i_f = min(max(i_f + e_f * dt, -ilim), ilim)
                z_pi -= (k_z * e_f + k_z * omega / 4.0 * i_f) * dt
                z_int = z_ref + z_pi - f_goal / k_loop
            if plan_clock >= t_plan:
                s = 1.0
                phase = 2
                t_lift = t
        else:
            if not path_mode:
                z_int += (z_up - z_int) * dt / tau_lift
            if t - t_lift >= hold_end:
                done = True
        # ---- operator: co-contraction against perceived oscillation ----
        # 2-8 Hz band, then an rms over 0.25 s
        bp_f = _sos_step(osc_sos, z_osc_f, f_hat)
        bp_e = _sos_step(osc_sos, z_osc_e, e_perp)
        osc_ms_f += (bp_f * bp_f - osc_ms_f) * dt / 0.25
        osc_ms_e += (bp_e * bp_e - osc_ms_e) * dt / 0.25
        if (
            t_contact >= 0.0
            and t - t_contact > 0.5
            and (osc_ms_f > osc_f * osc_f or osc_ms_e > osc_x * osc_x)
        ):
            osc_time += dt
        else:
            osc_time = 0.0
        if osc_time >= 0.5:
            cc = min(cc_gain, cc + dt / 0.2 * (cc_gain - 1.0))
        else:
            cc = max(1.0, cc - dt / 2.0 * (cc_gain - 1.0))
        # ---- operator: arm (equilibrium point through t_n, execution noise, impedance) ----
        xint[0] = _path_at(path, s, 4) + cx
        xint[1] = _path_at(path, s, 5) + cy
        xint[2] = z_int
        if path_mode:
            # feed-forward against the environment force it expects, once it feels one where it expects it
            fex = _path_at(path, s, 10)
            fey = _path_at(path, s, 11)
            fez = _path_at(path, s, 12)
            if not ff_on and f_hat > f_con and math.sqrt(fex * fex + fey * fey + fez * fez) > f_con:
                ff_on = True
            if ff_on:
                xint[0] -= fex / k_loop
                xint[1] -= fey / k_loop
                xint[2] -= fez / k_loop
        for i in range(3):
            v_cmd = (xint[i] - xeq[i]) / t_n
            xeq_dot = v_cmd * (1.0 + s_sdn * noise[4 + i, k])
            xeq[i] += dt * xeq_dot
            x_target = xeq[i] + s_ind * noise[7 + i, k]
            fh[i] = cc * (k_h * (x_target - xl[i]) + b_h * (xeq_dot - vl[i])) + noise[10 + i, k]

        # log leader (state at the start of the tick)
        for i in range(3):
            row[C_XL + i] = xl[i]
            row[C_VL + i] = vl[i]
            row[C_VLE + i] = vle[i]
            row[C_FH + i] = fh[i]
            row[C_FLD + i] = fdes[i]
            row[C_FL + i] = fl[i]
            row[C_FFH + i] = ffh[i]
            row[C_E1 + i] = e1[i]
            row[C_E2D + i] = e2d[i]
            row[C_E2O + i] = e2o[i]
            row[C_W1 + i] = w1[i]
            row[C_GH + i] = gh[i]
            row[C_PEND1 + i] = pend1[i]
            row[C_XEQ + i] = xeq[i]
        row[C_HR2L] = seq_r2l * dt if seq_r2l >= 0 else -1.0
        row[C_S] = s
        row[C_SSEEN] = s_seen
        row[C_EPERP] = e_seen
        row[C_BELIEF] = belief
        row[C_CORR] = cx
        row[C_CORR + 1] = cy
        row[C_SUB] = 1.0 if sub_on else 0.0
        row[C_WAIT] = 1.0 if (not sub_on and t < wait_until) else 0.0
        row[C_STALL] = 1.0 if stalled else 0.0
        row[C_CC] = cc
        row[C_ZINT] = z_int
        row[C_KZ] = k_z
        row[C_PHASE] = phase
        row[C_FHAT] = f_hat

        # leader send (deadband on the measurement of this tick)
        for i in range(3):
            xlm[i] = _quant(xl[i], q)
        e1_sum = e1[0] + e1[1] + e1[2]
        send = k == 0
        if not send:
            send = db_pos and db_trigger(xlm, xtx, dbp, floors, xfl)
            send = db_trigger(vle, vtx, dbp, floors, vfl) or send
            send = send or (e1_sum - e1_sent > deth)
        if send:
            for i in range(3):
                xtx[i] = xlm[i]
                vtx[i] = vle[i]
            e1_sent = e1_sum
            a = arrival_l2r[k]
            if 0 <= a < n and k > slot_l2r[a]:
                slot_l2r[a] = k
        row[C_SL2R] = 1.0 if send else 0.0
        # leader dynamics
        for i in range(3):
            ftot[i] = fh[i] + fl[i]
        _integrate(xl, vl, ftot, m_l, bdev, fcoul, vcoul, h, nsub)

        # ================= follower =================
        j = slot_l2r[k]
        if j > seq_l2r:
            seq_l2r = j
            for i in range(3):
                xh[i] = _quant(log[j, C_XL + i], q)
                vh[i] = log[j, C_VLE + i]
                e1h[i] = log[j, C_E1 + i]
                e2h[i] = log[j, C_E2O + i]
        if nwin > 0:
            jw = k - nwin
            for i in range(3):
                old = log[jw, C_XF + i] if jw >= 0 else x0[i]
                vfe[i] = (_quant(xf[i], q) - _quant(old, q)) / (nwin * dt)
        else:
            for i in range(3):
                vfe[i] = vf[i]
        for i in range(3):
            xfm[i] = _quant(xf[i], q)
            ff[i] = kp * (xh[i] - xfm[i]) + kd * (vh[i] - vfe[i])
            fc[i] = ff[i]
        _observe(ff, vfe, per_axis, nch, dt, e3, e4d, e4o)
        for c in range(nch):
            _pc(fc, vfe, c, per_axis, e1h[c] + e3[c] - g[c], pc_on, veps, dt, dmax, e4o, w2, pend2)
            avail = max(0.0, e1h[c] + e3[c] - e4o[c] - g[c])
            if per_axis:
                hc = 0.5 * kp * (xh[c] - xfm[c]) ** 2
            else:
                hc = 0.5 * kp * ((xh[0] - xfm[0]) ** 2 + (xh[1] - xfm[1]) ** 2 + (xh[2] - xfm[2]) ** 2)
            if pcmode == 1:
                g_target = e3[c]
            else:
                g_target = max(e3[c], e2h[c] + gamma * hc)
            g[c] += min(max(g_target - g[c], 0.0), avail)
        # virtual environment: the rubber band, or the penalty plane with smoothed Coulomb friction
        fn = 0.0
        if band:
            for i in range(3):
                fenv[i] = 0.0
            band_update(env, env_state, xf, vf, dt, fenv)
        else:
            delta = zs - xf[2]
            if delta > 0.0:
                fn = max(0.0, kenv * delta - benv * vf[2])
            vt = math.sqrt(vf[0] * vf[0] + vf[1] * vf[1])
            fenv[2] = fn
            if vt > 0.0:
                ft = mu * fn * math.tanh(vt / vs) / vt
                fenv[0] = -ft * vf[0]
                fenv[1] = -ft * vf[1]
            else:
                fenv[0] = 0.0
                fenv[1] = 0.0
        for i in range(3):
            ftot[i] = fc[i] + fenv[i]
        # the motors render a virtual surface, so its force shares their limit; the band and the pillars
        # are physical and act beside the motors' limited command
        if band:
            ntot = math.sqrt(fc[0] ** 2 + fc[1] ** 2 + fc[2] ** 2)
        else:
            ntot = math.sqrt(ftot[0] ** 2 + ftot[1] ** 2 + ftot[2] ** 2)
        scale = fmax / ntot if ntot > fmax else 1.0
        for i in range(3):
            if band:
                ftot[i] = fc[i] * scale + fenv[i]
            else:
                ftot[i] *= scale
        # log follower
        for i in range(3):
            row[C_XF + i] = xf[i]
            row[C_VF + i] = vf[i]
            row[C_VFE + i] = vfe[i]
            row[C_FF + i] = ff[i]
            row[C_FC + i] = fc[i]
            row[C_FENV + i] = fenv[i]
            row[C_XLH + i] = xh[i]
            row[C_VLH + i] = vh[i]
            row[C_E3 + i] = e3[i]
            row[C_E4D + i] = e4d[i]
            row[C_E4O + i] = e4o[i]
            row[C_W2 + i] = w2[i]
            row[C_G + i] = g[i]
            row[C_E1H + i] = e1h[i]
            row[C_E2H + i] = e2h[i]
            row[C_PEND2 + i] = pend2[i]
        row[C_SAT] = scale
        row[C_FN] = fn
        row[C_INT] = min(fn / fsat, 1.0) if fn > fdep else 0.0
        row[C_ENVM] = env_state[MODE] if band else 0.0
        row[C_ENVT] = env_state[TENSION] if band else 0.0
        row[C_HL2R] = seq_l2r * dt if seq_l2r >= 0 else -1.0
        # follower send
        g_sum = g[0] + g[1] + g[2]
        send = k == 0
        if not send:
            send = db_trigger(ff, ftx, dbp, floors, ffl) or (g_sum - g_sent > deth)
        if send:
            for i in range(3):
                ftx[i] = ff[i]
            g_sent = g_sum
            a = arrival_r2l[k]
            if 0 <= a < n and k > slot_r2l[a]:
                slot_r2l[a] = k
        row[C_SR2L] = 1.0 if send else 0.0
        _integrate(xf, vf, ftot, mdev, bdev, fcoul, vcoul, h, nsub)
        if done:
            n_used = k + 1
            break
    return n_used
