#!/usr/bin/python3
"""Self-check of the blind generator, without the toolkit.

    check_generator.py [--seeds 1,2] [--scenario NAME ...] [--rate HZ] [--keep DIR]

For every scenario and seed:
  1. the log is well-formed: metadata, header in the combined form, every row
     complete and numeric, t_s non-decreasing, valid in {0,1}, X/Y/Z present
     exactly on valid rows, station an integer, size <= 10 MB;
  2. the truth file has its keys; its grid has rows at the measured and the
     between directions and a column for every extra channel of the log;
     dz_mm equals the generator's own sag recomputed from the truth file's
     parameters alone (JSON round trip);
  3. the log agrees with the truth: valid settled samples transformed back
     with the true station poses lie on the generator's noise-free reflector
     position within the tracker noise; and, for scenarios whose state the
     grid holds completely (no time-dependent effect), the dwell means of
     z - P_z equal the grid's dz_mm at the same pose and channel levels;
  4. the same seed gives the same bytes, another seed other bytes.
Exit 0 when all pass.
"""

import argparse
import hashlib
import json
import math
import os
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import blind_sim as bs  # noqa: E402

COMBINED = ["t_s", "z_mm", "theta_deg", "x_mm", "T_mm", "X_mm", "Y_mm", "Z_mm", "station", "valid"]
TIME_EFFECTS = {"thermal", "drift"}


class Fail(Exception):
    pass


def need(cond, msg):
    if not cond:
        raise Fail(msg)


def parse_log(path):
    meta = {}
    header = None
    rows = []
    with open(path) as f:
        for ln, line in enumerate(f, 1):
            line = line.rstrip("\n")
            if not line.strip():
                continue
            if line.startswith("#"):
                if ":" in line:
                    k, v = line[1:].split(":", 1)
                    meta[k.strip()] = v.strip()
                continue
            if header is None:
                header = line.split(",")
                continue
            cells = line.split(",")
            need(len(cells) == len(header), "%s:%d: %d cells, header has %d" % (path, ln, len(cells), len(header)))
            rows.append(cells)
    need(header is not None, "no header")
    return meta, header, rows


def to_float(c):
    if c == "" or c.lower() == "nan":
        return math.nan
    return float(c)


def check_log(path, scn):
    size = os.path.getsize(path)
    meta, header, rows = parse_log(path)
    for k in ("robot_id", "x_max_mm", "z_max_mm"):
        need(k in meta, "metadata %s missing" % k)
    need(float(meta["x_max_mm"]) == bs.XM and float(meta["z_max_mm"]) == bs.ZM, "strokes")
    need(header[:len(COMBINED)] == COMBINED, "header not in the combined form: %s" % header[:10])
    need(len(set(header)) == len(header), "duplicate column")
    extras = header[len(COMBINED):]
    A = np.array([[to_float(c) for c in r] for r in rows])
    col = {h: A[:, i] for i, h in enumerate(header)}
    need(np.all(np.diff(col["t_s"]) >= 0), "t_s decreasing")
    v = col["valid"]
    need(set(np.unique(v)) <= {0.0, 1.0}, "valid not 0/1")
    xyz_ok = np.isfinite(col["X_mm"]) & np.isfinite(col["Y_mm"]) & np.isfinite(col["Z_mm"])
    need(np.all(xyz_ok == (v == 1)), "X/Y/Z present iff valid")
    need(np.all(np.isfinite(col["station"])) and np.all(col["station"] == np.round(col["station"])),
         "station not integer")
    for h in ["t_s", "z_mm", "theta_deg", "x_mm", "T_mm"] + extras:
        need(np.all(np.isfinite(col[h])), "column %s has non-numeric cells" % h)
    need(np.all((col["x_mm"] >= -1e-6) & (col["x_mm"] <= bs.XM + 1e-6)), "x outside stroke")
    need(np.all((col["z_mm"] >= -1e-6) & (col["z_mm"] <= bs.ZM + 1e-6)), "z outside stroke")
    need(np.all(np.abs(col["theta_deg"]) <= 180.0 + 1e-6), "theta outside +-180")
    return meta, header, col, extras, size


def check_truth(truth, scn, extras, log):
    for k in ("scenario", "seed", "r0_mm", "e_mm", "work_theta", "grid", "effects", "effect_params",
              "stations", "base_sag", "expected_verdict"):
        need(k in truth, "truth key %s missing" % k)
    need(truth["work_theta"] == scn["dirs"], "work_theta")
    cols = truth["grid"]["columns"]
    for c in ["z_mm", "x_mm", "theta_deg", "T_mm", "dz_mm"] + extras:
        need(c in cols, "grid column %s missing" % c)
    A = np.array(truth["grid"]["data"], dtype=float)
    col = {c: A[:, i] for i, c in enumerate(cols)}
    work = bs.theta_in(col["theta_deg"], truth["work_theta"])
    need(work.any() and (~work).any(), "grid needs rows at and between the measured directions")
    for d in truth["work_theta"]:
        need(bs.theta_in(col["theta_deg"], [d]).any(), "no grid row at %g" % d)
    # dz from the truth parameters alone
    n = len(A)
    chd = {c: col[c] for c in cols[4:] if c != "dz_mm"}
    tc = scn.get("temp_channel")
    lagd = {tc: col[tc]} if tc else {}
    S = bs.make_state(col["z_mm"], col["x_mm"], col["theta_deg"], col["T_mm"], truth["r0_mm"], truth["e_mm"],
                      chd, col.get("z_mm:direction", np.ones(n)), col.get("x_mm:direction", np.ones(n)),
                      lagd, np.zeros(n), truth["base_sag"])
    dz = bs.true_dz(truth, S)
    err = np.max(np.abs(dz - col["dz_mm"]))
    need(err < 1e-6, "grid dz_mm differs from the generator's sag by %.3g mm" % err)
    # full-stroke sag 10-25 mm somewhere near 10..25
    full = col["x_mm"] == bs.XM
    need(8.0 < np.max(S["sag0"][full]) < 26.0, "base sag at full stroke out of range")
    # every measured direction has measurements in the log
    for d in truth["work_theta"]:
        m = bs.theta_in(log["theta_deg"], [d], tol=1e-3) & (log["valid"] == 1)
        need(m.sum() > 200, "direction %g barely measured (%d rows)" % (d, m.sum()))
    for e in truth["effects"]:
        for k in ("name", "description", "channels", "compensable", "size_max_mm"):
            need(k in e, "effect key %s missing" % k)
    return col


def settled_mask(log, gap_s=3.0):
    """Rows at least gap_s after the last axis motion (from the log's own command columns)."""
    t = log["t_s"]
    moving = np.zeros(len(t), dtype=bool)
    for c in ("z_mm", "theta_deg", "x_mm", "T_mm"):
        d = np.diff(log[c], prepend=log[c][0])
        moving |= np.abs(d) > 1e-9
    last = np.where(moving, t, -np.inf)
    last = np.maximum.accumulate(last)
    return (t - last) >= gap_s


def check_consistency(name, seed, rate, truth, log, gcol):
    scn = bs.SCEN_BY_NAME[name]
    glog, _ = bs.generate(name, seed, rate, keep_arrays=True)
    Px, Py, Pz = glog["_P_static"]
    off = truth.get("station_label_offset", 0)
    ok = (log["valid"] == 1) & settled_mask(log)
    Pm = np.full((3, len(log["t_s"])), np.nan)
    for st in truth["stations"]:
        m = ok & (log["station"] == st["id"] + off)
        if not m.any():
            continue
        R = np.array(st["R"])
        Xt = np.stack([log["X_mm"][m], log["Y_mm"][m], log["Z_mm"][m]])
        Pm[:, m] = R.T @ Xt + np.array(st["c_mm"])[:, None]
    d = np.stack([Pm[0] - Px, Pm[1] - Py, Pm[2] - Pz])[:, ok]
    med = np.median(np.abs(d), axis=1)
    need(np.all(med < 0.05), "log vs noise-free reflector: median |d| %s mm" % np.round(med, 4))
    # dwell means of z - P_z against the grid
    if set(scn["effects"]) & TIME_EFFECTS:
        return dict(median_abs_dev_mm=[float(v) for v in med], grid_check="skipped (time-dependent effect)")
    cols = truth["grid"]["columns"]
    keycols = [c for c in cols if c != "dz_mm"]
    lut = {}
    for row in truth["grid"]["data"]:
        lut[tuple(round(v, 3) for v in row[:-1])] = row[-1]
    # direction channels from the log's own motion
    derived = {}
    for c in ("z_mm", "x_mm"):
        v = np.diff(log[c], prepend=log[c][0])
        derived[c + ":direction"] = bs.last_direction(v)
    # groups: runs of identical command
    sig = np.stack([log[c] for c in ("z_mm", "theta_deg", "x_mm", "T_mm")])
    change = np.r_[True, np.any(np.diff(sig, axis=1) != 0, axis=0)]
    gid = np.cumsum(change)
    devs = []
    Pz_meas = Pm[2]
    for g in np.unique(gid[ok]):
        m = ok & (gid == g) & np.isfinite(Pz_meas)
        if m.sum() < 20:
            continue
        i = np.nonzero(m)[0][0]
        key = []
        for c in keycols:
            if c in derived:
                key.append(round(float(derived[c][i]), 3))
            elif c == "theta_deg":
                key.append(round(float(log[c][i]), 3))
            else:
                key.append(round(float(log[c][i]), 3))
        key = tuple(key)
        if key not in lut:
            # distractor channels in the grid are cycled: match on the relevant columns only
            rel = [j for j, c in enumerate(keycols) if c in ("z_mm", "x_mm", "theta_deg", "T_mm")
                   or c.endswith(":direction") or c == scn.get("load_channel")
                   or c == scn.get("arm_channel")]
            cand = [v for k, v in lut.items() if all(k[j] == key[j] for j in rel)]
            if not cand:
                continue
            need(max(cand) - min(cand) < 1e-9, "grid dz depends on a distractor channel")
            dz_grid = cand[0]
        else:
            dz_grid = lut[key]
        sag_meas = np.median(log["z_mm"][m] - Pz_meas[m])
        devs.append(sag_meas - dz_grid)
    devs = np.array(devs)
    need(len(devs) > 20, "too few dwell groups matched the grid (%d)" % len(devs))
    need(np.median(np.abs(devs)) < 0.01 and np.percentile(np.abs(devs), 95) < 0.05,
         "dwell sag vs grid dz: median %.4f, p95 %.4f mm" % (np.median(np.abs(devs)),
                                                             np.percentile(np.abs(devs), 95)))
    return dict(median_abs_dev_mm=[float(v) for v in med], groups=int(len(devs)),
                group_median_abs_mm=float(np.median(np.abs(devs))),
                group_p95_abs_mm=float(np.percentile(np.abs(devs), 95)))


def run_one(name, seed, rate, tmp):
    scn = bs.SCEN_BY_NAME[name]
    logp = os.path.join(tmp, "%s_%d.csv" % (name, seed))
    trp = os.path.join(tmp, "%s_%d.json" % (name, seed))
    t0 = time.time()
    rc = bs.main(["--scenario", name, "--seed", str(seed), "--out", logp, "--truth", trp,
                  "--rate", str(rate)])
    gen_s = time.time() - t0
    need(rc == 0, "generator exit %s" % rc)
    meta, header, log, extras, size = check_log(logp, scn)
    need(size <= 10e6 * max(1.0, rate / 20.0), "log %.1f MB" % (size / 1e6))
    with open(trp) as f:
        truth = json.load(f)
    gcol = check_truth(truth, scn, extras, log)
    cons = check_consistency(name, seed, rate, truth, log, gcol)
    return dict(gen_s=round(gen_s, 2), size_mb=round(size / 1e6, 2), rows=len(log["t_s"]), **cons)


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--seeds", default="1,2")
    ap.add_argument("--scenario", action="append")
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--keep")
    a = ap.parse_args(argv)
    names = a.scenario or [s["name"] for s in bs.SCENARIOS]
    seeds = [int(s) for s in a.seeds.split(",")]
    tmp = a.keep or tempfile.mkdtemp(prefix="blindcheck")
    os.makedirs(tmp, exist_ok=True)
    bad = 0
    for nm in names:
        for sd in seeds:
            try:
                r = run_one(nm, sd, a.rate, tmp)
                print("ok   %-30s seed %-3d %s" % (nm, sd, json.dumps(r)))
            except Fail as exc:
                bad += 1
                print("FAIL %-30s seed %-3d %s" % (nm, sd, exc))
    # determinism
    nm = names[0]
    h = []
    for k, sd in enumerate([seeds[0], seeds[0], seeds[0] + 1000]):
        p = os.path.join(tmp, "det%d.csv" % k)
        bs.main(["--scenario", nm, "--seed", str(sd), "--out", p, "--truth", p + ".json",
                 "--rate", str(a.rate)])
        h.append(hashlib.sha256(open(p, "rb").read()).hexdigest())
    if h[0] != h[1] or h[0] == h[2]:
        bad += 1
        print("FAIL determinism (%s)" % nm)
    else:
        print("ok   determinism: same seed same bytes, other seed other bytes (%s)" % nm)
    if not a.keep:
        import shutil
        shutil.rmtree(tmp, ignore_errors=True)
    print("%d failure(s)" % bad)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
