"""The jitted 1 kHz teleoperation loop (the only numba module of :mod:`netlfd.teleop`).

All kernels live here because numba's on-disk cache does not notice edits to helpers in other modules.
The layout of the parameter vector (:data:`PARAMS`) and of the per-tick log (:data:`SIGNALS`) is defined
here for the same reason; :mod:`netlfd.teleop.session` fills the former and reads the latter.

Order within one tick ``k`` (Sec. 9 of the specification):

* leader: receive R2L -> ``F_l* = sat(-F_f_hat)`` -> observers ports 1/2 -> PC1 -> saturation -> operator
  (perception, planning, arm) -> leader dynamics -> deadband on ``(x_l, v_l)`` -> send L2R;
* follower: receive L2R -> PD ``F_f`` -> observers ports 3/4 -> PC2 -> TDPA-ER grant -> VE contact ->
  saturation -> follower dynamics -> deadband on ``F_f`` -> send R2L.

Signals logged at tick ``k`` are the states at the start of the tick and the forces computed during it.
A packet sent at tick ``k`` carries the values logged at row ``k``; receivers read them from the log.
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
    "z_s",
    "k_env",
    "b_env",
    "mu",
    "v_s",
    "f_sat",
    "f_deposit",
    "tau_v",
    "tau_h",
    "tau_p",
    "t_n",
    "m_h",
    "k_h",
    "b_h",
    "k_hz",
    "b_hz",
    "k_c0",
    "lam_c",
    "k_z0",
    "phi_m",
    "w_h",
    "sigma_sdn",
    "sigma_sin",
    "sigma_w",
    "sigma_0f",
    "sigma_0x",
    "t_nom",
    "e_0",
    "f_0",
    "v_app",
    "f_contact",
    "tau_lift",
    "b_ff",
    "visual_delay",  # 1: the VE video suffers the R2L delay, 0: local screen
    "hold_end",  # s after lift-off start at which the demonstration ends
    "db_position",  # 1: the L2R deadband also triggers on position (OR with velocity), 0: velocity only
)
P = {name: i for i, name in enumerate(PARAMS)}
N_PARAMS = len(PARAMS)
_DT, _NSUB, _KP, _KD, _FMAX, _MDEV, _BDEV, _FCOUL, _VCOUL, _QUANT, _VWIN = range(11)
_DBP, _FLOORS, _XFL, _VFL, _FFL, _DETH, _PCMODE, _GAMMA, _VEPS, _PERAXIS, _DMAX = range(11, 22)
_ZS, _KENV, _BENV, _MU, _VS, _FSAT, _FDEP = range(22, 29)
_TAUV, _TAUH, _TAUP, _TN, _MH, _KH, _BH, _KHZ, _BHZ, _KC0, _LAMC, _KZ0, _PHIM, _WH = range(29, 43)
_SSDN, _SSIN, _SW, _S0F, _S0X, _TNOM, _E0, _F0, _VAPP, _FCON, _TLIFT, _BFF, _VISD, _HOLD = range(43, 57)
_DBPOS = 57
assert N_PARAMS == 58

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
    ("sat_scale", 1, "1", "saturation factor applied to F_c + F_env at the follower"),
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
    ("progress", 1, "1", "operator's path progress s in [0, 1]"),
    ("z_int", 1, "m", "operator's intended stylus height"),
    ("x_eq", 3, "m", "operator's arm equilibrium point"),
    ("k_c", 1, "1/s", "visual correction gain after crossover regression"),
    ("k_z", 1, "m/(N s)", "force-regulation gain after crossover regression"),
    ("phase", 1, "1", "operator phase: 0 approach, 1 writing, 2 lift-off"),
    ("f_perceived", 1, "N", "operator's fused normal-force estimate"),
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
C_ZINT = OFFSET["z_int"]
C_XEQ = OFFSET["x_eq"]
C_KC = OFFSET["k_c"]
C_KZ = OFFSET["k_z"]
C_PHASE = OFFSET["phase"]
C_FHAT = OFFSET["f_perceived"]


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
def _path_at(path, s):
    n = path.shape[0]
    u = min(max(s, 0.0), 1.0) * (n - 1)
    i = int(u)
    if i >= n - 1:
        i = n - 2
    a = u - i
    return (
        path[i, 0] + a * (path[i + 1, 0] - path[i, 0]),
        path[i, 1] + a * (path[i + 1, 1] - path[i, 1]),
        path[i, 2] + a * (path[i + 1, 2] - path[i, 2]),
    )


@njit(cache=True)
def _integrate(x, v, f, mass, b, fc, vc, h, nsub):
    for _ in range(nsub):
        for i in range(3):
            a = (f[i] - b * v[i] - fc * math.tanh(v[i] / vc)) / mass
            v[i] += a * h
            x[i] += v[i] * h


# --- the loop -----------------------------------------------------------------------------------------------
@njit(cache=True)
def run_session(par, path, delay_l2r, delay_r2l, arrival_l2r, arrival_r2l, noise, x0, log):
    """Simulate up to ``log.shape[0]`` ticks; returns the number of ticks used.

    Parameters
    ----------
    par : (N_PARAMS,) float64
        Parameters, layout :data:`PARAMS`.
    path : (Np, 3) float64
        Reference letter table ``(x, y, F_ref)`` at uniform progress ``s``.
    delay_l2r, delay_r2l : (T,) float64
        Delay (s) of a packet sent at each tick.
    arrival_l2r, arrival_r2l : (T,) int64
        Processing tick of a packet sent at each tick, ``-1`` if it is lost.
    noise : (13, T) float64
        Operator noise (:data:`netlfd.teleop.operator.NOISE_COLUMNS`).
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
    zs, kenv, benv, mu, vs, fsat, fdep = (
        par[_ZS],
        par[_KENV],
        par[_BENV],
        par[_MU],
        par[_VS],
        par[_FSAT],
        par[_FDEP],
    )
    tau_v, tau_h, tau_p, t_n, m_h = par[_TAUV], par[_TAUH], par[_TAUP], par[_TN], par[_MH]
    k_h, b_h, k_hz, b_hz = par[_KH], par[_BH], par[_KHZ], par[_BHZ]
    k_c0, lam_c, k_z0, phi_m, w_h = par[_KC0], par[_LAMC], par[_KZ0], par[_PHIM], par[_WH]
    s_sdn, s_sin, s_w, s_0f, s_0x = par[_SSDN], par[_SSIN], par[_SW], par[_S0F], par[_S0X]
    t_nom, e_0, f_0, v_app, f_con = par[_TNOM], par[_E0], par[_F0], par[_VAPP], par[_FCON]
    tau_lift, b_ff, visd, hold_end = par[_TLIFT], par[_BFF], par[_VISD] > 0.5, par[_HOLD]
    db_pos = par[_DBPOS] > 0.5
    n_h = int(round(tau_h / dt))
    m_l = mdev + m_h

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
    s = 0.0
    cx = 0.0
    cy = 0.0
    xeq = x0.copy()
    z_int = x0[2]
    z_up = x0[2]
    phase = 0
    t_lift = 0.0
    # scratch
    fdes = np.zeros(3)
    fl = np.zeros(3)
    fh = np.zeros(3)
    xint = np.zeros(3)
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

        # ---- operator: perception ----
        d_f = delay_l2r[k]
        d_b = delay_r2l[k]
        t_vis = d_b if visd else 0.0
        kv = k - int(round((t_vis + tau_v) / dt))
        if kv >= 0:
            xpx = log[kv, C_XF]
            xpy = log[kv, C_XF + 1]
            ipen = log[kv, C_INT]
            svis = log[kv, C_S]
        else:
            xpx = x0[0]
            xpy = x0[1]
            ipen = 0.0
            svis = 0.0
        xpx += s_0x * noise[2, k]
        xpy += s_0x * noise[3, k]
        kh = k - n_h
        fhap = log[kh, C_FL + 2] if kh >= 0 else 0.0
        fhat = w_h * (fhap * (1.0 + s_w * noise[0, k]) + s_0f * noise[1, k]) + (1.0 - w_h) * fsat * ipen
        k_c = min(k_c0, phi_m / (tau_v + t_vis + tau_p))
        k_z = min(k_z0, phi_m / ((tau_h + d_f + d_b + 0.1) * k_hz))
        pvx, pvy, _fv = _path_at(path, svis)
        px, py, fd = _path_at(path, s)
        e_pos = math.sqrt((pvx - xpx) ** 2 + (pvy - xpy) ** 2)
        e_f = abs(fd - fhat)
        # ---- operator: planning ----
        done = False
        if phase == 0:
            z_int -= v_app * dt
            if fhat > f_con:
                phase = 1
                z_int -= b_ff * fd / k_hz
        elif phase == 1:
            s += dt / t_nom / (1.0 + (e_pos / e_0) ** 2 + (e_f / f_0) ** 2)
            z_int -= k_z * (fd - fhat) * dt
            if s >= 1.0:
                s = 1.0
                phase = 2
                t_lift = t
        else:
            z_int += (z_up - z_int) * dt / tau_lift
            if t - t_lift >= hold_end:
                done = True
        cx += dt * (k_c * (pvx - xpx) - lam_c * cx)
        cy += dt * (k_c * (pvy - xpy) - lam_c * cy)
        # ---- operator: arm ----
        xint[0] = px + cx
        xint[1] = py + cy
        xint[2] = z_int
        for i in range(3):
            xeq_dot = (xint[i] - xeq[i]) / t_n
            xeq[i] += dt * xeq_dot
            if i < 2:
                fh[i] = k_h * (xeq[i] - xl[i]) + b_h * (xeq_dot - vl[i])
            else:
                fh[i] = k_hz * (xeq[i] - xl[i]) - b_hz * vl[i]
            fh[i] = fh[i] * (1.0 + s_sdn * noise[4 + i, k]) + s_sin * noise[7 + i, k] + noise[10 + i, k]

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
        row[C_ZINT] = z_int
        row[C_KC] = k_c
        row[C_KZ] = k_z
        row[C_PHASE] = phase
        row[C_FHAT] = fhat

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
        # virtual environment (penalty plane + smoothed Coulomb friction)
        fn = 0.0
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
        ntot = math.sqrt(ftot[0] ** 2 + ftot[1] ** 2 + ftot[2] ** 2)
        scale = fmax / ntot if ntot > fmax else 1.0
        for i in range(3):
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
