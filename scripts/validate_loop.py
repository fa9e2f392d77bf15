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
        return [(k, v, ALSO.get(k, []), "explained", []) for k, v in INDEPENDENT.items()]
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
    ev = os.path.join(SHARED_SIM, "truth_eval.py") if gen == "independent" else os.path.join(BLIND, "truth_eval.py")
    p, _ = run([PY, ev, deflect, comp, truth])
    line = p.stdout.strip().splitlines()[-1] if p.stdout.strip() else "{}"
    try:
        return json.loads(line)
    except json.JSONDecodeError:
        return {"error": line[:200]}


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
    rec["after"] = truth_eval(gen, deflect, comp, truth)
    cb, rb = os.path.join(work, "cb.json"), os.path.join(work, "rb.json")
    p, _ = run([deflect, "fit", log, "--out", cb, "--report", rb, "--quiet", "--no-diagnose"])
    rec["paper"] = truth_eval(gen, deflect, cb, truth) if p.returncode == 0 else {"error": "no-diagnose fit failed"}
    primary = [e["channels"][0] for e in rec["effects"] if e["channels"]]
    rec["found"] = (not expected and not primary) or (bool(expected) and all(c in primary for c in expected))
    rec["wrong"] = [c for c in primary if c not in expected and c not in also]
    return rec


def fmt(v, d=4):
    return "-" if v is None else (f"{v:.{d}f}" if isinstance(v, float) else str(v))


def markdown(recs, title):
    out = [f"## {title}", "",
           "| generator | scenario | seed | effects found (primary channel) | right | paper only: max / rms mm | after: max / rms mm | between max mm | verdict (ratio) | fit s |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in recs:
        if "error" in r:
            out.append(f"| {r['generator']} | {r['scenario']} | {r['seed']} | exit {r['exit']}: {r['error']} | {'yes' if r['expected_verdict']=='refused' else 'no'} | | | | | {r['fit_s']} |")
            continue
        eff = ", ".join(f"{e['name']} ({e['channels'][0] if e['channels'] else '?'})" for e in r["effects"]) or "none"
        a, b = r.get("after", {}), r.get("paper", {})
        out.append(f"| {r['generator']} | {r['scenario']} | {r['seed']} | {eff} | {'yes' if r['found'] and not r['wrong'] else 'no'} | "
                   f"{fmt(b.get('work_max_mm'))} / {fmt(b.get('work_rms_mm'))} | {fmt(a.get('work_max_mm'))} / {fmt(a.get('work_rms_mm'))} | "
                   f"{fmt(a.get('between_max_mm'))} | {r.get('verdict')} ({fmt(r.get('ratio'), 2)}) | {r['fit_s']} |")
    return "\n".join(out) + "\n"


def summary(recs):
    clean = [r for r in recs if r["scenario"] == "clean" and "error" not in r]
    eff = [r for r in recs if r["expected_channels"] and "error" not in r]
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
    o = ap.parse_args()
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
    md = "".join(markdown([r for r in recs if r["generator"] == g], g) + "\n" for g in gens)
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
            if s.get("after_max_worst_mm", 0) > TARGETS["after_worst_mm"]:
                bad.append(f"{g}: worst truth error after {s['after_max_worst_mm']:.4f} mm")
        if bad:
            print("targets missed: " + "; ".join(bad), file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
