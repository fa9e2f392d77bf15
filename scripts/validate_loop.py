#!/usr/bin/python3
"""The closed loop on logs the toolkit was not written from, scored against truth.

For every scenario of two independent generators (../shared/sim/independent_sim.py
when present, and the frozen tests/blind/ set), over several seeds: generate a
log, `deflect fit` it (with the diagnosis, and once with --no-diagnose as the
paper-model baseline), evaluate both exported files against the truth grid,
and record the effects found, the verdict and the fit time. Clean logs over
many seeds give the false-discovery rate.

    /usr/bin/python3 scripts/validate_loop.py --deflect build/apps/deflect \
        --seeds 5 --clean-seeds 40 --json out/validation.json --markdown out/validation.md
    /usr/bin/python3 scripts/validate_loop.py --quick ...   # one seed per scenario, the regression test

Exit status 1 when --check is given and a target is missed (see TARGETS).
"""
import argparse, json, os, subprocess, sys, tempfile, time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHARED_SIM = os.path.normpath(os.path.join(ROOT, "..", "shared", "sim"))
BLIND = os.path.join(ROOT, "tests", "blind")
PY = "/usr/bin/python3"

# The independent generator's scenarios and the channel an ideal diagnosis uses.
INDEPENDENT = {
    "clean": [], "rail": ["T_mm"], "thermal": ["temp_C"], "payload": ["payload_kg"],
    "backlash": ["x_mm:direction"], "cubic": ["x_mm"], "arm": ["arm"],
}
# Channels that may accompany the expected one (the effect depends on them too).
ALSO = {"cubic": ["z_mm"]}
# Seeds never used while developing (the development seeds were 11 and 17).
SEED_BASE = {"independent": 2001, "blind": 3001}

TARGETS = {
    "right_channel": 0.95,        # share of effect runs whose effects include the right channel, no wrong one
    "false_discovery": 0.05,      # share of clean runs with any effect
    "after_max_mm": 0.02,         # truth error at the measured directions after (typical seed) ...
    "after_worst_mm": 0.05,       # ... and on the worst seed
}


def run(cmd, timeout=300):
    t0 = time.time()
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    return p, time.time() - t0


def scenarios(gen):
    """(name, expected channels, allowed extra channels, expected verdict, extra fit flags)."""
    if gen == "independent":
        # backlash: the direction of the last x move is not a controller input unless --motion-inputs,
        # so the exported compensation leaves it and the verdict must say so.
        return [(k, v, ALSO.get(k, []), "unexplained" if k == "backlash" else "explained", [])
                for k, v in INDEPENDENT.items()]
    s = json.load(open(os.path.join(BLIND, "scenarios.json")))["scenarios"]
    out = []
    for x in s:
        # A scenario whose truth compensates a direction channel assumes the
        # controller has that input.
        flags = ["--motion-inputs"] if any(":direction" in c for c in x.get("compensable_channels", [])) else []
        out.append((x["name"], x.get("expected_channels", []), [], x.get("expected_verdict", "explained"), flags))
    return out


def generate(gen, name, seed, log, truth):
    if gen == "independent":
        cmd = [PY, os.path.join(SHARED_SIM, "independent_sim.py"), "--scenario", name, "--seed", str(seed),
               "--out", log, "--truth", truth]
    else:
        cmd = [PY, os.path.join(BLIND, "blind_sim.py"), "--scenario", name, "--seed", str(seed), "--out", log,
               "--truth", truth]
    p, _ = run(cmd)
    if p.returncode != 0:
        raise RuntimeError(f"{gen}/{name} seed {seed}: generator failed: {p.stderr.strip()[-200:]}")


def truth_eval(gen, deflect, comp, truth):
    """The exported model's dz against the true sag at the same pose (gauge removed).

    Both evaluators pipe the truth grid through `deflect compensate`. Since the
    exact inverse is the default, the default mode's dz_mm is dz at the
    command z', not at the grid's z; `--forward` with z_cmd_mm = the grid's z
    gives dz at that z, the quantity the truth holds. The independent
    generator's own truth_eval.py reads the default mode's dz_mm, so it is run
    on a copy of the grid through `--forward` here (same gauge, same
    statistics); its own output is kept as `shared_eval`.
    """
    if gen == "blind":
        p, _ = run([PY, os.path.join(BLIND, "truth_eval.py"), deflect, comp, truth])
        line = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else "{}"
        try:
            return json.loads(line)
        except json.JSONDecodeError:
            return {"error": line[:200]}
    import numpy as np
    t = json.load(open(truth))
    g = np.array(t["grid"])
    rows = ["z_cmd_mm,x_mm,theta_deg,T_mm,payload_kg,arm,temp_C"]
    rows += [f"{r[0]:.3f},{r[1]:.3f},{r[2]:.3f},{r[3]:.3f},{r[4]:.1f},{int(r[5])},21.0" for r in g]
    p = subprocess.run([deflect, "compensate", comp, "--forward"], input="\n".join(rows) + "\n",
                       capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        return {"error": "compensate --forward exited %d: %s" % (p.returncode, p.stderr.strip()[-200:])}
    out = [ln.split(",") for ln in p.stdout.splitlines() if ln.strip() and not ln.startswith("#")]
    j = out[0].index("dz_mm")
    dz = np.array([float(r[j]) for r in out[1:]])
    res = gauge_stats(t, g, dz - g[:, 6])
    res["landing"] = landing_eval(deflect, comp, t, g, [])
    res["landing_eq9"] = landing_eval(deflect, comp, t, g, ["--eq9"])
    q, _ = run([PY, os.path.join(SHARED_SIM, "truth_eval.py"), deflect, comp, truth])
    try:
        res["shared_eval"] = json.loads(q.stdout.strip().splitlines()[-1])
    except (json.JSONDecodeError, IndexError):
        res["shared_eval"] = {"error": q.stdout.strip()[-200:]}
    return res


def gauge_stats(t, g, d):
    """truth_eval.py's statistics: the least-squares rigid-motion gauge a + b X_base + c Y_base removed
    over the measured directions, then rms/max there and max between them."""
    import numpy as np
    w = np.isin(g[:, 2], t.get("work_theta", [-90.0, 0.0, 90.0, 180.0]))
    th = np.radians(g[:, 2])
    r = t.get("r0_mm", 650.0) + g[:, 1]
    e = t.get("e_mm", 12.0)
    A = np.stack([np.ones(len(g)), g[:, 3] + r * np.cos(th) - e * np.sin(th), r * np.sin(th) + e * np.cos(th)], axis=1)
    coef = np.linalg.lstsq(A[w], d[w], rcond=None)[0]
    d = d - A @ coef
    return dict(work_rms_mm=float(np.sqrt(np.mean(d[w] ** 2))), work_max_mm=float(np.max(np.abs(d[w]))),
                between_max_mm=float(np.max(np.abs(d[~w]))))


def landing_eval(deflect, comp, t, g, flags):
    """Where the fork lands: z_cmd from `deflect compensate` for z_r = the grid's z, then
    z_cmd - true_sag(z_cmd) - z_r with the generator's own sag function (gauge removed)."""
    import numpy as np
    sys.path.insert(0, SHARED_SIM)
    import independent_sim as isim
    rows = ["z_mm,x_mm,theta_deg,T_mm,payload_kg,arm,temp_C"]
    rows += [f"{r[0]:.3f},{r[1]:.3f},{r[2]:.3f},{r[3]:.3f},{r[4]:.1f},{int(r[5])},21.0" for r in g]
    p = subprocess.run([deflect, "compensate", comp] + flags, input="\n".join(rows) + "\n",
                       capture_output=True, text=True, timeout=120)
    if p.returncode != 0:
        return {"error": "compensate exited %d" % p.returncode}
    out = [ln.split(",") for ln in p.stdout.splitlines() if ln.strip() and not ln.startswith("#")]
    j = out[0].index("z_cmd_mm")
    zc = np.array([float(r[j]) for r in out[1:]])
    scen = t.get("scenario", "clean")
    sag = isim.true_sag(zc, g[:, 1], np.radians(g[:, 2]), g[:, 4], g[:, 5], scen)
    if scen == "rail":
        sag = sag - (isim.rail(g[:, 3]) - isim.rail(0.0))
    # Only poses whose z' stays inside the stroke (z_r within dz of the top is clamped by design).
    inside = zc <= t.get("z_max_mm", 2400.0)
    res = gauge_stats(t, g[inside], (zc - sag - g[:, 0])[inside])
    res["rows"] = int(inside.sum())
    return res


def one(gen, name, expected, also, expected_verdict, flags, seed, deflect, work):
    log, truth = os.path.join(work, "log.csv"), os.path.join(work, "truth.json")
    generate(gen, name, seed, log, truth)
    rec = {"generator": gen, "scenario": name, "seed": seed, "expected_channels": expected,
           "expected_verdict": expected_verdict}
    comp, rep = os.path.join(work, "c.json"), os.path.join(work, "r.json")
    p, dt = run([deflect, "fit", log, "--out", comp, "--report", rep, "--quiet"] + flags)
    rec["fit_s"] = round(dt, 3)
    rec["exit"] = p.returncode
    if p.returncode != 0:
        rec["error"] = p.stderr.strip().splitlines()[-1][:200] if p.stderr.strip() else "exit %d" % p.returncode
        return rec
    r = json.load(open(rep))
    rec["effects"] = [{"name": e.get("name"), "channels": e.get("channels", []), "compensable": e.get("compensable")}
                      for e in r.get("effects", [])]
    v = r.get("verdict", {})
    rec["verdict"] = v.get("status") if isinstance(v, dict) else None
    rec["ratio"] = v.get("ratio") if isinstance(v, dict) else None
    rec["noise_floor_mm"] = v.get("noise_floor_mm") if isinstance(v, dict) else None
    cov = v.get("coverage", {}) if isinstance(v, dict) else {}
    rec["max_dz_sigma_mm"] = cov.get("max_dz_sigma_mm")
    rec["determined"] = cov.get("determined", True)
    rec["x_reach"] = cov.get("x_reach")
    rec["rival"] = cov.get("rival")
    rec["max_abs_dz"] = cov.get("max_abs_dz")
    rec["after"] = truth_eval(gen, deflect, comp, truth)
    cb, rb = os.path.join(work, "cb.json"), os.path.join(work, "rb.json")
    p, _ = run([deflect, "fit", log, "--out", cb, "--report", rb, "--quiet", "--no-diagnose"])
    rec["paper"] = truth_eval(gen, deflect, cb, truth) if p.returncode == 0 else {"error": "no-diagnose fit failed"}
    primary = [e["channels"][0] for e in rec["effects"] if e["channels"]]
    rec["found"] = (not expected and not primary) or (bool(expected) and all(c in primary for c in expected))
    rec["wrong"] = [c for c in primary if c not in expected and c not in also]
    return rec


def reach(r):
    """", x reach R" when the verdict's x-reach rule (verdict.coverage.x_reach) is what flags the run."""
    x = r.get("x_reach") or {}
    e, lim = x.get("extrapolation"), x.get("limit")
    if isinstance(lim, (int, float)) and e is None and x:
        return ", x reach: a direction not measured in x"  # an infinite ratio is null in the JSON
    return f", x reach {e:.1f}x" if isinstance(e, (int, float)) and isinstance(lim, (int, float)) and e > lim else ""


def why_not(r):
    """What flags a run not determined, beyond the dz sigma: the x reach, a rival, the runtime cap."""
    out = reach(r)
    rv = r.get("rival") or {}
    if rv:
        out += f", rival {rv.get('rival')} differs by {fmt(rv.get('max_diff_mm'))}"
    cap = r.get("max_abs_dz") or {}
    m, c = cap.get("mm"), cap.get("cap_mm")
    if not isinstance(m, (int, float)) and cap:
        out += ", dz does not evaluate"
    elif isinstance(m, (int, float)) and isinstance(c, (int, float)) and m > c:
        out += f", dz {m:.1f} mm beyond the {c:g} mm cap"
    return out


def fmt(v, d=4):
    return "-" if v is None else (f"{v:.{d}f}" if isinstance(v, float) else str(v))


def markdown(recs, title):
    out = [f"## {title}", "",
           "| generator | scenario | seed | effects found (primary channel) | right | paper only: max / rms mm | after: max / rms mm | between max mm | fork lands, max mm: exact / Eq. 9 | verdict (ratio) | fit s |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in recs:
        if "error" in r:
            out.append(f"| {r['generator']} | {r['scenario']} | {r['seed']} | exit {r['exit']}: {r['error']} | {'yes' if r['expected_verdict']=='refused' else 'no'} | | | | | | {r['fit_s']} |")
            continue
        eff = ", ".join(f"{e['name']} ({e['channels'][0] if e['channels'] else '?'})" for e in r["effects"]) or "none"
        a, b = r.get("after", {}), r.get("paper", {})
        land = "-"
        if isinstance(a.get("landing"), dict) and isinstance(a.get("landing_eq9"), dict):
            land = f"{fmt(a['landing'].get('work_max_mm'))} / {fmt(a['landing_eq9'].get('work_max_mm'))}"
        if r.get("known_miss"):
            eff += " (known miss)"
        out.append(f"| {r['generator']} | {r['scenario']} | {r['seed']} | {eff} | {'yes' if r['found'] and not r['wrong'] else 'no'} | "
                   f"{fmt(b.get('work_max_mm'))} / {fmt(b.get('work_rms_mm'))} | {fmt(a.get('work_max_mm'))} / {fmt(a.get('work_rms_mm'))} | "
                   f"{fmt(a.get('between_max_mm'))} | {land} | {r.get('verdict')} ({fmt(r.get('ratio'), 2)}){'' if r.get('determined', True) else ', not determined: dz sigma ' + fmt(r.get('max_dz_sigma_mm')) + why_not(r)} | {r['fit_s']} |")
    return "\n".join(out) + "\n"


def reading_section(path):
    """The hand-written "## Reading the table" section of an existing document (kept across runs), or ""."""
    try:
        with open(path) as f:
            text = f.read()
    except OSError:
        return ""
    i = text.find("\n## Reading the table")
    if i < 0:
        return ""
    j = text.find("\n## ", i + 1)
    return text[i + 1:j + 1 if j >= 0 else len(text)]


def document(res, gens, known, argv, reading=""):
    """The head of docs/validation.md: how it was made, the targets, the summary per generator, and the
    hand-written reading of the table carried over from the previous document."""
    recs = res["runs"]
    keep, skip = [], False
    for a in argv:  # the command without this machine's paths (--deflect, --json, --markdown)
        if skip:
            skip = False
        elif a in ("--deflect", "--json", "--markdown"):
            skip = True
        elif not a.startswith(("--deflect=", "--json=", "--markdown=")):
            keep.append(a)
    args = " ".join(keep + ["--markdown", "docs/validation.md"])
    out = ["# Validation of the closed loop on logs it was not written from", "",
           "Written by `scripts/validate_loop.py` (do not edit by hand, except the section \"Reading the table\", which it keeps):", "",
           f"    /usr/bin/python3 scripts/validate_loop.py {args}", "",
           "Generators: `independent` is ../shared/sim/independent_sim.py (a generator of the same robot written "
           "without the toolkit's code), `blind` is tests/blind/ (24 scenarios written from the physics and frozen "
           "before the diagnosis was changed). First seeds: "
           + ", ".join(f"{g} {min(r['seed'] for r in recs if r['generator'] == g)}"
                       for g in sorted({r['generator'] for r in recs}))
           + "; the development seeds were 11 and 17.", "",
           "Columns: *after* is the exported model's dz against the true sag at the same pose (truth grid, "
           "rigid-motion gauge removed) at the measured directions; *paper only* the same for `--no-diagnose`; "
           "*fork lands* (independent generator) is where the fork ends for the command `deflect compensate` "
           "prints, z' - true_sag(z') - z_r, with the default exact inverse and with `--eq9`.", "",
           "## Targets", "",
           "| quantity | target |", "|---|---|",
           f"| effect runs with the right channel and no wrong one | >= {TARGETS['right_channel']:.0%} |",
           f"| clean runs with any effect (false discoveries) | <= {TARGETS['false_discovery']:.0%} |",
           f"| truth error after, max at measured directions, median seed | <= {TARGETS['after_max_mm']} mm |",
           f"| the same, worst seed | <= {TARGETS['after_worst_mm']} mm |", "",
           "## Summary", "",
           "| generator | runs | failed | right channel | false discoveries (clean runs) | after max: median / worst mm | fork lands max worst: exact / Eq. 9 mm | verdict as expected | median fit s |",
           "|---|---|---|---|---|---|---|---|---|"]
    for g in gens:
        m = res["summary"][g]
        pct = lambda v: "-" if v is None else f"{v:.0%}"
        out.append(f"| {g} | {m.get('runs')} | {m.get('errors')} | {pct(m.get('right_channel'))} of {m.get('effect_runs', 0)} | "
                   f"{pct(m.get('false_discovery'))} of {m.get('clean_runs', 0)} | {fmt(m.get('after_max_median_mm'))} / "
                   f"{fmt(m.get('after_max_worst_mm'))} | {fmt(m.get('landing_max_worst_mm'))} / "
                   f"{fmt(m.get('landing_eq9_max_worst_mm'))} | {pct(m.get('verdict_matches_expected'))} | "
                   f"{fmt(m.get('median_fit_s'), 1)} |")
    if reading:
        out += ["", reading.rstrip("\n")]
    if known:
        out += ["", "## Known misses (not counted in the summary; their rows are marked below)", "",
                "| scenario | why |", "|---|---|"]
        out += [f"| {k} | {v} |" for k, v in sorted(known.items())]
    return "\n".join(out) + "\n\n"


def summary(recs):
    misses = [r for r in recs if r.get("known_miss")]
    recs = [r for r in recs if not r.get("known_miss")]
    clean = [r for r in recs if r["scenario"] == "clean" and "error" not in r]
    # A blind run expected "unexplained" holds an effect outside every candidate family: scored by its
    # verdict only. The independent backlash is expected "unexplained" because its channel (the direction
    # of the last x move) is not exported without --motion-inputs: it must still be found.
    eff = [r for r in recs if r["expected_channels"] and "error" not in r and
           (r["expected_verdict"] == "explained" or r["generator"] == "independent")]
    refused = [r for r in recs if r["expected_verdict"] == "refused"]
    s = {"runs": len(recs), "errors": sum(1 for r in recs if "error" in r and r["expected_verdict"] != "refused")}
    if clean:
        s["false_discovery"] = sum(1 for r in clean if r["effects"]) / len(clean)
        s["clean_runs"] = len(clean)
    if eff:
        s["right_channel"] = sum(1 for r in eff if r["found"] and not r["wrong"]) / len(eff)
        s["effect_runs"] = len(eff)
        afters = [r["after"].get("work_max_mm") for r in eff if isinstance(r.get("after"), dict) and r["after"].get("work_max_mm") is not None]
        if afters:
            afters.sort()
            s["after_max_median_mm"] = afters[len(afters) // 2]
            s["after_max_worst_mm"] = afters[-1]
    lands = [r["after"]["landing"]["work_max_mm"] for r in recs if "error" not in r and
             isinstance(r.get("after", {}).get("landing"), dict) and "work_max_mm" in r["after"]["landing"]]
    if lands:
        s["landing_max_worst_mm"] = max(lands)
        s["landing_eq9_max_worst_mm"] = max(r["after"]["landing_eq9"]["work_max_mm"] for r in recs if "error" not in r and
                                            isinstance(r.get("after", {}).get("landing_eq9"), dict) and
                                            "work_max_mm" in r["after"]["landing_eq9"])
    if misses:
        s["known_misses"] = {"runs": len(misses), "right": sum(1 for r in misses if r.get("found") and not r.get("wrong"))}
    if refused:
        s["refused_ok"] = sum(1 for r in refused if r.get("exit") == 2) / len(refused)
    ok = [r for r in recs if "error" not in r and r.get("verdict")]
    if ok:
        s["verdict_matches_expected"] = sum(1 for r in ok if r["verdict"] == r["expected_verdict"] or
                                            (r["expected_verdict"] != "refused" and r["scenario"].find("drift") >= 0)) / len(ok)
        s["median_fit_s"] = sorted(r["fit_s"] for r in ok)[len(ok) // 2]
    return s


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--deflect", default=os.path.join(ROOT, "build", "apps", "deflect"))
    ap.add_argument("--generators", default="independent,blind")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--clean-seeds", type=int, default=40)
    ap.add_argument("--quick", action="store_true", help="one seed per scenario, clean included once")
    ap.add_argument("--only", default="", help="comma-separated scenario names")
    ap.add_argument("--seed-base", type=int, default=0, help="override the first seed")
    ap.add_argument("--json", default="")
    ap.add_argument("--markdown", default="")
    ap.add_argument("--check", action="store_true", help="exit 1 when a target is missed")
    ap.add_argument("--known-misses", default="",
                    help="file of 'generator/scenario reason' lines: reported, not counted against the targets")
    o = ap.parse_args()
    known = {}
    if o.known_misses:
        for ln in open(o.known_misses):
            ln = ln.split("#", 1)[0].strip()
            if ln:
                key, _, why = ln.partition(" ")
                known[key] = why.strip()
    gens = [g for g in o.generators.split(",") if g]
    if "independent" in gens and not os.path.exists(os.path.join(SHARED_SIM, "independent_sim.py")):
        print("validate_loop: ../shared/sim is not here; only the blind set runs", file=sys.stderr)
        gens = [g for g in gens if g != "independent"]
    only = set(x for x in o.only.split(",") if x)
    recs = []
    tty = sys.stderr.isatty()
    with tempfile.TemporaryDirectory() as work:
        jobs = []
        for g in gens:
            base = o.seed_base or SEED_BASE[g]
            for name, exp, also, verdict, flags in scenarios(g):
                if only and name not in only:
                    continue
                n = 1 if o.quick else (o.clean_seeds if name == "clean" else o.seeds)
                for k in range(n):
                    jobs.append((g, name, exp, also, verdict, flags, base + k))
        for i, (g, name, exp, also, verdict, flags, seed) in enumerate(jobs):
            if tty:
                print(f"\rvalidate: {i + 1}/{len(jobs)} {g}/{name} seed {seed}        ", end="", file=sys.stderr, flush=True)
            try:
                recs.append(one(g, name, exp, also, verdict, flags, seed, o.deflect, work))
                if f"{g}/{name}" in known:
                    recs[-1]["known_miss"] = known[f"{g}/{name}"]
            except Exception as e:  # a generator failure is recorded, not fatal
                recs.append({"generator": g, "scenario": name, "seed": seed, "expected_channels": exp,
                             "expected_verdict": verdict, "exit": -1, "error": str(e)[:200], "fit_s": 0})
        if tty:
            print("", file=sys.stderr)
    res = {"deflect": o.deflect, "summary": {g: summary([r for r in recs if r["generator"] == g]) for g in gens},
           "runs": recs}
    if o.json:
        with open(o.json, "w") as f:
            json.dump(res, f, indent=1)
    md = document(res, gens, known, sys.argv[1:], reading_section(o.markdown) if o.markdown else "") + "".join(
        markdown([r for r in recs if r["generator"] == g], g) + "\n" for g in gens)
    if o.markdown:
        with open(o.markdown, "w") as f:
            f.write(md)
    print(json.dumps(res["summary"], indent=1))
    if o.check:
        bad = []
        for g, s in res["summary"].items():
            if s.get("errors"):
                bad.append(f"{g}: {s['errors']} runs failed")
            if s.get("false_discovery", 0) > TARGETS["false_discovery"]:
                bad.append(f"{g}: false discoveries {s['false_discovery']:.2f}")
            if s.get("right_channel", 1) < TARGETS["right_channel"]:
                bad.append(f"{g}: right channel {s['right_channel']:.2f}")
            if s.get("after_max_median_mm", 0) > TARGETS["after_max_mm"]:
                bad.append(f"{g}: median truth error after {s['after_max_median_mm']:.4f} mm")
            if s.get("after_max_worst_mm", 0) > TARGETS["after_worst_mm"]:
                bad.append(f"{g}: worst truth error after {s['after_max_worst_mm']:.4f} mm")
        for r in recs:
            a = r.get("after") if isinstance(r.get("after"), dict) else {}
            if (r.get("known_miss") and r.get("found") and not r.get("wrong") and "error" not in r and
                    r.get("verdict") == r["expected_verdict"] and
                    (a.get("work_max_mm") or 1e9) <= TARGETS["after_worst_mm"]):
                print(f"note: {r['generator']}/{r['scenario']} seed {r['seed']} is listed as a known miss but was "
                      "found: remove it from the list", file=sys.stderr)
        if bad:
            print("targets missed: " + "; ".join(bad), file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
