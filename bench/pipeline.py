#!/usr/bin/env python3
"""End-to-end speed and memory of the magcal CLI, with ratios measured in the same run.

Run through scripts/bench_pipeline.sh (builds the binaries, makes the python venv):
    scripts/bench_pipeline.sh [--sizes 100000,1000000] [--repeat N] [--field-points N]

For each log size (samples) it generates a log with `magcal simulate` (scenario
dangling, 100 Hz, quaternion attitude columns, fixed position), then times on
that same file:
  - parse floor: bench_parse_only (one LogReader pass: split, parse, validate);
  - magcal calibrate --fit diagonal (the paper's model), the same with
    --no-reader-thread (one thread), and --fit auto;
  - magcal heading with the params just written;
  - bench/python/calibrate_numpy.py (pandas + numpy, same diagonal method, ONE
    model field value for the whole log, taken from `magcal field` at the log's
    point: the benchmark logs are simulated at a fixed point, where magcal's
    field cache also evaluates the model once).
Then `magcal field --input` on N points against GeographicLib's MagneticField
on the same points (checks that every printed number is identical).

Every figure is one child process: wall time (best of --repeat), CPU time
(user + sys, os.wait4's rusage) and peak RSS (/usr/bin/time -f %M). MB/s = log size / wall time.
Prints a markdown table and the ratios. The machine is shared: read CPU time
when wall time looks inflated.
"""
import argparse
import json
import math
import os
import random
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


TIME = "/usr/bin/time" if os.access("/usr/bin/time", os.X_OK) else None
RSS_FILE = None


def run(cmd, stdout=subprocess.DEVNULL, check=True):
    """Runs cmd; returns (wall_s, cpu_s, peak_rss_MiB, returncode).

    Peak RSS comes from /usr/bin/time -f %M when present: os.wait4's ru_maxrss
    of a child forked from python includes python's own RSS from before the
    exec (Linux keeps the pre-exec high-water mark), about 15 MiB."""
    full = cmd
    if TIME:
        full = [TIME, "-f", "%M", "-o", RSS_FILE] + cmd
    t0 = time.perf_counter()
    p = subprocess.Popen(full, stdout=stdout, stderr=subprocess.PIPE)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.perf_counter() - t0
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    code = os.waitstatus_to_exitcode(status)
    if check and code != 0:
        sys.exit(f"bench: {' '.join(cmd)} failed ({code}):\n{err}")
    rss = ru.ru_maxrss / 1024.0
    if TIME:
        with open(RSS_FILE) as f:
            rss = float(f.read().strip().splitlines()[-1]) / 1024.0
    return wall, ru.ru_utime + ru.ru_stime, rss, code


def best(cmd, repeat, **kw):
    """The run with the smallest wall time of `repeat`; peak RSS is the max."""
    runs = [run(cmd, **kw) for _ in range(repeat)]
    w = min(runs, key=lambda r: r[0])
    return w[0], w[1], max(r[2] for r in runs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--build", default=os.path.join(ROOT, "build"))
    ap.add_argument("--python", default=None, help="python with pandas+numpy (default: BUILD/pyvenv/bin/python)")
    ap.add_argument("--sizes", default="100000,1000000", help="log sizes in samples")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--field-points", type=int, default=1000000)
    ap.add_argument("--jobs", type=int, default=2, help="also time calibrate --jobs N on 4 copies of the smallest log "
                    "(0: skip)")
    ap.add_argument("--tmp", default=os.environ.get("TMPDIR", "/tmp"))
    ap.add_argument("--keep", action="store_true", help="keep the generated files")
    a = ap.parse_args()

    magcal = os.path.join(a.build, "bin", "magcal")
    parse_only = os.path.join(a.build, "bench", "bench_parse_only")
    for b in (magcal, parse_only):
        if not os.access(b, os.X_OK):
            sys.exit(f"bench: {b} not built (scripts/bench_pipeline.sh builds it)")
    py = a.python or os.path.join(a.build, "pyvenv", "bin", "python")
    numpy_script = os.path.join(HERE, "python", "calibrate_numpy.py")
    have_numpy = os.access(py, os.X_OK) and subprocess.run(
        [py, "-c", "import numpy, pandas"], stderr=subprocess.DEVNULL).returncode == 0
    if not have_numpy:
        print(f"bench: no pandas+numpy at {py}: skipping the python rows "
              "(scripts/bench_pipeline.sh makes the venv with pip)", file=sys.stderr)
    model_dir = os.path.join(ROOT, "data", "magnetic")
    work = os.path.join(a.tmp, f"magcal_pipeline_{os.getpid()}")
    os.makedirs(work, exist_ok=True)
    global RSS_FILE
    RSS_FILE = os.path.join(work, "rss.txt")

    lat, lon, alt, date, rate = 51.08, -114.13, 1100.0, "2026-06-01", 100.0
    fj = subprocess.run([magcal, "field", "--lat", str(lat), "--lon", str(lon), "--alt", str(alt), "--date", date,
                         "--format", "json"], capture_output=True, text=True, check=True)
    f = json.loads(fj.stdout)
    field_uT = f"{f['north_nT'] * 1e-3:.6f},{f['east_nT'] * 1e-3:.6f},{f['down_nT'] * 1e-3:.6f}"

    rows = []  # (size, what, wall, cpu, rss, mb)
    ratios = []
    rss = {}
    checks = []
    splits = {}
    for n in [int(s) for s in a.sizes.split(",")]:
        log = os.path.join(work, f"log_{n}.csv")
        run([magcal, "simulate", "--scenario", "dangling", "--rate-hz", str(rate), "--duration-s", str(n / rate),
             "--attitude-columns", "quaternion", "--lat", str(lat), "--lon", str(lon), "--alt", str(alt),
             "--date", date, "-o", log])
        mb = os.path.getsize(log) / 1e6
        params = os.path.join(work, f"params_{n}.json")
        r = {}
        r["parse"] = best([parse_only, log], a.repeat)
        r["calibrate"] = best([magcal, "calibrate", log, "--fit", "diagonal", "-o", params], a.repeat)
        r["calibrate_1t"] = best([magcal, "calibrate", log, "--fit", "diagonal", "-o", params + ".1t",
                                  "--no-reader-thread"], a.repeat)
        r["calibrate_auto"] = best([magcal, "calibrate", log, "-o", params + ".auto"], a.repeat)
        r["heading"] = best([magcal, "heading", log, "--params", params, "-o", os.path.join(work, f"trace_{n}.csv")],
                            a.repeat)
        if have_numpy:
            npout = os.path.join(work, f"numpy_{n}.json")
            r["numpy"] = best([py, numpy_script, log, "--field-ned-uT", field_uT, "-o", npout], a.repeat)
            ours = json.load(open(params))
            theirs = json.load(open(npout))
            d = max(abs(x - y) for x, y in zip(ours["bias"], theirs["bias_uT"]))
            ds = max(abs(x - y) for x, y in zip(ours["scale"], theirs["scale"]))
            checks.append(f"{n} samples: magcal --fit diagonal vs numpy: max |bias difference| {d:.2g} uT, "
                          f"max |scale difference| {ds:.2g}")
        # Timing splits (CPU s of one child each): where calibrate's time goes.
        split = []
        for stage in ("csv", "log", "samples", "accumulate", "quality"):
            p = subprocess.run([parse_only, log, stage], capture_output=True, text=True, check=True)
            kv = dict(x.split("=", 1) for x in p.stdout.split())
            split.append((stage, float(kv["cpu_s"]), int(kv["evaluations"])))
        splits[n] = split
        names = {"parse": "parse only (bench_parse_only, the floor)",
                 "calibrate": "magcal calibrate --fit diagonal",
                 "calibrate_1t": "magcal calibrate --fit diagonal --no-reader-thread",
                 "calibrate_auto": "magcal calibrate (--fit auto)",
                 "heading": "magcal heading",
                 "numpy": "pandas + numpy (calibrate_numpy.py, diagonal)"}
        for k, v in r.items():
            rows.append((n, names[k], v[0], v[1], v[2], mb))
        rss[n] = {k: v[2] for k, v in r.items()}
        fl = r["parse"][0]
        fc = r["parse"][1]
        ratios.append(f"{n} samples ({mb:.0f} MB), time / parse floor, wall (CPU): calibrate "
                      f"{r['calibrate'][0] / fl:.2f} ({r['calibrate'][1] / fc:.2f}), calibrate auto "
                      f"{r['calibrate_auto'][0] / fl:.2f} ({r['calibrate_auto'][1] / fc:.2f}), heading "
                      f"{r['heading'][0] / fl:.2f} ({r['heading'][1] / fc:.2f})")
        ratios.append(f"{n} samples: calibrate --no-reader-thread wall / calibrate wall = "
                      f"{r['calibrate_1t'][0] / r['calibrate'][0]:.2f}x (CPU {r['calibrate_1t'][1]:.2f} s vs "
                      f"{r['calibrate'][1]:.2f} s); params identical: "
                      f"{open(params, 'rb').read() == open(params + '.1t', 'rb').read()}")
        if "numpy" in r:
            ratios.append(f"{n} samples: pandas+numpy time / calibrate time, wall (CPU): "
                          f"{r['numpy'][0] / r['calibrate'][0]:.1f}x ({r['numpy'][1] / r['calibrate'][1]:.1f}x); "
                          f"vs calibrate auto {r['numpy'][0] / r['calibrate_auto'][0]:.1f}x "
                          f"({r['numpy'][1] / r['calibrate_auto'][1]:.1f}x)")
    # Both cores on many logs: calibrate a directory of 4 copies of the smallest log, --jobs 1 vs N.
    if a.jobs > 1 and rss:
        n0 = min(rss)
        d = os.path.join(work, "fleet")
        os.makedirs(d, exist_ok=True)
        for i in range(4):
            shutil.copyfile(os.path.join(work, f"log_{n0}.csv"), os.path.join(d, f"log{i}.csv"))
        mb4 = 4 * os.path.getsize(os.path.join(work, f"log_{n0}.csv")) / 1e6
        jr = {}
        for j in (1, a.jobs):
            jr[j] = best([magcal, "calibrate", d, "--fit", "diagonal", "-o", os.path.join(work, f"fleet_out{j}"),
                          "--jobs", str(j)], a.repeat)
            rows.append((4 * n0, f"magcal calibrate DIR (4 logs) --jobs {j}", jr[j][0], jr[j][1], jr[j][2], mb4))
        ratios.append(f"4 logs of {n0:,} samples: --jobs 1 wall / --jobs {a.jobs} wall = {jr[1][0] / jr[a.jobs][0]:.2f}x "
                      f"(CPU {jr[1][1]:.2f} s vs {jr[a.jobs][1]:.2f} s)")
    sizes = sorted(rss)
    if len(sizes) >= 2:
        s0, s1 = sizes[0], sizes[-1]
        ratios.append(f"peak RSS {s1:,} / {s0:,} samples: " + ", ".join(
            f"{k} {rss[s1][k] / rss[s0][k]:.2f}" for k in rss[s0]))

    # magcal field --input vs GeographicLib's MagneticField on the same points.
    field_rows = []
    mf = shutil.which("MagneticField")
    if a.field_points > 0:
        rnd = random.Random(7)
        pts_csv = os.path.join(work, "points.csv")
        pts_txt = os.path.join(work, "points.txt")
        with open(pts_csv, "w") as fc, open(pts_txt, "w") as ft:
            fc.write("decimal_year,lat_deg,lon_deg,alt_m\n")
            for _ in range(a.field_points):
                t = f"{2025.0 + 5.0 * rnd.random():.4f}"
                la = f"{math.degrees(math.asin(2 * rnd.random() - 1)):.5f}"
                lo = f"{360 * rnd.random() - 180:.5f}"
                h = f"{rnd.uniform(-100, 10000):.1f}"
                fc.write(f"{t},{la},{lo},{h}\n")
                ft.write(f"{t} {la} {lo} {h}\n")
        mb = os.path.getsize(pts_csv) / 1e6
        ours = os.path.join(work, "field_magcal.csv")
        w = best([magcal, "field", "--input", pts_csv, "-o", ours], a.repeat)
        field_rows.append((a.field_points, "magcal field --input", w[0], w[1], w[2], mb))
        if mf:
            theirs = os.path.join(work, "field_mf.txt")
            w2 = best([mf, "-n", "wmm2025", "-d", model_dir, "-p", "4", "--input-file", pts_txt, "--output-file",
                       theirs], a.repeat)
            field_rows.append((a.field_points, "GeographicLib MagneticField -p 4", w2[0], w2[1], w2[2], mb))
            ratios.append(f"field: MagneticField time / magcal field time, wall (CPU): {w2[0] / w[0]:.2f}x "
                          f"({w2[1] / w[1]:.2f}x)")
            # Angles: MagneticField -p 5 prints them with 6 decimals, as magcal does (untimed).
            theirs6 = os.path.join(work, "field_mf6.txt")
            run([mf, "-n", "wmm2025", "-d", model_dir, "-p", "5", "--input-file", pts_txt, "--output-file", theirs6])
            bad = 0
            first_bad = None
            with open(ours) as fo, open(theirs) as f4, open(theirs6) as f6:
                next(fo)
                for i, (lo_, l4, l6) in enumerate(zip(fo, f4, f6)):
                    c = lo_.rstrip("\n").split(",")
                    m4 = l4.split()
                    m6 = l6.split()
                    # magcal: N,E,D,H,F (%.4f) decl,incl (%.6f); MagneticField: D I H N E Z F
                    same = (c[4] == m4[3] and c[5] == m4[4] and c[6] == m4[5] and c[7] == m4[2] and
                            c[8] == m4[6] and c[9] == m6[0] and c[10] == m6[1])
                    if not same:
                        bad += 1
                        first_bad = first_bad or (i + 2, lo_.strip(), l4.strip(), l6.strip())
            checks.append(f"field: {a.field_points - bad} of {a.field_points} points identical to the printed "
                          f"precision (N, E, D, H, F 4 decimals; declination, inclination 6 decimals)" +
                          (f"; first difference at line {first_bad[0]}: {first_bad[1:]}" if bad else ""))
        else:
            print("bench: MagneticField not found: skipping the GeographicLib row", file=sys.stderr)

    print("| samples | run | wall s | CPU s | MB/s (wall) | MB/s (CPU) | peak RSS MiB |")
    print("|---|---|---|---|---|---|---|")
    for n, what, w, c, r_, mb in rows + field_rows:
        print(f"| {n:,} | {what} | {w:.2f} | {c:.2f} | {mb / w:.0f} | {mb / max(c, 1e-9):.0f} | {r_:.1f} |")
    print()
    if splits:
        print("Timing splits (CPU s, bench_parse_only STAGE; each stage includes the previous, "
              "quality = samples + QualityAccumulator):")
        print()
        print("| samples | " + " | ".join(st for st, _, _ in next(iter(splits.values()))) + " | model evaluations |")
        print("|---" * (len(next(iter(splits.values()))) + 2) + "|")
        for n, sp in splits.items():
            print(f"| {n:,} | " + " | ".join(f"{c:.2f}" for _, c, _ in sp) + f" | {max(e for _, _, e in sp)} |")
        print()
    for s in ratios:
        print("- " + s)
    for s in checks:
        print("- " + s)
    if not a.keep:
        shutil.rmtree(work, ignore_errors=True)
    else:
        print(f"(files kept in {work})")


if __name__ == "__main__":
    main()
