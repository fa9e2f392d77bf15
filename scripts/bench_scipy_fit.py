#!/usr/bin/python3
"""Speed baseline for `deflect fit`: a straightforward numpy/scipy
least_squares of the same model on the same log, timed in this process, and
`deflect fit` run end to end (subprocess) on the same file. Prints both times
and their ratio, and the paper deltas of both fits so they can be compared.

Model (docs/model.md): P = [T + (r0+x) cos th - e sin th,
(r0+x) sin th + e cos th, z - dz], P_tracker = R_s P + t_s per station,
dz = (x/xm)^2 sum_ij delta_ij L_i(z) S_j(theta) (paper Eq. 5-8, the derived
closed form of libfit/model/src/paper.cpp). Settled rows: measured, all axes
unchanged for >= SETTLE_S. Robust loss: soft_l1 (scipy's Huber-like).

usage: /usr/bin/python3 scripts/bench_scipy_fit.py LOG.csv [--deflect build/apps/deflect]
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

SETTLE_S = 1.5


def read_log(path):
    meta = {}
    with open(path) as f:
        lines = f.read().splitlines()
    body = []
    header = None
    for ln in lines:
        if not ln or ln.startswith('#'):
            if ln.startswith('#') and ':' in ln:
                k, v = ln[1:].split(':', 1)
                meta[k.strip()] = v.strip()
            continue
        if header is None:
            header = ln.split(',')
            continue
        body.append(ln)
    cols = {h: i for i, h in enumerate(header)}
    data = np.genfromtxt(body, delimiter=',', dtype=float, missing_values='', filling_values=np.nan)
    get = lambda n, d=0.0: data[:, cols[n]] if n in cols else np.full(len(data), d)
    return meta, {k: get(k) for k in ['t_s', 'z_mm', 'theta_deg', 'x_mm', 'X_mm', 'Y_mm', 'Z_mm']} | {
        'T_mm': get('T_mm'), 'station': get('station'), 'valid': get('valid', 1.0)}


def settled_rows(c):
    ax = np.stack([c['z_mm'], c['theta_deg'], c['x_mm'], c['T_mm']], axis=1)
    moving = np.any(np.abs(np.diff(ax, axis=0)) > 1e-6, axis=1)
    t = c['t_s']
    last_move = np.full(len(t), -np.inf)
    idx = np.where(np.concatenate([[False], moving]))[0]
    lm = np.full(len(t), -1)
    lm[idx] = idx
    lm = np.maximum.accumulate(lm)
    last_move = np.where(lm >= 0, t[np.maximum(lm, 0)], -np.inf)
    ok = (c['valid'] != 0) & np.isfinite(c['X_mm']) & np.isfinite(c['Y_mm']) & np.isfinite(c['Z_mm'])
    return ok & (t - last_move >= SETTLE_S)


def sextic_cardinals():
    d = np.eye(4)
    pi = np.pi
    A = []
    for j in range(4):
        d0, d1, d2, d3 = d[j]
        A.append([4 * (8 * d0 - 9 * d1 + 8 * d2 - 7 * d3) / (9 * pi**6), 16 * (d2 - d0) / (9 * pi**5),
                  (47 * d3 - 64 * d2 + 81 * d1 - 64 * d0) / (9 * pi**4), 32 * (d0 - d2) / (9 * pi**3),
                  2 * (-5 * d3 + 16 * d2 - 27 * d1 + 16 * d0) / (9 * pi**2), 16 * (d2 - d0) / (9 * pi), d1])
    return np.array(A)


def design(z, x, th_deg, xm, zm):
    th = np.deg2rad((th_deg + 180.0) % 360.0 - 180.0)
    S = np.stack([np.polyval(a, th) for a in sextic_cardinals()], axis=1)  # n x 4
    u = z / zm
    L = np.stack([(2 * u - 1) * (u - 1), 4 * u * (1 - u), u * (2 * u - 1)], axis=1)  # nodes 0, zm/2, zm
    return ((x / xm) ** 2)[:, None] * (L[:, :, None] * S[:, None, :]).reshape(len(z), 12)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('log')
    ap.add_argument('--deflect', default=os.path.join(os.path.dirname(__file__), '..', 'build', 'apps', 'deflect'))
    a = ap.parse_args()

    t0 = time.perf_counter()
    meta, c = read_log(a.log)
    sel = settled_rows(c)
    xm = float(meta.get('x_max_mm', np.max(c['x_mm'])))
    zm = float(meta.get('z_max_mm', np.max(c['z_mm'])))
    z, x, th, T = c['z_mm'][sel], c['x_mm'][sel], c['theta_deg'][sel], c['T_mm'][sel]
    M = np.stack([c['X_mm'][sel], c['Y_mm'][sel], c['Z_mm'][sel]], axis=1)
    st = c['station'][sel].astype(int)
    stations = np.unique(st)
    D = design(z, x, th, xm, zm)
    t_read = time.perf_counter() - t0

    def nominal(r0, e, dz):
        ct, s = np.cos(np.deg2rad(th)), np.sin(np.deg2rad(th))
        return np.stack([T + (r0 + x) * ct - e * s, (r0 + x) * s + e * ct, z - dz], axis=1)

    # Start: Kabsch per station on the nominal kinematics (r0 = e = 0, dz = 0).
    P0 = nominal(0.0, 0.0, 0.0)
    p0 = []
    for s in stations:
        m = st == s
        a_, b_ = P0[m], M[m]
        H = (a_ - a_.mean(0)).T @ (b_ - b_.mean(0))
        U, _, Vt = np.linalg.svd(H)
        Dg = np.diag([1, 1, np.sign(np.linalg.det(Vt.T @ U.T))])
        R = Vt.T @ Dg @ U.T
        p0 += list(Rotation.from_matrix(R).as_rotvec()) + list(b_.mean(0) - R @ a_.mean(0))
    p0 = np.array(p0 + [0.0, 0.0] + [0.0] * 12)
    ns = len(stations)

    def residual(p):
        r0, e = p[6 * ns], p[6 * ns + 1]
        dz = D @ p[6 * ns + 2:]
        P = nominal(r0, e, dz)
        out = np.empty_like(M)
        for k, s in enumerate(stations):
            m = st == s
            R = Rotation.from_rotvec(p[6 * k:6 * k + 3]).as_matrix()
            out[m] = M[m] - (P[m] @ R.T + p[6 * k + 3:6 * k + 6])
        return out.ravel()

    t1 = time.perf_counter()
    sol = least_squares(residual, p0, loss='soft_l1', f_scale=0.05, x_scale='jac', method='trf')
    t_fit = time.perf_counter() - t1
    t_scipy = time.perf_counter() - t0
    deltas = sol.x[6 * ns + 2:].reshape(3, 4)

    with tempfile.TemporaryDirectory() as d:
        t2 = time.perf_counter()
        subprocess.run([a.deflect, 'fit', a.log, '--out', os.path.join(d, 'c.json'), '--report',
                        os.path.join(d, 'r.json'), '--no-diagnose', '--quiet'], check=True)
        t_deflect = time.perf_counter() - t2
        rep = json.load(open(os.path.join(d, 'r.json')))
    dd = np.array([[v['value_mm'] for v in row] for row in rep['baseline']['delta_mm']])
    print(f'log {a.log}: {len(sel)} rows, {int(sel.sum())} settled rows used by scipy, {ns} stations')
    print(f'scipy least_squares: read+select {t_read:.3f} s, fit {t_fit:.3f} s ({sol.nfev} evaluations), total {t_scipy:.3f} s')
    print(f'deflect fit (end to end, paper baseline + hold-out): {t_deflect:.3f} s')
    print(f'speed-up: {t_scipy / t_deflect:.1f}x')
    print(f'max |delta_scipy - delta_deflect| = {np.max(np.abs(deltas - dd)):.4f} mm')
    return 0


if __name__ == '__main__':
    sys.exit(main())
