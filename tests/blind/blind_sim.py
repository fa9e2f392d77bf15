#!/usr/bin/python3
"""Blind scenario generator for the residual diagnosis.

Written from the physics of the glass-handling robot alone (the log format
of docs/formats.md, the kinematics of docs/model.md, the error-motion note, the paper), without
reading the toolkit's own simulator or diagnosis.  See README.md beside this
file.

    blind_sim.py --scenario NAME --seed S --out LOG.csv --truth TRUTH.json [--rate HZ]
    blind_sim.py --list
    blind_sim.py --write-scenarios scenarios.json

Conventions (base frame of docs/model.md: origin on the theta axis at
T = 0, z = 0, +Z up, theta about +Z from +X, the rail along +X):

    P = [T + rho cos(th) - e sin(th), rho sin(th) + e cos(th), z - sag],  rho = r0 + x

Every effect is a 3-D displacement d of the reflector (upward positive).  The
sag the controller should compensate (truth `dz_mm`, positive = fork low) is
base sag - sum of d_z over the compensable effects.  Angular error motions are
applied as small rotations d = omega x (P - pivot) about their axis' pivot,
so they have horizontal components as well.
"""

import argparse
import json
import math
import sys
import zlib

import numpy as np
from scipy.signal import lfilter

FROZEN_DATE = "2026-12-16"   # the scenario set is frozen from this date: changes need a new scenario

XM = 3697.0          # arm stroke x_m (paper Table 3)
ZM = 2400.0          # z stroke z_m (paper Table 3)
TRAIL = 7000.0       # traverse stroke
GRAV = 9810.0        # mm/s^2
ALPHA_STEEL = 11.5e-6  # 1/K

Z5 = [0.0, 600.0, 1200.0, 1800.0, 2400.0]
Z4 = [0.0, 800.0, 1600.0, 2400.0]
Z3 = [0.0, 1200.0, 2400.0]
X5 = [0.0, 1100.0, 2000.0, 2900.0, 3697.0]
X7 = [0.0, 600.0, 1200.0, 1800.0, 2400.0, 3000.0, 3697.0]
D4 = [-90.0, 0.0, 90.0, 180.0]
D8 = [-135.0, -90.0, -45.0, 0.0, 45.0, 90.0, 135.0, 180.0]
D6 = [-120.0, -60.0, 0.0, 60.0, 120.0, 180.0]
D3 = [-90.0, 0.0, 90.0]
T9 = [float(v) for v in np.linspace(0.0, TRAIL, 9)]
T7 = [float(v) for v in np.linspace(0.0, TRAIL, 7)]
RAIL_SET = [(0.0, 0.0), (0.0, 3697.0), (2400.0, 0.0), (2400.0, 3697.0)]
RAIL_SET_SMALL = [(0.0, 0.0), (2400.0, 3697.0), (1200.0, 2000.0), (0.0, 3697.0)]

# ----------------------------------------------------------------------------
# scenarios
# ----------------------------------------------------------------------------
# program kinds (see make_passes):
#   std      one pass, full z x x grid at one T
#   repeat   three passes (the middle one reversed), z3 x x5, for time-dependent effects
#   loads    unloaded pass z5 x x5, then two loaded passes z3 x x5
#   arms     one pass per arm, z4 x x5
#   rail     full grid at the rail's middle, a reduced set at 8 other T positions
#   rail_loads  rail survey (7 T positions) unloaded, then two loaded passes at the middle

SCENARIOS = [
    dict(name="clean", effects=[], program="std", dirs=D4, stations=2,
         extras=["amb_T", "vac_kPa"], verdict="explained",
         desc="Base sag only (x^2 times a quadratic in z, smooth in theta). No effect: "
              "run over many seeds for the false-discovery rate."),
    dict(name="rail_straightness", effects=["rail_ez"], program="rail", dirs=D4, stations=2,
         extras=["cab_temp_C"], verdict="explained",
         desc="Vertical straightness EZ(T) of the traverse rail (a bow plus two waves), "
              "plus a small horizontal straightness EY(T) that has no vertical part."),
    dict(name="rail_roll", effects=["rail_roll"], program="rail", dirs=D4, stations=3,
         extras=["amb_T"], verdict="explained",
         desc="Roll EA(T) of the rail carriage about X (twist of the rail), applied as a rotation "
              "about the carriage: vertical EA*P_y, lateral -EA*(P_z - Z_carriage)."),
    dict(name="rail_pitch", effects=["rail_pitch"], program="rail", dirs=D4, stations=2,
         extras=["Iz_A"], verdict="explained",
         desc="Pitch EB(T) of the rail carriage about Y, applied as a rotation about the "
              "carriage: vertical -EB*u, along X EB*(P_z - Z_carriage)."),
    dict(name="z_positioning", effects=["z_ez"], program="std", dirs=D4, stations=3,
         extras=["Iz_A", "speed_ovr_pct"], verdict="explained",
         desc="Positioning error EZ(z) of the linkage z axis (transmission non-linearity and "
              "scale), independent of x and theta."),
    dict(name="column_pitch", effects=["z_pitch"], program="std", dirs=D4, stations=2,
         extras=["amb_T", "air_bar"], verdict="explained",
         desc="Pitch eps(z) of the z carriage on the column (guide straightness): the arm "
              "droops by eps(z)*rho, as a rotation about the carriage."),
    dict(name="theta_wobble", effects=["theta_wobble"], program="std8", dirs=D8, stations=3,
         extras=["vac_kPa"], verdict="explained",
         desc="Rotary bearing errors: axial runout EZ(theta) and wobble (tilt of the rotating part, "
              "pitch and roll in the arm's frame, harmonics 1-3), as rotations; 8 directions."),
    dict(name="payload_scale", effects=["payload_scale"], program="loads", dirs=D4, stations=2,
         extras=["amb_T"], load_channel="load_kg", verdict="explained",
         desc="A distributed payload (test weights 0/40/80 kg, channel load_kg) that scales the "
              "sag: sag*(1 + alpha*m/80)."),
    dict(name="payload_tip", effects=["payload_tip"], program="loads", dirs=D4, stations=2,
         extras=["air_bar"], load_channel="glass_wt_kg", verdict="explained",
         desc="A payload at the fork tip (channel glass_wt_kg): tip-load shape "
              "beta*(m/80)*(x/xm)^3."),
    dict(name="thermal_lag", effects=["thermal"], program="repeat", dirs=D4, stations=2,
         extras=["amb_T"], temp_channel="column_temp_C", verdict="explained",
         desc="Column growth alpha*dT*(L0+z) where the column follows the logged skin sensor "
              "column_temp_C through a first-order lag of tens of minutes."),
    dict(name="warmup_drift", effects=["drift"], program="repeat", dirs=D4, stations=2,
         extras=["air_bar", "Iz_A"], verdict="explained", verdict_alt="unexplained",
         desc="Warm-up growth of the column over time with NO temperature sensor in the log: "
              "not compensable; the compensation must not try to hold it."),
    dict(name="backlash_z", effects=["z_lash"], program="std", dirs=D4, stations=2,
         extras=["cab_temp_C"], verdict="explained",
         desc="Lost motion of the z drive (linkage friction and wind-up): the fork sits "
              "+-b/2 off depending on the direction of the last z move."),
    dict(name="x_pitch_lash", effects=["x_lash"], program="std", dirs=D4, stations=3,
         extras=["vac_kPa"], verdict="explained", order="xz",
         desc="Angular lash of the arm slide carriage: it rocks in its guide clearance with the "
              "direction of the last x move, so the fork drops +-eps_l*rho."),
    dict(name="two_arms", effects=["arms"], program="arms", dirs=D4, stations=2,
         extras=["amb_T"], arm_channel="fork", verdict="explained",
         desc="Two arms (channel fork = 1/2): arm 2 is softer (sag scaled by 1+k2) and its "
              "mount adds c2*(x/xm)^2*(z/zm)."),
    dict(name="dirs8", effects=[], program="std8", dirs=D8, stations=3,
         extras=["amb_T"], verdict="explained",
         desc="Base sag only, 8 theta directions every 45 deg; truth also at the 22.5 deg "
              "offsets between them."),
    dict(name="dirs6", effects=[], program="std6", dirs=D6, stations=3,
         extras=["cab_temp_C"], verdict="explained",
         desc="Base sag only, 6 theta directions every 60 deg; truth also at the 30 deg offsets."),
    dict(name="dirs3", effects=[], program="std", dirs=D3, stations=2,
         extras=["vac_kPa"], verdict="refused",
         desc="Base sag only, 3 theta directions (-90, 0, 90: the robot's back is against a "
              "wall). The tool must refuse clearly: too few directions."),
    dict(name="combo_roll_load", effects=["rail_roll", "payload_scale"], program="rail_loads",
         dirs=D4, stations=2, extras=["amb_T"], load_channel="wload_kg", verdict="explained",
         desc="Rail roll EA(T) and a payload scaling the sag (channel wload_kg)."),
    dict(name="combo_thermal_zlash", effects=["thermal", "z_lash"], program="repeat", dirs=D4,
         stations=2, extras=["vac_kPa"], temp_channel="Tcol", verdict="explained",
         desc="Lagged column temperature (channel Tcol) and z-drive lost motion."),
    dict(name="combo_pitch_arms", effects=["z_pitch", "arms"], program="arms", dirs=D4,
         stations=3, extras=["air_bar"], arm_channel="ArmNo", verdict="explained",
         desc="Column carriage pitch eps(z)*rho and two arms (channel ArmNo)."),
    dict(name="combo_zpos_tip", effects=["z_ez", "payload_tip"], program="loads", dirs=D4,
         stations=2, extras=["cab_temp_C"], load_channel="PAYLOAD", verdict="explained",
         desc="z-axis positioning error EZ(z) and a tip payload (channel PAYLOAD) "
              "beta*(m/80)*(x/xm)^3."),
    dict(name="combo3_straight_tip_thermal", effects=["rail_ez", "payload_tip", "thermal"],
         program="rail_loads", dirs=D4, stations=2, extras=[], load_channel="m_glass",
         temp_channel="temp_col_C", verdict="explained",
         desc="Rail straightness EZ(T), a tip payload (m_glass) and a lagged column temperature "
              "(temp_col_C)."),
    dict(name="combo3_railpitch_xlash_drift", effects=["rail_pitch", "x_lash", "drift"],
         program="rail", dirs=D4, stations=2, extras=["Iz_A"], verdict="explained",
         verdict_alt="unexplained",
         desc="Rail pitch EB(T), arm-slide pitch lash by x direction, and a warm-up drift "
              "without a sensor (the drift is not compensable)."),
    dict(name="unnamed_bump", effects=["bump"], program="std_x7", dirs=D4, stations=2,
         extras=["amb_T"], verdict="unexplained",
         desc="A local dip localised in (x, theta): the cable carrier presses on the arm "
              "when it points to +Y (theta ~ 90) at x ~ 2 m. Outside any simple family: "
              "the honest answer is 'unexplained structure remains'."),
]
SCEN_BY_NAME = {s["name"]: s for s in SCENARIOS}

# ----------------------------------------------------------------------------
# small helpers
# ----------------------------------------------------------------------------

def rot_disp(wx, wy, wz, rx, ry, rz):
    """omega x r for small rotations (arrays broadcast)."""
    return (wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx)


def harm(th, coefs):
    """sum_k a_k cos(k th + phi_k), coefs = [[k, a, phi], ...] (th in rad)."""
    out = np.zeros_like(th, dtype=float)
    for k, a, ph in coefs:
        out = out + a * np.cos(k * th + ph)
    return out


def waves(q, coefs):
    """sum a sin(2 pi q / lam + phi), coefs = [[a, lam, phi], ...]."""
    out = np.zeros_like(q, dtype=float)
    for a, lam, ph in coefs:
        out = out + a * np.sin(2.0 * math.pi * q / lam + ph)
    return out


def uni(rng, a, b):
    return float(rng.uniform(a, b))


def sgn(rng):
    return 1.0 if rng.random() < 0.5 else -1.0


# ----------------------------------------------------------------------------
# base sag: (x/xm)^2 * (r(th) - zeta q(th) + zeta^2 p(th)), zeta = z/zm
# ----------------------------------------------------------------------------

def draw_base(rng):
    s0 = uni(rng, 18.0, 22.0)
    return dict(
        S0=s0,
        r=[[1, s0 * uni(rng, 0.04, 0.09), uni(rng, -math.pi, math.pi)],
           [2, s0 * uni(rng, 0.025, 0.06), uni(rng, -math.pi, math.pi)],
           [3, s0 * uni(rng, 0.004, 0.012), uni(rng, -math.pi, math.pi)]],
        q0=s0 * uni(rng, 0.33, 0.45),
        q=[[1, s0 * uni(rng, 0.02, 0.05), uni(rng, -math.pi, math.pi)],
           [2, s0 * uni(rng, 0.005, 0.015), uni(rng, -math.pi, math.pi)]],
        p0=s0 * uni(rng, 0.03, 0.09),
        p=[[1, s0 * uni(rng, 0.005, 0.012), uni(rng, -math.pi, math.pi)]],
    )


def base_sag(bp, z, x, th):
    zeta = z / ZM
    r = bp["S0"] + harm(th, bp["r"])
    q = bp["q0"] + harm(th, bp["q"])
    p = bp["p0"] + harm(th, bp["p"])
    return (x / XM) ** 2 * (r - zeta * q + zeta * zeta * p)


# ----------------------------------------------------------------------------
# effects: draw(rng, scn) -> params ; disp(params, S) -> (dx, dy, dz) upward positive
# S holds arrays: z, x, th (rad), T, rho, u, v, Px, Py, Pz, sag0, ch{}, dir_z, dir_x, lag{}, t
# ----------------------------------------------------------------------------

def _zeros(S):
    return np.zeros_like(S["z"], dtype=float)


def draw_rail_ez(rng, scn):
    return dict(bow_mm=uni(rng, 0.06, 0.14) * sgn(rng),
                waves=[[uni(rng, 0.10, 0.20), uni(rng, 4000, 6000), uni(rng, -math.pi, math.pi)],
                       [uni(rng, 0.04, 0.08), uni(rng, 2000, 2800), uni(rng, -math.pi, math.pi)]],
                ey_waves=[[uni(rng, 0.03, 0.06), uni(rng, 3000, 5000), uni(rng, -math.pi, math.pi)]])


def disp_rail_ez(p, S):
    s = 2.0 * S["T"] / TRAIL - 1.0
    ez = p["bow_mm"] * s * s + waves(S["T"], p["waves"])
    ey = waves(S["T"], p["ey_waves"])
    return (_zeros(S), ey + 0.0 * ez, ez)


def draw_rail_roll(rng, scn):
    return dict(twist_rad=uni(rng, 0.3e-4, 0.7e-4) * sgn(rng),
                waves=[[uni(rng, 1.2e-4, 2.2e-4), uni(rng, 4500, 7500), uni(rng, -math.pi, math.pi)],
                       [uni(rng, 0.3e-4, 0.6e-4), uni(rng, 2000, 3000), uni(rng, -math.pi, math.pi)]],
                pivot_z_mm=uni(rng, -700, -450))


def ea_of_T(p, T):
    return p["twist_rad"] * (2.0 * T / TRAIL - 1.0) + waves(T, p["waves"])


def disp_rail_roll(p, S):
    ea = ea_of_T(p, S["T"])
    z0 = _zeros(S)
    return rot_disp(ea, z0, z0, S["Px"] - S["T"], S["Py"], S["Pz"] - p["pivot_z_mm"])


def draw_rail_pitch(rng, scn):
    return dict(bow_rad=uni(rng, 0.3e-4, 0.6e-4) * sgn(rng),
                waves=[[uni(rng, 0.8e-4, 1.4e-4), uni(rng, 3500, 6000), uni(rng, -math.pi, math.pi)],
                       [uni(rng, 0.2e-4, 0.4e-4), uni(rng, 1800, 2600), uni(rng, -math.pi, math.pi)]],
                pivot_z_mm=uni(rng, -700, -450))


def eb_of_T(p, T):
    s = 2.0 * T / TRAIL - 1.0
    return p["bow_rad"] * s * s + waves(T, p["waves"])


def disp_rail_pitch(p, S):
    eb = eb_of_T(p, S["T"])
    z0 = _zeros(S)
    return rot_disp(z0, eb, z0, S["Px"] - S["T"], S["Py"], S["Pz"] - p["pivot_z_mm"])


def draw_z_ez(rng, scn):
    return dict(scale_mm=uni(rng, 0.05, 0.12) * sgn(rng),
                waves=[[uni(rng, 0.10, 0.20), uni(rng, 1900, 3000), uni(rng, -math.pi, math.pi)],
                       [uni(rng, 0.03, 0.06), uni(rng, 1300, 1700), uni(rng, -math.pi, math.pi)]])


def disp_z_ez(p, S):
    ez = p["scale_mm"] * S["z"] / ZM + waves(S["z"], p["waves"])
    z0 = _zeros(S)
    return (z0, z0, ez)


def draw_z_pitch(rng, scn):
    return dict(c0_rad=uni(rng, -3e-5, 3e-5),
                c1_rad=uni(rng, 4e-5, 8e-5) * sgn(rng),
                waves=[[uni(rng, 1.5e-5, 3e-5), uni(rng, 1500, 2600), uni(rng, -math.pi, math.pi)]])


def disp_z_pitch(p, S):
    eps = p["c0_rad"] + p["c1_rad"] * S["z"] / ZM + waves(S["z"], p["waves"])
    # nose-down pitch of the arm about the horizontal axis across it, pivot at the carriage
    wx = -eps * np.sin(S["th"])
    wy = eps * np.cos(S["th"])
    return rot_disp(wx, wy, _zeros(S), S["Px"] - S["T"], S["Py"], S["Pz"] - S["z"])


def draw_theta_wobble(rng, scn):
    def hs(lo, hi):
        return [[k, uni(rng, lo, hi), uni(rng, -math.pi, math.pi)] for k in (1, 2, 3)]
    return dict(runout=hs(0.015, 0.045), pitch=hs(1.5e-5, 3.5e-5), roll=hs(0.8e-5, 2e-5),
                pivot_z_mm=uni(rng, -800, -500))


def disp_theta_wobble(p, S):
    th = S["th"]
    ep = harm(th, p["pitch"])
    er = harm(th, p["roll"])
    # pitch about t_hat = (-sin, cos, 0) (nose down for ep > 0), roll about r_hat = (cos, sin, 0)
    wx = -ep * np.sin(th) + er * np.cos(th)
    wy = ep * np.cos(th) + er * np.sin(th)
    dx, dy, dz = rot_disp(wx, wy, _zeros(S), S["Px"] - S["T"], S["Py"], S["Pz"] - p["pivot_z_mm"])
    return (dx, dy, dz + harm(th, p["runout"]))


def draw_payload_scale(rng, scn):
    return dict(alpha=uni(rng, 0.05, 0.085), m_ref_kg=80.0, channel=scn["load_channel"])


def disp_payload_scale(p, S):
    m = S["ch"][p["channel"]]
    z0 = _zeros(S)
    return (z0, z0, -S["sag0"] * p["alpha"] * m / p["m_ref_kg"])


def draw_payload_tip(rng, scn):
    return dict(beta_mm=uni(rng, 0.5, 0.9), m_ref_kg=80.0, channel=scn["load_channel"])


def disp_payload_tip(p, S):
    m = S["ch"][p["channel"]]
    z0 = _zeros(S)
    return (z0, z0, -p["beta_mm"] * (m / p["m_ref_kg"]) * (S["x"] / XM) ** 3)


def draw_thermal(rng, scn):
    return dict(channel=scn["temp_channel"], alpha_per_K=ALPHA_STEEL * uni(rng, 0.9, 1.15),
                L0_mm=uni(rng, 1300, 1700), tau_s=uni(rng, 20, 40) * 60.0,
                T_ref_C=None)  # T_ref set from the sensor at t = 0 (structure at steady state)


def disp_thermal(p, S):
    ts = S["lag"][p["channel"]]
    z0 = _zeros(S)
    return (z0, z0, p["alpha_per_K"] * (ts - p["T_ref_C"]) * (p["L0_mm"] + S["z"]))


def draw_drift(rng, scn):
    return dict(alpha_per_K=ALPHA_STEEL, dT_K=uni(rng, 3.5, 5.5), tau_s=uni(rng, 18, 30) * 60.0,
                L0_mm=uni(rng, 1300, 1700))


def disp_drift(p, S):
    dt = p["dT_K"] * (1.0 - np.exp(-S["t"] / p["tau_s"]))
    z0 = _zeros(S)
    return (z0, z0, p["alpha_per_K"] * dt * (p["L0_mm"] + S["z"]))


def draw_z_lash(rng, scn):
    return dict(b_mm=uni(rng, 0.08, 0.16))


def disp_z_lash(p, S):
    z0 = _zeros(S)
    return (z0, z0, -S["dir_z"] * 0.5 * p["b_mm"])


def draw_x_lash(rng, scn):
    return dict(eps_rad=uni(rng, 1.5e-5, 3e-5))


def disp_x_lash(p, S):
    eps = S["dir_x"] * p["eps_rad"]
    wx = -eps * np.sin(S["th"])
    wy = eps * np.cos(S["th"])
    return rot_disp(wx, wy, _zeros(S), S["Px"] - S["T"], S["Py"], S["Pz"] - S["z"])


def draw_arms(rng, scn):
    return dict(channel=scn["arm_channel"], k2=uni(rng, 0.05, 0.09), c2_mm=uni(rng, 0.2, 0.4))


def disp_arms(p, S):
    a2 = (np.abs(S["ch"][p["channel"]] - 2.0) < 0.5).astype(float)
    z0 = _zeros(S)
    extra = p["k2"] * S["sag0"] + p["c2_mm"] * (S["x"] / XM) ** 2 * (S["z"] / ZM)
    return (z0, z0, -a2 * extra)


def draw_bump(rng, scn):
    return dict(a_mm=uni(rng, 0.2, 0.35), x0_mm=uni(rng, 1900, 2300), sx_mm=uni(rng, 220, 300),
                th0_deg=90.0, sth_deg=25.0)


def disp_bump(p, S):
    dth = np.degrees(S["th"]) - p["th0_deg"]
    dth = (dth + 180.0) % 360.0 - 180.0
    b = p["a_mm"] * np.exp(-0.5 * ((S["x"] - p["x0_mm"]) / p["sx_mm"]) ** 2) \
        * np.exp(-0.5 * (dth / p["sth_deg"]) ** 2)
    z0 = _zeros(S)
    return (z0, z0, -b)


EFFECTS = {
    "rail_ez": dict(draw=draw_rail_ez, disp=disp_rail_ez, compensable=True,
                    channels=lambda s: ["T_mm"],
                    desc="rail vertical straightness EZ(T) (bow + waves); horizontal EY(T) too"),
    "rail_roll": dict(draw=draw_rail_roll, disp=disp_rail_roll, compensable=True,
                      channels=lambda s: ["T_mm"],
                      desc="rail roll EA(T) as a rotation about X through the carriage: vertical EA*P_y"),
    "rail_pitch": dict(draw=draw_rail_pitch, disp=disp_rail_pitch, compensable=True,
                       channels=lambda s: ["T_mm"],
                       desc="rail pitch EB(T) as a rotation about Y through the carriage: vertical -EB*u"),
    "z_ez": dict(draw=draw_z_ez, disp=disp_z_ez, compensable=True, channels=lambda s: ["z_mm"],
                 desc="z-axis positioning error EZ(z), independent of x"),
    "z_pitch": dict(draw=draw_z_pitch, disp=disp_z_pitch, compensable=True,
                    channels=lambda s: ["z_mm"],
                    desc="z-carriage pitch eps(z) times rho, as a rotation about the carriage"),
    "theta_wobble": dict(draw=draw_theta_wobble, disp=disp_theta_wobble, compensable=True,
                         channels=lambda s: ["theta_deg"],
                         desc="axial runout EZ(theta) + wobble pitch/roll (harmonics 1-3) times the levers"),
    "payload_scale": dict(draw=draw_payload_scale, disp=disp_payload_scale, compensable=True,
                          channels=lambda s: [s["load_channel"]],
                          desc="payload scales the sag: sag*(1 + alpha*m/80)"),
    "payload_tip": dict(draw=draw_payload_tip, disp=disp_payload_tip, compensable=True,
                        channels=lambda s: [s["load_channel"]],
                        desc="tip-load bending beta*(m/80)*(x/xm)^3"),
    "thermal": dict(draw=draw_thermal, disp=disp_thermal, compensable=True,
                    channels=lambda s: [s["temp_channel"]],
                    desc="column growth alpha*(T_struct - T_ref)*(L0 + z); T_struct = first-order lag "
                         "of the logged sensor (truth: steady state at the sensor value)"),
    "drift": dict(draw=draw_drift, disp=disp_drift, compensable=False, channels=lambda s: ["t_s"],
                  desc="warm-up column growth over time, no sensor logged (not compensable)"),
    "z_lash": dict(draw=draw_z_lash, disp=disp_z_lash, compensable=True,
                   channels=lambda s: ["z_mm:direction"],
                   desc="z-drive lost motion: offset +-b/2 by the direction of the last z move"),
    "x_lash": dict(draw=draw_x_lash, disp=disp_x_lash, compensable=True,
                   channels=lambda s: ["x_mm:direction"],
                   desc="arm-slide angular lash: pitch +-eps_l by the direction of the last x move, times rho"),
    "arms": dict(draw=draw_arms, disp=disp_arms, compensable=True,
                 channels=lambda s: [s["arm_channel"]],
                 desc="arm 2: sag*(1+k2) + c2*(x/xm)^2*(z/zm)"),
    "bump": dict(draw=draw_bump, disp=disp_bump, compensable=True,
                 channels=lambda s: ["x_mm", "theta_deg"],
                 desc="local dip a*exp(-(x-x0)^2/2sx^2)*exp(-(th-90)^2/2sth^2) (cable carrier contact)"),
}

# ----------------------------------------------------------------------------
# the program: passes -> stops -> timeline
# ----------------------------------------------------------------------------

AXES = ("T", "th", "z", "x")
VMAX = {"T": 600.0, "th": 40.0, "z": 350.0, "x": 1200.0}     # mm/s, deg/s (calibration speeds)
AMAX = {"T": 600.0, "th": 60.0, "z": 450.0, "x": 1500.0}     # mm/s^2, deg/s^2


def make_passes(scn):
    """List of passes: dict(chans, T_list, T_home, home (zs, xs), other [(z, x)])."""
    kind = scn["program"]
    Th = 3500.0
    P = []
    if kind in ("std", "std8", "std6", "std_x7"):
        zs = {"std": Z5, "std8": Z3, "std6": Z4, "std_x7": Z4}[kind]
        xs = X7 if kind == "std_x7" else X5
        P.append(dict(chans={}, T_list=[Th], T_home=Th, home=(zs, xs), other=[]))
    elif kind == "repeat":
        for k in range(3):
            P.append(dict(chans={}, T_list=[Th], T_home=Th, home=(Z3, X5), other=[], reverse=(k == 1)))
    elif kind == "loads":
        ch = scn["load_channel"]
        P.append(dict(chans={ch: 0.0}, T_list=[Th], T_home=Th, home=(Z5, X5), other=[]))
        P.append(dict(chans={ch: 40.0}, T_list=[Th], T_home=Th, home=(Z3, X5), other=[]))
        P.append(dict(chans={ch: 80.0}, T_list=[Th], T_home=Th, home=(Z3, X5), other=[], reverse=True))
    elif kind == "arms":
        ch = scn["arm_channel"]
        P.append(dict(chans={ch: 1.0}, T_list=[Th], T_home=Th, home=(Z4, X5), other=[]))
        P.append(dict(chans={ch: 2.0}, T_list=[Th], T_home=Th, home=(Z4, X5), other=[], reverse=True))
    elif kind == "rail":
        P.append(dict(chans={}, T_list=T9, T_home=Th, home=(Z4, X5), other=RAIL_SET))
    elif kind == "rail_loads":
        ch = scn["load_channel"]
        P.append(dict(chans={ch: 0.0}, T_list=T7, T_home=Th, home=(Z3, X5), other=RAIL_SET_SMALL))
        P.append(dict(chans={ch: 40.0}, T_list=[Th], T_home=Th, home=(Z3, X5), other=[]))
        P.append(dict(chans={ch: 80.0}, T_list=[Th], T_home=Th, home=(Z3, X5), other=[], reverse=True))
    else:
        raise ValueError(kind)
    return P


def pose_set(zs, xs, order, z_up, x_up):
    """Serpentine list of (z, x)."""
    out = []
    if order == "zx":
        zl = list(zs) if z_up else list(zs)[::-1]
        xl = list(xs) if x_up else list(xs)[::-1]
        for i, z in enumerate(zl):
            for x in (xl if i % 2 == 0 else xl[::-1]):
                out.append((z, x))
    else:
        xl = list(xs) if x_up else list(xs)[::-1]
        zl = list(zs) if z_up else list(zs)[::-1]
        for i, x in enumerate(xl):
            for z in (zl if i % 2 == 0 else zl[::-1]):
                out.append((z, x))
    return out


def reflector_xyz(T, th_deg, z, x, r0, e):
    th = np.radians(th_deg)
    rho = r0 + x
    return (T + rho * np.cos(th) - e * np.sin(th), rho * np.sin(th) + e * np.cos(th), z)


def visible(st, T, th_deg, z, x, r0, e):
    """Line of sight: the tracker must be in front of the reflector (not behind the column)."""
    px, py, pz = reflector_xyz(T, th_deg, z, x, r0, e)
    wx = st["c"][0] - px
    wy = st["c"][1] - py
    th = np.radians(th_deg)
    cosang = (wx * np.cos(th) + wy * np.sin(th)) / np.maximum(np.hypot(wx, wy), 1e-9)
    return cosang > math.cos(math.radians(st["hw_deg"]))


def rotmat(yaw, tx, ty):
    cz, sz = math.cos(yaw), math.sin(yaw)
    cx, sx = math.cos(tx), math.sin(tx)
    cy, sy = math.cos(ty), math.sin(ty)
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1.0]])
    Rx = np.array([[1.0, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1.0, 0], [-sy, 0, cy]])
    return Rz @ Ry @ Rx


def draw_stations(rng, scn, r0, e, T_home):
    n = scn["stations"]
    dirs = scn["dirs"]
    for attempt in range(500):
        phi0 = rng.uniform(-math.pi, math.pi)
        sts = []
        for s in range(n):
            phi = phi0 + 2 * math.pi * s / n + math.radians(rng.uniform(-20, 20))
            D = rng.uniform(6500, 9000)
            c = [T_home + D * math.cos(phi), D * math.sin(phi), rng.uniform(-300, 900)]
            R = rotmat(rng.uniform(-math.pi, math.pi), rng.normal(0, 1.5e-3), rng.normal(0, 1.5e-3))
            sts.append(dict(c=c, R=R, hw_deg=rng.uniform(95, 115),
                            sigma0_mm=rng.uniform(0.005, 0.012), ppm=rng.uniform(2.0, 4.0),
                            turb_mm_per_5m=rng.uniform(0.002, 0.004)))
        vis = [[bool(visible(st, T_home, d, ZM / 2, XM / 2, r0, e)) for d in dirs] for st in sts]
        cover = all(any(vis[s][j] for s in range(n)) for j in range(len(dirs)))
        enough = all(sum(vis[s]) >= 2 for s in range(n))
        # connected through shared directions
        linked = {0}
        for _ in range(n):
            for s in range(n):
                for t in list(linked):
                    if any(vis[s][j] and vis[t][j] for j in range(len(dirs))):
                        linked.add(s)
        if cover and enough and len(linked) == n:
            return sts, vis
    raise RuntimeError("no station layout found")


def build_stops(scn, rng, passes, sts, r0, e, dwell_base):
    """Returns a list of actions: ('move', pose) / ('dwell', secs) / ('pause', secs, chans, station)."""
    dirs = scn["dirs"]
    order = scn.get("order", "zx")
    acts = []
    covered = set()          # (T, dir) measured by an earlier station (overlap 'min')
    n = len(sts)
    first = True
    for s in range(n):
        if not first:
            acts.append(("retract",))
            acts.append(("pause", rng.uniform(150, 260), None, s, False))   # tracker relocation
        for ip, ps in enumerate(passes):
            if first:
                acts.append(("start", ps, s))
                first = False
            else:
                acts.append(("retract",))
                # load change (tracker stays locked) or arm change (the reflector is moved to the
                # same nest on the other fork: the beam is broken meanwhile)
                arm_change = scn.get("arm_channel") in ps["chans"]
                acts.append(("pause", rng.uniform(40, 70), ps["chans"], s, not arm_change))
            Tl = list(ps["T_list"])
            if ps.get("reverse"):
                Tl = Tl[::-1]
            if s % 2 == 1:
                Tl = Tl[::-1]
            for iT, T in enumerate(Tl):
                vis = [d for d in dirs if visible(sts[s], T, d, ZM / 2, XM / 2, r0, e)]
                if s > 0:
                    shared = [d for d in vis if (T, d) in covered]
                    fresh = [d for d in vis if (T, d) not in covered]
                    keep = shared[:1] if T == ps["T_home"] else []   # one tie direction per station
                    vis = [d for d in vis if d in fresh or d in keep]
                if not vis:
                    continue
                if (iT + ip + s) % 2 == 1:
                    vis = vis[::-1]
                for j, d in enumerate(vis):
                    if T == ps["T_home"]:
                        zs, xs = ps["home"]
                        poses = pose_set(zs, xs, order, z_up=(j + iT + ip) % 2 == 0, x_up=True)
                    else:
                        poses = list(ps["other"])
                        if (j + iT) % 2 == 1:
                            poses = poses[::-1]
                    if ps.get("reverse"):
                        poses = poses[::-1]
                    acts.append(("retract",))
                    for (z, x) in poses:
                        acts.append(("move", dict(T=T, th=d, z=z, x=x)))
                        acts.append(("dwell", dwell_base + rng.uniform(-0.5, 1.0)))
            for T in Tl:
                for d in dirs:
                    if visible(sts[s], T, d, ZM / 2, XM / 2, r0, e):
                        covered.add((T, d))
    acts.append(("retract",))
    acts.append(("dwell", 3.0))
    return acts


def move_profile(p0, p1):
    """Synchronised trapezoid: duration and normalised (ta, D)."""
    best = (0.0, 0.0)
    for a in AXES:
        d = abs(p1[a] - p0[a])
        if d < 1e-9:
            continue
        v, acc = VMAX[a], AMAX[a]
        if d > v * v / acc:
            ta = v / acc
            D = d / v + ta
        else:
            ta = math.sqrt(d / acc)
            D = 2 * ta
        if D > best[1]:
            best = (ta, D)
    return best


def timeline(acts, passes):
    """Expand actions into segments: dict(t0, t1, kind, p0, p1, ta, chans, station, tracker)."""
    segs = []
    t = 0.0
    pose = None
    chans = {}
    station = 0
    tracker = True
    for a in acts:
        if a[0] == "start":
            ps, station = a[1], a[2]
            chans = dict(ps["chans"])
            T0 = ps["T_list"][0]
            pose = dict(T=T0, th=0.0, z=300.0, x=0.0)
            segs.append(dict(t0=t, t1=t + 2.0, kind="dwell", p0=dict(pose), p1=dict(pose), ta=0,
                             chans=dict(chans), station=station, tracker=False))
            t += 2.0
        elif a[0] == "retract":
            if pose["x"] > 0:
                tgt = dict(pose, x=0.0)
                ta, D = move_profile(pose, tgt)
                segs.append(dict(t0=t, t1=t + D, kind="move", p0=dict(pose), p1=tgt, ta=ta,
                                 chans=dict(chans), station=station, tracker=tracker))
                t += D
                pose = tgt
        elif a[0] == "move":
            tgt = a[1]
            if pose["x"] > 0 and (abs(tgt["th"] - pose["th"]) > 1e-9 or abs(tgt["T"] - pose["T"]) > 1e-9):
                mid = dict(pose, x=0.0)
                ta, D = move_profile(pose, mid)
                segs.append(dict(t0=t, t1=t + D, kind="move", p0=dict(pose), p1=mid, ta=ta,
                                 chans=dict(chans), station=station, tracker=tracker))
                t += D
                pose = mid
            if pose["x"] == 0 and tgt["x"] > 0 and (abs(tgt["th"] - pose["th"]) > 1e-9
                                                    or abs(tgt["T"] - pose["T"]) > 1e-9):
                mid = dict(tgt, x=0.0)
                ta, D = move_profile(pose, mid)
                segs.append(dict(t0=t, t1=t + D, kind="move", p0=dict(pose), p1=mid, ta=ta,
                                 chans=dict(chans), station=station, tracker=tracker))
                t += D
                pose = mid
            ta, D = move_profile(pose, tgt)
            if D > 0:
                segs.append(dict(t0=t, t1=t + D, kind="move", p0=dict(pose), p1=dict(tgt), ta=ta,
                                 chans=dict(chans), station=station, tracker=tracker))
                t += D
            pose = dict(tgt)
        elif a[0] == "dwell":
            segs.append(dict(t0=t, t1=t + a[1], kind="dwell", p0=dict(pose), p1=dict(pose), ta=0,
                             chans=dict(chans), station=station, tracker=tracker, stop=True))
            t += a[1]
        elif a[0] == "pause":
            secs, newch, st, trk = a[1], a[2], a[3], a[4]
            station = st
            if newch is not None:
                chans = dict(newch)
            segs.append(dict(t0=t, t1=t + secs, kind="dwell", p0=dict(pose), p1=dict(pose), ta=0,
                             chans=dict(chans), station=station, tracker=trk))
            t += secs
            tracker = True
    return segs, t


def sample_timeline(segs, t, lag_s=0.0):
    """Commanded (lag 0) or actual (servo lag) axis positions, velocities, accelerations."""
    tt = np.clip(t - lag_s, 0.0, None)
    t0 = np.array([s["t0"] for s in segs])
    idx = np.clip(np.searchsorted(t0, tt, side="right") - 1, 0, len(segs) - 1)
    out = {a: np.zeros_like(tt) for a in AXES}
    vel = {a: np.zeros_like(tt) for a in AXES}
    acc = {a: np.zeros_like(tt) for a in AXES}
    bounds = np.searchsorted(idx, np.arange(len(segs) + 1), side="left")
    for k, s in enumerate(segs):
        m = slice(bounds[k], bounds[k + 1])
        if bounds[k] == bounds[k + 1]:
            continue
        if s["kind"] != "move":
            for a in AXES:
                out[a][m] = s["p0"][a]
            continue
        D = s["t1"] - s["t0"]
        ta = s["ta"]
        tau = np.clip(tt[m] - s["t0"], 0.0, D)
        vn = 1.0 / (D - ta)            # normalised cruise speed
        an = vn / ta                   # normalised acceleration
        sn = np.where(tau < ta, 0.5 * an * tau ** 2,
                      np.where(tau < D - ta, 0.5 * an * ta ** 2 + vn * (tau - ta),
                               1.0 - 0.5 * an * (D - tau) ** 2))
        sv = np.where(tau < ta, an * tau, np.where(tau < D - ta, vn, an * (D - tau)))
        sa = np.where(tau < ta, an, np.where(tau < D - ta, 0.0, -an))
        for a in AXES:
            dlt = s["p1"][a] - s["p0"][a]
            out[a][m] = s["p0"][a] + dlt * sn
            vel[a][m] = dlt * sv
            acc[a][m] = dlt * sa
    return out, vel, acc, idx


def last_direction(v, init=-1.0, eps=1e-6):
    """Sign of the last non-zero velocity, held while stationary."""
    sg = np.where(v > eps, 1.0, np.where(v < -eps, -1.0, 0.0))
    nz = np.nonzero(sg)[0]
    out = np.full(v.shape, init)
    if len(nz):
        pos = np.searchsorted(nz, np.arange(len(v)), side="right") - 1
        ok = pos >= 0
        out[ok] = sg[nz[pos[ok]]]
    return out


def first_order_lag(t, u, tau, y0):
    """Exact first-order lag of a piecewise-linear input."""
    y = np.empty_like(u)
    y[0] = y0
    for k in range(1, len(u)):
        h = t[k] - t[k - 1]
        a = math.exp(-h / tau)
        # exact for linear input over the step
        slope = (u[k] - u[k - 1]) / h
        y[k] = a * y[k - 1] + (1 - a) * u[k - 1] + slope * (h - tau * (1 - a))
    return y


def oscillator(t, f_hz, zeta, force):
    """y'' + 2 zeta w y' + w^2 y = force (ZOH per sample, w may vary per sample)."""
    n = len(t)
    y = np.zeros(n)
    yv = 0.0
    yd = 0.0
    for k in range(1, n):
        h = t[k] - t[k - 1]
        w = 2 * math.pi * f_hz[k - 1]
        z = zeta
        sig = z * w
        wd = w * math.sqrt(1 - z * z)
        ex = math.exp(-sig * h)
        c = math.cos(wd * h)
        s = math.sin(wd * h)
        yp = force[k - 1] / (w * w)
        dy = yv - yp
        yv_new = ex * (c + sig / wd * s) * dy + ex * s / wd * yd + yp
        yd = -ex * w * w / wd * s * dy + ex * (c - sig / wd * s) * yd
        yv = yv_new
        y[k] = yv
    return y


# ----------------------------------------------------------------------------
# channels
# ----------------------------------------------------------------------------

def draw_channel_params(rng, scn):
    cp = {}
    for nm in scn["extras"]:
        if nm == "amb_T":
            cp[nm] = dict(T0=uni(rng, 20.5, 23.0), amp=uni(rng, 0.2, 0.45), per=uni(rng, 1400, 2400),
                          ph=uni(rng, -math.pi, math.pi), trend=uni(rng, -0.3, 0.3), noise=0.02, dec=2)
        elif nm == "cab_temp_C":
            cp[nm] = dict(T0=uni(rng, 26.0, 29.0), rise=uni(rng, 1.0, 2.5), tau=uni(rng, 1200, 2400),
                          noise=0.05, dec=1)
        elif nm == "vac_kPa":
            cp[nm] = dict(mean=uni(rng, -2.0, -1.0), noise=0.3, dec=1)
        elif nm == "Iz_A":
            cp[nm] = dict(hold=uni(rng, 10.5, 13.0), k_acc=0.004, noise=0.15, dec=2)
        elif nm == "air_bar":
            cp[nm] = dict(hi=uni(rng, 6.0, 6.2), drop=uni(rng, 0.2, 0.35), per=uni(rng, 150, 260),
                          noise=0.01, dec=3)
        elif nm == "speed_ovr_pct":
            cp[nm] = dict(value=30.0, dec=0)
        else:
            raise ValueError(nm)
    tc = scn.get("temp_channel")
    if tc:
        cp[tc] = dict(T0=uni(rng, 21.5, 23.5), rise=uni(rng, 3.0, 4.5), tau_h=uni(rng, 600, 1100),
                      amp=uni(rng, 0.4, 0.8), per=uni(rng, 1100, 1700), ph=uni(rng, -math.pi, math.pi),
                      noise=0.02, dec=2)
    return cp


def temp_sensor_clean(p, t):
    return (p["T0"] + p["rise"] * (1 - np.exp(-t / p["tau_h"]))
            + p["amp"] * (np.sin(2 * math.pi * t / p["per"] + p["ph"]) - math.sin(p["ph"])))


def channel_series(nm, p, t, acc_z, rng):
    n = len(t)
    if nm == "amb_T":
        v = p["T0"] + p["amp"] * np.sin(2 * math.pi * t / p["per"] + p["ph"]) + p["trend"] * t / 3600.0
    elif nm == "cab_temp_C":
        v = p["T0"] + p["rise"] * (1 - np.exp(-t / p["tau"]))
    elif nm == "vac_kPa":
        v = np.full(n, p["mean"])
    elif nm == "Iz_A":
        v = p["hold"] + p["k_acc"] * acc_z
    elif nm == "air_bar":
        v = p["hi"] - p["drop"] * ((t / p["per"]) % 1.0)
    elif nm == "speed_ovr_pct":
        return np.full(n, p["value"])
    else:  # temperature sensor
        v = temp_sensor_clean(p, t)
    return np.round(v + rng.normal(0, p["noise"], n), p["dec"])


# ----------------------------------------------------------------------------
# state and displacement evaluation (shared by the log and the truth grid)
# ----------------------------------------------------------------------------

def make_state(z, x, th_deg, T, r0, e, ch, dir_z, dir_x, lag, t, bp):
    th = np.radians(th_deg)
    rho = r0 + x
    u = rho * np.cos(th) - e * np.sin(th)
    v = rho * np.sin(th) + e * np.cos(th)
    sag0 = base_sag(bp, z, x, th)
    return dict(z=z, x=x, th=th, T=T, rho=rho, u=u, v=v, Px=T + u, Py=v, Pz=z - sag0,
                sag0=sag0, ch=ch, dir_z=dir_z, dir_x=dir_x, lag=lag, t=t)


def effect_displacements(eff_list, S):
    """[(name, compensable, (dx, dy, dz))]"""
    out = []
    for name, params in eff_list:
        E = EFFECTS[name]
        out.append((name, E["compensable"], E["disp"](params, S)))
    return out


def true_dz(truth_like, S):
    """Compensable sag: base sag - sum of compensable vertical displacements."""
    dz = S["sag0"].copy()
    for name, comp, d in effect_displacements(truth_like["effect_params"], S):
        if comp:
            dz = dz - d[2]
    return dz


# ----------------------------------------------------------------------------
# generation
# ----------------------------------------------------------------------------

def scenario_rng(name, seed):
    return np.random.default_rng([zlib.crc32(name.encode()), int(seed)])


def generate(name, seed, rate=20.0, keep_arrays=False):
    scn = SCEN_BY_NAME[name]
    rng = scenario_rng(name, seed)
    # robot
    r0 = uni(rng, 760, 930)
    e = uni(rng, -45, 45)
    bp = draw_base(rng)
    xscale_ppm = rng.normal(0, 5.0)   # horizontal x scale error (not vertical; realism)
    eff_list = []
    for en in scn["effects"]:
        eff_list.append([en, EFFECTS[en]["draw"](rng, scn)])
    chp = draw_channel_params(rng, scn)
    # vibration
    vib = dict(zeta_v=uni(rng, 0.025, 0.045), zeta_l=uni(rng, 0.035, 0.06), f0=uni(rng, 4.4, 5.0),
               f1=uni(rng, 2.0, 2.6), kx=uni(rng, 0.06, 0.12), lat=uni(rng, 0.15, 0.25),
               ambient_mm=uni(rng, 0.002, 0.004), lat_ratio=uni(rng, 1.4, 1.7))
    passes = make_passes(scn)
    T_home = passes[0]["T_home"]
    sts, vis_home = draw_stations(rng, scn, r0, e, T_home)
    dwell_base = 5.0 if scn["program"].startswith("rail") else 6.0
    acts = build_stops(scn, rng, passes, sts, r0, e, dwell_base)
    segs, t_end = timeline(acts, passes)

    n = int(math.floor(t_end * rate)) + 1
    t = np.arange(n) / rate
    cmd, vel, acc, sidx = sample_timeline(segs, t)
    act, _, _, _ = sample_timeline(segs, t, lag_s=0.015)
    seg_station = np.array([s["station"] for s in segs])[sidx]
    seg_tracker = np.array([s["tracker"] for s in segs])[sidx]

    # channels: pass-level (load, arm) and sensors
    ch = {}
    pass_names = sorted({k for ps in passes for k in ps["chans"]})
    for nm in pass_names:
        ch[nm] = np.array([s["chans"].get(nm, 0.0) for s in segs])[sidx]
    sensors = {}
    for nm, p in chp.items():
        sensors[nm] = channel_series(nm, p, t, acc["z"], rng)
        ch[nm] = sensors[nm]
    # lagged structure temperature (on a 1 s grid, then interpolated)
    lag = {}
    for en, p in eff_list:
        if en == "thermal":
            sp = chp[p["channel"]]
            tg = np.arange(0.0, t_end + 2.0, 1.0)
            ug = temp_sensor_clean(sp, tg)
            p["T_ref_C"] = float(ug[0])
            yg = first_order_lag(tg, ug, p["tau_s"], ug[0])
            lag[p["channel"]] = np.interp(t, tg, yg)
    dir_z = last_direction(vel["z"])
    dir_x = last_direction(vel["x"])

    # geometry at the actual axes
    S = make_state(act["z"], act["x"], act["th"], act["T"], r0, e, ch,
                   dir_z, dir_x, lag, t, bp)
    disp = effect_displacements(eff_list, S)
    Px = S["Px"].copy()
    Py = S["Py"].copy()
    Pz = S["Pz"].copy()
    for _, _, (dx, dy, dz) in disp:
        Px += dx
        Py += dy
        Pz += dz
    # horizontal x scale error along the arm
    th = S["th"]
    dxs = xscale_ppm * 1e-6 * S["x"]
    Px += dxs * np.cos(th)
    Py += dxs * np.sin(th)
    Pst_x, Pst_y, Pst_z = Px.copy(), Py.copy(), Pz.copy()
    # vibration: vertical mode driven by z and x accelerations, lateral by tangential acceleration
    fv = vib["f0"] - (vib["f0"] - vib["f1"]) * (cmd["x"] / XM)
    sag_full = np.maximum(S["sag0"], 0.5)
    a_tan = np.radians(acc["th"]) * (r0 + cmd["x"]) - acc["T"] * np.sin(th)
    wv2 = (2 * math.pi * fv) ** 2
    w_nom = 2 * math.pi * 3.0
    amb = rng.normal(0, 1.0, n) * vib["ambient_mm"] * math.sqrt(4 * vib["zeta_v"] * w_nom ** 3 * rate)
    force_v = -wv2 * sag_full / GRAV * (acc["z"] + vib["kx"] * acc["x"]) + amb
    yv = oscillator(t, fv, vib["zeta_v"], force_v)
    fl = fv * vib["lat_ratio"]
    force_l = -(2 * math.pi * fl) ** 2 * vib["lat"] * sag_full / GRAV * a_tan
    yl = oscillator(t, fl, vib["zeta_l"], force_l)
    Pz += yv
    Px += -yl * np.sin(th)
    Py += yl * np.cos(th)

    # tracker
    X = np.full(n, np.nan)
    Y = np.full(n, np.nan)
    Zt = np.full(n, np.nan)
    meas = np.zeros(n, dtype=bool)
    for s, st in enumerate(sts):
        m = (seg_station == s) & seg_tracker
        if not m.any():
            continue
        vis = visible(st, act["T"], act["th"], act["z"], act["x"], r0, e)
        m &= vis
        R = st["R"]
        c = np.array(st["c"])
        rel = np.stack([Px - c[0], Py - c[1], Pz - c[2]])
        rng_mm = np.sqrt((rel ** 2).sum(0))
        tr = R @ rel
        sig = st["sigma0_mm"] + st["ppm"] * 1e-6 * rng_mm
        noise = rng.normal(0, 1.0, (3, n)) * sig
        # slowly correlated air turbulence (AR(1), 1.5 s)
        a = math.exp(-1.0 / (1.5 * rate))
        wn = rng.normal(0, 1.0, (3, n)) * math.sqrt(1 - a * a)
        ar = np.zeros((3, n))
        ar = lfilter([1.0], [1.0, -a], wn, axis=1) * st["turb_mm_per_5m"] * rng_mm / 5000.0
        tr = tr + noise + ar
        X[m], Y[m], Zt[m] = tr[0][m], tr[1][m], tr[2][m]
        meas |= m
    # beam breaks (someone walks through the beam, the cable carrier)
    n_breaks = rng.poisson(t_end / 220.0)
    for _ in range(n_breaks):
        tb = rng.uniform(0, t_end)
        db = rng.uniform(0.3, 4.0)
        meas[(t >= tb) & (t < tb + db)] = False
    # relock transients: first 3 samples of every measured run
    starts = np.nonzero(meas & ~np.concatenate([[False], meas[:-1]]))[0]
    for k in starts:
        for j in range(3):
            if k + j < n and meas[k + j]:
                X[k + j] += rng.normal(0, 0.04)
                Y[k + j] += rng.normal(0, 0.04)
                Zt[k + j] += rng.normal(0, 0.04)
    # gross outliers
    idx_m = np.nonzero(meas)[0]
    n_out = max(2, int(2e-4 * len(idx_m)))
    for k in rng.choice(idx_m, size=min(n_out, len(idx_m)), replace=False):
        mag = rng.uniform(0.3, 3.0)
        dvec = rng.normal(0, 1, 3)
        dvec *= mag / np.linalg.norm(dvec)
        X[k] += dvec[0]
        Y[k] += dvec[1]
        Zt[k] += dvec[2]
    X[~meas] = np.nan
    Y[~meas] = np.nan
    Zt[~meas] = np.nan

    # ---- truth grid
    truth = dict(format="blind-truth/1", scenario=name, seed=int(seed), rate_hz=rate,
                 description=scn["desc"], r0_mm=r0, e_mm=e, x_max_mm=XM, z_max_mm=ZM,
                 work_theta=list(scn["dirs"]), between_theta=between_dirs(scn["dirs"]),
                 base_sag=bp, effect_params=eff_list, xscale_ppm=xscale_ppm,
                 channel_params=chp, vibration=vib,
                 stations=[dict(id=s, c_mm=st["c"], R=st["R"].tolist(), hw_deg=st["hw_deg"],
                                sigma0_mm=st["sigma0_mm"], ppm=st["ppm"],
                                turb_mm_per_5m=st["turb_mm_per_5m"]) for s, st in enumerate(sts)],
                 station_visibility_at_home=vis_home,
                 expected_verdict=scn["verdict"])
    grid_cols, grid = make_grid(scn, passes, ch, sensors, truth, bp, r0, e, rng)
    truth["grid"] = dict(columns=grid_cols, data=grid)
    truth["effects"] = effect_summary(scn, eff_list, truth, grid_cols, grid, t, S, disp)
    mcount = int(meas.sum())
    truth["program"] = dict(duration_s=float(t_end), rows=int(n), measured_rows=mcount,
                            stops=int(sum(1 for a in acts if a[0] == "dwell")),
                            dwell_s=dwell_base, stations=len(sts), kind=scn["program"],
                            passes=[dict(chans=ps["chans"], T_list=ps["T_list"], home_z=ps["home"][0],
                                         home_x=ps["home"][1], other=ps["other"]) for ps in passes],
                            speeds=VMAX, accels=AMAX, servo_lag_s=0.015)
    log = dict(t=t, z=cmd["z"], th=cmd["th"], x=cmd["x"], T=cmd["T"], X=X, Y=Y, Z=Zt,
               station=seg_station, valid=meas, ch=ch, order=pass_names + list(chp.keys()),
               chdec={**{k: 0 for k in pass_names}, **{k: v["dec"] for k, v in chp.items()}})
    if keep_arrays:
        log["_S"] = S
        log["_disp"] = disp
        log["_P_static"] = (Pst_x, Pst_y, Pst_z)
        log["_sensors"] = sensors
    return log, truth


def between_dirs(dirs):
    d = sorted(((a + 180.0) % 360.0) - 180.0 for a in dirs)
    out = []
    for i in range(len(d)):
        a = d[i]
        b = d[(i + 1) % len(d)] + (360.0 if i == len(d) - 1 else 0.0)
        m = 0.5 * (a + b)
        m = ((m + 180.0) % 360.0) - 180.0
        if abs(m + 180.0) < 1e-9:
            m = 180.0
        out.append(m)
    return sorted(out)


def make_grid(scn, passes, ch, sensors, truth, bp, r0, e, rng):
    zs = sorted({z for ps in passes for z in ps["home"][0]} | {z for ps in passes for z, _ in ps["other"]})
    xs = sorted({x for ps in passes for x in ps["home"][1]} | {x for ps in passes for _, x in ps["other"]})
    Ts = sorted({T for ps in passes for T in ps["T_list"]})
    ths = sorted(list(scn["dirs"]) + truth["between_theta"])
    levels = []   # (name, values) for relevant channels (product)
    for nm in sorted({k for ps in passes for k in ps["chans"]}):
        levels.append((nm, sorted({ps["chans"][nm] for ps in passes})))
    tc = scn.get("temp_channel")
    if tc:
        v = sensors[tc]
        lo, hi = float(np.min(v)), float(np.max(v))
        levels.append((tc, [round(lo, 2), round(0.5 * (lo + hi), 2), round(hi, 2)]))
    dircols = []
    if "z_lash" in scn["effects"]:
        levels.append(("z_mm:direction", [-1.0, 1.0]))
        dircols.append("z_mm:direction")
    if "x_lash" in scn["effects"]:
        levels.append(("x_mm:direction", [-1.0, 1.0]))
        dircols.append("x_mm:direction")
    import itertools
    base_iter = list(itertools.product(zs, xs, ths, Ts))
    lev_iter = list(itertools.product(*[v for _, v in levels])) if levels else [()]
    rows = []
    for b in base_iter:
        for lv in lev_iter:
            rows.append(list(b) + list(lv))
    A = np.array(rows, dtype=float)
    cols = ["z_mm", "x_mm", "theta_deg", "T_mm"] + [nm for nm, _ in levels]
    # distractor / other sensor channels: cycled over their quantiles, decorrelated from the grid
    others = [nm for nm in truth["channel_params"] if nm != tc]
    extra = []
    for j, nm in enumerate(others):
        v = sensors[nm]
        q = [float(np.round(np.quantile(v, qq), 3)) for qq in (0.1, 0.5, 0.9)]
        k = (np.arange(len(A)) * (j + 2) + j) % 3
        extra.append(np.array(q)[k])
        cols.append(nm)
    if extra:
        A = np.column_stack([A] + extra)
    n = len(A)
    col = {c: A[:, i] for i, c in enumerate(cols)}
    chd = {c: col[c] for c in cols[4:]}
    lagd = {tc: col[tc]} if tc else {}
    dz_dir = col.get("z_mm:direction", np.ones(n))
    dx_dir = col.get("x_mm:direction", np.ones(n))
    S = make_state(col["z_mm"], col["x_mm"], col["theta_deg"], col["T_mm"], r0, e, chd,
                   dz_dir, dx_dir, lagd, np.zeros(n), bp)
    dz = true_dz(truth, S)
    cols.append("dz_mm")
    A = np.column_stack([A, dz])
    return cols, [[round(float(v), 9) for v in row] for row in A]


def gauge_fit(Xb, Yb, r, mask):
    M = np.column_stack([np.ones(mask.sum()), Xb[mask], Yb[mask]])
    coef, *_ = np.linalg.lstsq(M, r[mask], rcond=None)
    return coef[0] + coef[1] * Xb + coef[2] * Yb


def theta_in(th, dirs, tol=1e-6):
    th = np.asarray(th)
    m = np.zeros(th.shape, dtype=bool)
    for d in dirs:
        dd = ((th - d + 180.0) % 360.0) - 180.0
        m |= np.abs(dd) < tol
    return m


def effect_summary(scn, eff_list, truth, cols, grid, t, S_log, disp_log):
    A = np.array(grid, dtype=float)
    col = {c: A[:, i] for i, c in enumerate(cols)}
    n = len(A)
    chd = {c: col[c] for c in cols[4:-1]}
    tc = scn.get("temp_channel")
    lagd = {tc: col[tc]} if tc else {}
    S = make_state(col["z_mm"], col["x_mm"], col["theta_deg"], col["T_mm"], truth["r0_mm"],
                   truth["e_mm"], chd, col.get("z_mm:direction", np.ones(n)),
                   col.get("x_mm:direction", np.ones(n)), lagd, np.zeros(n), truth["base_sag"])
    work = theta_in(col["theta_deg"], truth["work_theta"])
    out = []
    for (name, params), (_, comp, d) in zip(eff_list, effect_displacements(eff_list, S)):
        E = EFFECTS[name]
        item = dict(name=name, description=E["desc"], channels=E["channels"](scn), compensable=comp)
        if comp:
            r = -d[2]
            r = r - gauge_fit(S["Px"], S["Py"], r, work)
            item["size_max_mm"] = float(np.max(np.abs(r[work])))
            item["size_rms_mm"] = float(np.sqrt(np.mean(r[work] ** 2)))
        else:
            k = [i for i, (nm, _, _) in enumerate(disp_log) if nm == name][0]
            dzl = disp_log[k][2][2]
            item["size_max_mm"] = float(np.max(dzl) - np.min(dzl))
            item["size_rms_mm"] = float(np.std(dzl))
            item["note"] = "size over the log (peak-to-peak), not in dz_mm"
        out.append(item)
    return out


# ----------------------------------------------------------------------------
# writing
# ----------------------------------------------------------------------------

def fmt_col(a, dec):
    f = "%." + str(dec) + "f"
    return [f % v for v in a]


def write_log(path, log, name, seed, rate):
    n = len(log["t"])
    cols = ["t_s", "z_mm", "theta_deg", "x_mm", "T_mm", "X_mm", "Y_mm", "Z_mm", "station", "valid"]
    cols += log["order"]
    miss = "nan" if zlib.crc32(name.encode()) % 3 == 0 else ""
    s_base = 1 if zlib.crc32(name.encode()) % 4 == 1 else 0
    tcol = fmt_col(log["t"], 3)
    zc = fmt_col(log["z"], 2)
    thc = fmt_col(log["th"], 4)
    xc = fmt_col(log["x"], 2)
    Tc = fmt_col(log["T"], 2)
    Xc = fmt_col(np.nan_to_num(log["X"]), 4)
    Yc = fmt_col(np.nan_to_num(log["Y"]), 4)
    Zc = fmt_col(np.nan_to_num(log["Z"]), 4)
    st = [str(int(v) + s_base) for v in log["station"]]
    val = log["valid"]
    chs = [fmt_col(log["ch"][c], log["chdec"][c]) for c in log["order"]]
    rid = "GHR-7G-%04d" % (zlib.crc32(("%s/%d" % (name, seed)).encode()) % 10000)
    lines = ["# robot_id: " + rid,
             "# x_max_mm: %g" % XM,
             "# z_max_mm: %g" % ZM,
             "# program: stop-and-go calibration (blind generator, scenario %s)" % name,
             "# tracker_rate_hz: %g" % rate,
             ",".join(cols)]
    for i in range(n):
        if val[i]:
            xyz = Xc[i] + "," + Yc[i] + "," + Zc[i] + "," + st[i] + ",1"
        else:
            xyz = miss + "," + miss + "," + miss + "," + st[i] + ",0"
        row = tcol[i] + "," + zc[i] + "," + thc[i] + "," + xc[i] + "," + Tc[i] + "," + xyz
        if chs:
            row += "," + ",".join(c[i] for c in chs)
        lines.append(row)
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    return s_base


def scenario_table():
    out = []
    for s in SCENARIOS:
        chans = []
        comp = True
        for en in s["effects"]:
            chans += EFFECTS[en]["channels"](s)
            comp = comp and EFFECTS[en]["compensable"]
        ne = len(s["effects"])
        if s["name"] == "clean":
            kind = "clean"
        elif s["verdict"] == "refused":
            kind = "refused"
        elif s["verdict"] == "unexplained":
            kind = "unnamed"
        elif ne == 0:
            kind = "directions"
        else:
            kind = {1: "single", 2: "two-effect", 3: "three-effect"}[ne]
        item = dict(name=s["name"], kind=kind, description=s["desc"], effects=s["effects"],
                    expected_channels=chans,
                    compensable=comp,
                    compensable_channels=[c for en in s["effects"] if EFFECTS[en]["compensable"]
                                          for c in EFFECTS[en]["channels"](s)],
                    expected_verdict=s["verdict"], work_theta=s["dirs"], program=s["program"],
                    stations=s["stations"],
                    log_channels=sorted({k for ps in make_passes(s) for k in ps["chans"]}
                                        | set(s["extras"]) | ({s["temp_channel"]} if s.get("temp_channel") else set())))
        if s.get("verdict_alt"):
            item["acceptable_verdicts"] = [s["verdict"], s["verdict_alt"]]
            item["verdict_note"] = ("the only structure left by a correct compensation is a drift over time that "
                                    "no logged channel explains; 'explained' (by a non-exported drift) and "
                                    "'unexplained' (the exported model cannot hold it) are both defensible. "
                                    "Required either way: nothing compensable exported for the drift, truth "
                                    "error of the compensable part at the noise level.")
        if s["verdict"] == "refused":
            item["refusal"] = "only 3 theta directions measured: the fit must exit 2 with a clear message"
        out.append(item)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out")
    ap.add_argument("--truth")
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--write-scenarios")
    a = ap.parse_args(argv)
    if a.list:
        for s in SCENARIOS:
            print("%-30s %s" % (s["name"], s["desc"]))
        return 0
    if a.write_scenarios:
        with open(a.write_scenarios, "w") as f:
            json.dump(dict(format="blind-scenarios/1", frozen=FROZEN_DATE, scenarios=scenario_table()),
                      f, indent=1)
            f.write("\n")
        return 0
    if not (a.scenario and a.out and a.truth):
        ap.error("--scenario, --out and --truth are required")
    if a.scenario not in SCEN_BY_NAME:
        ap.error("unknown scenario %s (see --list)" % a.scenario)
    if not (1.0 <= a.rate <= 1000.0):
        ap.error("--rate must be within 1..1000 Hz")
    log, truth = generate(a.scenario, a.seed, a.rate)
    s_base = write_log(a.out, log, a.scenario, a.seed, a.rate)
    truth["station_label_offset"] = s_base
    with open(a.truth, "w") as f:
        json.dump(truth, f, separators=(",", ":"))
        f.write("\n")
    p = truth["program"]
    sys.stderr.write("%s seed %d: %d rows, %.0f s program, %d measured, %d stops, %d stations\n"
                     % (a.scenario, a.seed, p["rows"], p["duration_s"], p["measured_rows"], p["stops"],
                        p["stations"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
