#!/usr/bin/python3
"""Latency of `magcal monitor - -o -` from an input line to its event line.

Feeds a log line by line into the monitor's standard input through a pipe, at a
fixed pace (as a live sensor stream would arrive), stamps each line when it is
written, and stamps each event line when it is read from the monitor's standard
output. An event carries the time_s of the sample that raised it, so its latency
is (arrival of the event line) - (write of the input line with that time_s): the
parse, the model field, the online calibrator's update (with the solve for
calibrated/refined/recalibrated events), the JSON line and both pipes.

Usage:
    scripts/bench_monitor_latency.py [--magcal build/apps/magcal/magcal] [--log LOG.csv]
                                     [--rate-hz 200] [--repeats 3]

Without --log, a simulated 90 s tumble at 25 Hz with a persistent 8/-6/5 uT body
disturbance from 40 s on is made with `magcal simulate` (events: calibrated,
environment_changed, recalibrating, recalibrated, ...). Prints one table row per
event and a summary (median, max) over all repeats. Standard library only.
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time


def simulate(magcal, path):
    subprocess.run([magcal, "simulate", "--scenario", "tumble", "--duration-s", "90", "--rate-hz", "25",
                    "--seed", "5", "--disturbance", "40,inf,8,-6,5,body", "-o", path],
                   check=True, stdout=subprocess.DEVNULL)


def run_once(magcal, lines, period_s):
    """Feeds `lines` (header first) at `period_s` per line; returns [(event, time_s, latency_s, line)]."""
    proc = subprocess.Popen([magcal, "monitor", "-", "-o", "-", "-q"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, bufsize=0)
    arrivals = []  # (perf_counter, text)

    def read_events():
        for raw in iter(proc.stdout.readline, b""):
            arrivals.append((time.perf_counter(), raw.decode()))

    reader = threading.Thread(target=read_events)
    reader.start()
    written = {}  # time_s text -> (perf_counter at write, line number)
    fd = proc.stdin.fileno()
    os.write(fd, lines[0].encode())
    start = time.perf_counter()
    for i, line in enumerate(lines[1:], start=2):
        target = start + (i - 1) * period_s
        while True:
            now = time.perf_counter()
            if now >= target:
                break
            time.sleep(min(target - now, 0.002))
        t_write = time.perf_counter()
        os.write(fd, line.encode())
        written[round(float(line.split(",", 1)[0]), 6)] = (t_write, i)
    proc.stdin.close()
    reader.join()
    err = proc.stderr.read().decode()
    if proc.wait() != 0:
        sys.exit("magcal monitor failed: " + err)
    out = []
    for t_arrive, text in arrivals:
        e = json.loads(text)
        t_write, line_no = written[round(e["time_s"], 6)]
        out.append((e["event"], e["time_s"], t_arrive - t_write, line_no))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--magcal", default="build/apps/magcal/magcal")
    ap.add_argument("--log", help="log CSV to replay (default: a simulated tumble with a disturbance)")
    ap.add_argument("--rate-hz", type=float, default=200.0, help="input lines per second")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        log = a.log
        if not log:
            log = os.path.join(tmp, "tumble.csv")
            simulate(a.magcal, log)
        with open(log, encoding="utf-8") as f:
            lines = [l if l.endswith("\n") else l + "\n" for l in f if l.strip()]
    print("magcal monitor - -o -: %d input lines at %.0f lines/s, %d repeats" % (len(lines) - 1, a.rate_hz,
                                                                                  a.repeats))
    print("%-7s %-22s %10s %8s %12s" % ("repeat", "event", "time_s", "line", "latency_ms"))
    latencies = []
    by_kind = {}
    for rep in range(1, a.repeats + 1):
        for event, t, lat, line_no in run_once(a.magcal, lines, 1.0 / a.rate_hz):
            latencies.append(lat)
            by_kind.setdefault(event, []).append(lat)
            print("%-7d %-22s %10.3f %8d %12.3f" % (rep, event, t, line_no, lat * 1e3))
    if not latencies:
        sys.exit("no events")
    print()
    print("%-22s %6s %14s %11s" % ("event", "count", "median_ms", "max_ms"))
    for kind, v in sorted(by_kind.items()):
        print("%-22s %6d %14.3f %11.3f" % (kind, len(v), statistics.median(v) * 1e3, max(v) * 1e3))
    print("%-22s %6d %14.3f %11.3f" % ("all", len(latencies), statistics.median(latencies) * 1e3,
                                       max(latencies) * 1e3))


if __name__ == "__main__":
    main()
