#!/usr/bin/env python3
"""Every numeric scene parameter at each end of its declared range, one at a time (docs/stability.md,
"Every parameter at the ends of its range").

For three short base scenes (the Kato A preview to 0.15 s, the 2-D dam break at 2 dx to 0.04 s, the snow cube
at rest to 0.02 s) each scalar number or integer of `snowsph params` whose range is finite is set to its lower
and to its upper end (an open end: the end nudged inside), the scene checked, and, if accepted and at most
300,000 particles, run on 2 threads with a 30-s wall cap. One line per case: check exit code and message, or
the run's exit code, status, and whether summary.json holds a NaN or an infinity.

  python3 docs/param_extremes.py --exe build/service/snowsph --work /tmp/extremes > extremes.txt

About 290 cases, 15-25 minutes on the project's 2-vCPU machine. A line with rc other than 0, 1 or 2, TIMEOUT,
nosummary or NAN is a defect.
"""
import argparse, copy, json, os, re, shutil, subprocess

ap = argparse.ArgumentParser()
ap.add_argument("--exe", default="build/service/snowsph")
ap.add_argument("--scenes", default=os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes"))
ap.add_argument("--work", default="/tmp/snowsph-extremes")
ap.add_argument("--only", help="one base: kato, dam2d or cube")
a = ap.parse_args()
os.makedirs(a.work, exist_ok=True)

params = []
for row in subprocess.run([a.exe, "params"], capture_output=True, text=True, check=True).stdout.splitlines()[2:]:
    c = [x.strip() for x in row.split("|")[1:-1]]
    key, typ, rng = c[0].strip("`"), c[1], c[4]
    m = re.match(r"([\[\(])([^,]+), ([^\]\)]+)([\]\)])", rng)
    if typ in ("number", "integer") and "*" not in key and m:
        params.append((key, typ, m.group(1) == "[", float(m.group(2)), float(m.group(3)), m.group(4) == "]"))

def scene(name):
    with open(os.path.join(a.scenes, name)) as f:
        return json.load(f)

kato = scene("kato-a-preview.json"); kato["end_time"] = 0.15
kato["output"]["frame_interval"] = 0; kato["error_estimate"] = False
dam = scene("dambreak-2d.json"); dam["end_time"] = 0.04; dam["resolution"]["dx"] *= 2
dam["output"]["frame_interval"] = 0
cube = scene("snow-cube-rest-3d.json"); cube["end_time"] = 0.02
bases = {"kato": kato, "dam2d": dam, "cube": cube}

def put(doc, key, value):
    parts = key.strip("/").split("/")
    for p in parts[:-1]:
        if not isinstance(doc.get(p), dict):
            doc[p] = {}
        doc = doc[p]
    doc[parts[-1]] = value

for bname, base in bases.items():
    if a.only and bname != a.only:
        continue
    for key, typ, lo_in, lo, hi, hi_in in params:
        if key.startswith("/flume") and bname != "kato":
            continue
        if key.startswith("/metrics") and bname == "kato":
            continue
        nudge = 1 if typ == "integer" else max(abs(lo) * 1e-6, 1e-9)
        for tag, v in (("lo", lo if lo_in else lo + nudge), ("hi", hi)):
            v = int(v) if typ == "integer" else v
            doc = copy.deepcopy(base)
            put(doc, key, v)
            if key != "/limits/max_wall_seconds":
                put(doc, "/limits/max_wall_seconds", 30)
            path = os.path.join(a.work, "scene.json")
            with open(path, "w") as f:
                json.dump(doc, f)
            head = f"{bname} {key} {tag} {v}"
            ck = subprocess.run([a.exe, "check", path], capture_output=True, text=True, timeout=120)
            text = (ck.stdout + ck.stderr).strip().replace("\n", " ")
            if ck.returncode != 0:
                print(head, "CHECK rc", ck.returncode, text[:300], flush=True)
                continue
            m = re.search(r"(\d+) fluid and (\d+) boundary", text)
            n = int(m.group(1)) + int(m.group(2)) if m else -1
            if not 0 <= n <= 300000:
                print(head, "SKIP particles", n, flush=True)
                continue
            out = os.path.join(a.work, "out")
            shutil.rmtree(out, ignore_errors=True)
            try:
                r = subprocess.run([a.exe, "run", path, "--out", out, "--threads", "2", "--no-frames"],
                                   capture_output=True, text=True, timeout=90)
                rc, last = r.returncode, ((r.stdout + r.stderr).strip().splitlines() or [""])[-1]
            except subprocess.TimeoutExpired:
                rc, last = "TIMEOUT", ""
            status, nan = "nosummary", ""
            summary = os.path.join(out, "summary.json")
            if os.path.exists(summary):
                with open(summary) as f:
                    t = f.read()
                nan = "NAN" if re.search(r"\bnan\b|\binf|NaN|Infinity", t) else ""
                status = json.loads(t).get("status", "?")
            print(head, "particles", n, "rc", rc, status, nan, last[:200], flush=True)
