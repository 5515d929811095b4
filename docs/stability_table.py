#!/usr/bin/env python3
"""The stability sweep's table (docs/stability.md) from a study folder, and a fallback runner.

    python3 docs/stability_table.py table DIR            # DIR from `snowsph study scenes/studies/stability.json --out DIR`
    python3 docs/stability_table.py run STUDY.json DIR --exe build/service/snowsph [--only CASE ...]

`run` does what `snowsph study` does for this file (one `snowsph run --threads 1 --no-frames` child per case
and ladder value, in DIR/runs/<case>/<value>/, killed 60 s after its own wall cap), for machines where the
study command is not built; it writes DIR/study.json with the same "runs" fields the table reads. Outcomes:
completed, unstable, limit_reached, cancelled (from summary.json), rejected (exit 2), crashed (signal or no
summary), hang-killed.
"""
import json
import os
import subprocess
import sys
import time


def set_pointer(doc, ptr, value):
    parts = [p.replace("~1", "/").replace("~0", "~") for p in ptr.split("/")[1:]]
    node = doc
    for k in parts[:-1]:
        if isinstance(node, list):
            node = node[int(k)]
        else:
            node = node.setdefault(k, {})
    last = parts[-1]
    if isinstance(node, list):
        i = int(last)
        node[i:i + 1] = [value]
    else:
        node[last] = value


def label(v):
    if v is None:
        return "run"
    s = ("%.6g" % v) if isinstance(v, (int, float)) else str(v)
    return "".join(c if c.isalnum() or c in ".-_" else "_" for c in s)[:40]


def run(study_file, out, exe, only):
    study = json.load(open(study_file))
    base = os.path.dirname(os.path.abspath(study_file))
    rows = []
    for case in study["cases"]:
        if only and case["name"] not in only:
            continue
        lad = case.get("ladder")
        values = lad["values"] if lad else [None]
        lim = dict(study.get("limits", {}))
        lim.update(case.get("limits", {}))
        for v in values:
            doc = json.load(open(os.path.join(base, case["scene"])))
            for k, x in case.get("set", {}).items():
                set_pointer(doc, k, x)
            if lad:
                set_pointer(doc, lad["key"], v)
            if "max_wall_seconds" in lim:
                set_pointer(doc, "/limits/max_wall_seconds", lim["max_wall_seconds"])
            if "max_steps" in lim:
                set_pointer(doc, "/limits/max_steps", lim["max_steps"])
            d = os.path.join(out, "runs", case["name"], label(v))
            os.makedirs(d, exist_ok=True)
            for f in ("summary.json", "series.csv"):
                if os.path.exists(os.path.join(d, f)):
                    os.remove(os.path.join(d, f))
            json.dump(doc, open(os.path.join(d, "scene.json"), "w"), indent=1)
            kill = lim.get("kill_after_seconds", lim.get("max_wall_seconds", 3600) + 60)
            t0 = time.time()
            with open(os.path.join(d, "run.log"), "w") as log:
                p = subprocess.Popen([exe, "run", os.path.join(d, "scene.json"), "--out", d, "--threads", "1",
                                      "--no-frames"], stdout=log, stderr=subprocess.STDOUT)
                try:
                    rc = p.wait(timeout=kill)
                    killed = False
                except subprocess.TimeoutExpired:
                    p.kill()
                    rc = p.wait()
                    killed = True
            wall = time.time() - t0
            logtext = open(os.path.join(d, "run.log")).read().strip().replace("\n", " ")
            summ = os.path.join(d, "summary.json")
            if killed:
                outcome, msg = "hang-killed", "killed after %.0f s" % kill
            elif rc < 0:
                outcome, msg = "crashed", "signal %d; log: %s" % (-rc, logtext[-300:])
            elif rc == 2:
                outcome, msg = "rejected", logtext[-600:]
            elif not os.path.exists(summ):
                outcome, msg = "crashed", "exit %d without summary.json" % rc
            else:
                s = json.load(open(summ))
                outcome = s.get("status", "crashed")
                msg = (s.get("diagnostic") or {}).get("message", "")
            rows.append({"case": case["name"], "ladder_key": lad["key"] if lad else "", "ladder_value": v,
                         "outcome": outcome, "message": msg, "wall_seconds": wall, "exit_code": rc,
                         "dir": os.path.relpath(d, out)})
            print("%-20s %-10s %-14s %7.1f s  %s" % (case["name"], label(v), outcome, wall, msg[:100]), flush=True)
            json.dump({"format": "snowsph-study", "study": study["name"], "runs": rows},
                      open(os.path.join(out, "study.json"), "w"), indent=1)


def g(d, *keys, default=None):
    for k in keys:
        if not isinstance(d, dict) or k not in d or d[k] is None:
            return default
        d = d[k]
    return d


def table(out):
    st = json.load(open(os.path.join(out, "study.json")))
    print("| case | value | outcome | steps | simulated (s) | wall (s) | dt limit: courant / force / viscous (steps) "
          "| dt min … mean (s) | CG it. mean / max (Picard max) | max Mach | ρ/ρ0 min … max | E growth max / scale (J) | lost "
          "| warnings | diagnostic or reason |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in st["runs"]:
        d = os.path.join(out, r["dir"])
        s = {}
        if os.path.exists(os.path.join(d, "summary.json")):
            s = json.load(open(os.path.join(d, "summary.json")))
        val = "" if r.get("ladder_value") is None else json.dumps(r["ladder_value"])
        steps = g(s, "steps")
        gov = g(s, "time_step", "governed_by") or {}
        vs = g(s, "solver", "viscous_solve")
        cg = ("%.1f / %d (%d)" % (vs["cg_iterations_mean"], vs["cg_iterations_max"], vs["picard_passes_max"])
              if vs else "–")
        warn = ", ".join("%s %.3g at %.3g s (worst %.3g)" % (w["quantity"], w["value"], w["time_s"], w["worst_value"])
                         for w in s.get("warnings", []))
        stab = s.get("stability") or {}
        mass = s.get("mass") or {}
        lost = ("%.1f %%" % (100 * mass["lost_kg"] / mass["initial_kg"])
                if mass.get("initial_kg") else "–")
        msg = r.get("message", "")
        if r["outcome"] == "rejected":
            # The validation message: the lines after "problem(s):".
            msg = msg.split("problem(s):")[-1].strip()
        msg = msg.replace("|", "/")[:300]
        run_wall = g(s, "wall_seconds")
        cells = [r["case"], val, "**%s**" % r["outcome"],
                 "" if steps is None else str(steps),
                 "" if g(s, "simulated_time_s") is None else "%.3f" % s["simulated_time_s"],
                 "%.1f" % (run_wall if run_wall is not None else r["wall_seconds"]),
                 ("%d / %d / %d" % (gov.get("courant", 0), gov.get("force", 0), gov.get("viscous", 0))) if gov else "–",
                 ("%.2e … %.2e" % (s["time_step"]["min_s"], s["time_step"]["mean_s"])) if steps else "–",
                 cg,
                 ("%.3f" % stab["max_mach"]) if stab else "–",
                 ("%.3f … %.3f" % (stab["density_ratio_min"], stab["density_ratio_max"])) if stab else "–",
                 ("%.2g / %.3g" % (stab["max_energy_growth_J"], stab["energy_scale_J"])) if stab else "–",
                 lost if s else "–", warn or ("none" if s else "–"), msg]
        print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    a = sys.argv[1:]
    if len(a) >= 2 and a[0] == "table":
        table(a[1])
    elif len(a) >= 3 and a[0] == "run":
        exe = a[a.index("--exe") + 1] if "--exe" in a else "build/service/snowsph"
        only = a[a.index("--only") + 1:] if "--only" in a else []
        run(a[1], a[2], exe, only)
    else:
        sys.exit(__doc__)
