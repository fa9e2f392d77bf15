#!/usr/bin/python3
"""Truth error of a compensation file on a blind scenario.

    truth_eval.py DEFLECT COMP.json TRUTH.json

Pipes the truth grid (z_mm, x_mm, theta_deg, T_mm and the scenario's channels)
through `DEFLECT compensate COMP.json --forward` with the grid's z as
`z_cmd_mm` (then `dz_mm` is the model at that z, the sag at the motor z, the
same quantity as the truth's dz_mm; the default inverse evaluates dz at the
command z' instead) and reads `dz_mm` back.  The residual
dz_comp - dz_true has the rigid-motion gauge removed (least squares
a + b*X_base + c*Y_base over the rows at the measured directions, X_base and
Y_base the reflector's base-frame position from the truth r0/e): a rigid motion
of the whole robot base is invisible to a tracker whose station poses are free.
The same a, b, c are applied to the rows between the measured directions.

Derived channels the compensation file asks for and the grid lacks are
supplied as a controller would at a static pose: `AXIS:velocity` and
`AXIS:acceleration` = 0; `AXIS:direction` cycled over -1/+1 independently of
the pose (the direction of the last move is arbitrary for a pose; where it
matters the grid carries it with its truth).

Prints one JSON line: work_rms_mm, work_max_mm (measured directions),
between_rms_mm, between_max_mm, the same with dz = 0 as uncomp_*, row counts.
A non-zero exit of compensate prints {"error": ...} and exits 1.
"""

import json
import subprocess
import sys

import numpy as np

AXIS_COLS = ("z_mm", "x_mm", "theta_deg", "T_mm")


def theta_in(th, dirs, tol=1e-6):
    m = np.zeros(th.shape, dtype=bool)
    for d in dirs:
        dd = ((th - d + 180.0) % 360.0) - 180.0
        m |= np.abs(dd) < tol
    return m


def fmt(v):
    return repr(float(v)) if v != int(v) else str(int(v))


def main(argv):
    if len(argv) != 4:
        sys.stderr.write(__doc__)
        return 2
    deflect, comp_path, truth_path = argv[1:4]
    with open(truth_path) as f:
        truth = json.load(f)
    cols = truth["grid"]["columns"]
    A = np.array(truth["grid"]["data"], dtype=float)
    col = {c: A[:, i] for i, c in enumerate(cols)}
    n = len(A)
    in_cols = [c for c in cols if c != "dz_mm"]
    # derived channels the model needs
    try:
        with open(comp_path) as f:
            comp_inputs = json.load(f).get("inputs", [])
    except (OSError, ValueError) as exc:
        print(json.dumps({"error": "cannot read %s: %s" % (comp_path, exc)}))
        return 1
    extra = {}
    names = []
    for item in comp_inputs:
        nm = item if isinstance(item, str) else (item.get("name") if isinstance(item, dict) else None)
        if nm:
            names.append(nm)
    for k, nm in enumerate(names):
        if nm in in_cols or ":" not in nm:
            continue
        base, kind = nm.split(":", 1)
        if kind in ("velocity", "acceleration"):
            extra[nm] = np.zeros(n)
        elif kind == "direction":
            extra[nm] = np.where(((np.arange(n) * (3 + k) + k) // 2) % 2 == 0, 1.0, -1.0)
    all_in = in_cols + list(extra)
    lines = [",".join("z_cmd_mm" if c == "z_mm" else c for c in all_in)]
    for i in range(n):
        vals = [col[c][i] for c in in_cols] + [extra[c][i] for c in extra]
        lines.append(",".join(fmt(v) for v in vals))
    proc = subprocess.run([deflect, "compensate", comp_path, "--forward"], input="\n".join(lines) + "\n",
                          capture_output=True, text=True)
    if proc.returncode != 0:
        print(json.dumps({"error": "compensate exited %d" % proc.returncode,
                          "stderr": proc.stderr.strip()[-2000:]}))
        return 1
    out = [ln for ln in proc.stdout.splitlines() if ln.strip() and not ln.startswith("#")]
    hdr = out[0].split(",")
    if "dz_mm" not in hdr or len(out) - 1 != n:
        print(json.dumps({"error": "unexpected compensate output (%d rows, header %s)" % (len(out) - 1, hdr)}))
        return 1
    j = hdr.index("dz_mm")
    dz_comp = np.array([float(ln.split(",")[j]) for ln in out[1:]])

    r0, e = truth["r0_mm"], truth["e_mm"]
    th = np.radians(col["theta_deg"])
    rho = r0 + col["x_mm"]
    Xb = col["T_mm"] + rho * np.cos(th) - e * np.sin(th)
    Yb = rho * np.sin(th) + e * np.cos(th)
    work = theta_in(col["theta_deg"], truth["work_theta"])
    betw = ~work
    dz_true = col["dz_mm"]

    def stats(res):
        M = np.column_stack([np.ones(work.sum()), Xb[work], Yb[work]])
        coef, *_ = np.linalg.lstsq(M, res[work], rcond=None)
        r = res - (coef[0] + coef[1] * Xb + coef[2] * Yb)
        w = r[work]
        b = r[betw]
        return (float(np.sqrt(np.mean(w ** 2))), float(np.max(np.abs(w))),
                float(np.sqrt(np.mean(b ** 2))) if b.size else None,
                float(np.max(np.abs(b))) if b.size else None)

    wr, wm, br, bm = stats(dz_comp - dz_true)
    uwr, uwm, ubr, ubm = stats(-dz_true)
    res = dict(scenario=truth.get("scenario"), seed=truth.get("seed"),
               work_rms_mm=wr, work_max_mm=wm, between_rms_mm=br, between_max_mm=bm,
               uncomp_work_rms_mm=uwr, uncomp_work_max_mm=uwm,
               uncomp_between_rms_mm=ubr, uncomp_between_max_mm=ubm,
               rows_work=int(work.sum()), rows_between=int(betw.sum()),
               supplied_derived=sorted(extra))
    warn = proc.stderr.strip()
    if warn:
        res["compensate_stderr"] = warn[-500:]
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
