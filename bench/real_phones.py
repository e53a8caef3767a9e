#!/usr/bin/python3
"""Real-phone benchmark: the issue-13 protocol on the Inria smartphone recordings.

Runs a magcal CLI binary on ../shared/data/real/inria-phones (raw phone magnetometer in uT,
body->NED reference quaternion from motion capture; see that folder's README.md) and prints
markdown tables. Needs only /usr/bin/python3 and numpy.

Protocol (per phone, undisturbed recordings only):
  * calibration sets: each whole recording, and up to --max-windows non-overlapping 5-15 s
    windows per recording whose reference heading changes by 70-90 deg (heading = the
    swing-twist angle about the vertical, 2*atan2(qz, qw), unwrapped; the window is the shortest
    one from its start whose heading range reaches 70 deg, kept when that range is still
    <= 90 deg). Window rows are copied verbatim into a temporary CSV (same columns).
  * each set is calibrated with `magcal calibrate SET --lat --lon --alt --date -o p.json`
    (default flags = "magcal"); also with --force ("magcal forced": the same fit written even
    when the quality checks reject it) and with `--fit diagonal --force` ("diagonal", the
    paper's per-axis model; forced so that it always gives numbers). A refusal is reported
    with its reason (the first error line, or the failed checks of the forced params file).
  * evaluation on every OTHER undisturbed recording of the same phone made the same day
    (a phone's hard iron moves between days): heading error per sample = azimuth of the
    calibrated reading soft_iron*(raw - bias), rotated to NED by the reference quaternion,
    minus the model declination (the params file's reference_field; for the baselines the
    model of `magcal field` at the hall on that date); the pair's figure is the mean |error|
    over all samples of the evaluation recording.
  * baselines on the same evaluation recordings: "OS" = the phone's own online hard-iron
    estimate (Android os_bias_* columns: mag - os_bias; the iPhones have none); "oracle" = an
    affine least-squares fit (12 parameters) on the evaluation recording itself against the
    model field: what no calibration from another recording can beat in this hall.
  * online: `magcal monitor REC -o events.jsonl --trace trace.csv` from an uncalibrated start
    on each recording. The calibration in force on a sample is the last calibrated / refined /
    recalibrated event at or before its time; from the first such event on, its heading error
    is compared with the OS and the oracle on the same samples. The trace's status column
    (uncalibrated / ok / disturbed) gives the fraction of samples calibrated.

Model: without --model the CLI's default is tried first; when it refuses the 2016 date
(outside its model's validity) the run is repeated with --model igrf14 and this is said in the
output (--model M forces a model for every call).

Usage: bench/real_phones.py MAGCAL [--data DIR] [--model M] [--max-windows N] [--jobs N]
                            [--detail] [--calibrate-flags "FLAGS"]
Exit status 0 when the tables were produced (whether or not the targets are met), 2 on bad
usage or missing data.
"""

import argparse
import concurrent.futures
import json
import math
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time

import numpy as np

WINDOW_MIN_S, WINDOW_MAX_S = 5.0, 15.0      # the window length
TURN_MIN_DEG, TURN_MAX_DEG = 70.0, 90.0     # the paper's turn (and the issue's)
FIRST_CAL_LIMIT_S = 60.0                    # the issue: first calibration within the first minute


# ----------------------------------------------------------------------------- data

def rotation_matrices(q):
    """Body->NED rotation matrices (N x 3 x 3) of unit quaternions q (N x 4: w, x, y, z)."""
    w, x, y, z = q.T
    R = np.empty((len(w), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z); R[:, 0, 1] = 2 * (x * y - w * z); R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z); R[:, 1, 1] = 1 - 2 * (x * x + z * z); R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y); R[:, 2, 1] = 2 * (y * z + w * x); R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def wrap_deg(a):
    return (a + 180.0) % 360.0 - 180.0


class Recording:
    """One recording: its CSV lines (for windows), raw field, reference rotation, OS estimate."""

    def __init__(self, name, meta, path):
        self.name, self.meta, self.path = name, meta, path
        with open(path) as f:
            self.header = f.readline()
            self.lines = f.readlines()
        cols = self.header.strip().split(",")
        a = np.loadtxt(self.lines, delimiter=",", ndmin=2)
        c = {k: a[:, i] for i, k in enumerate(cols)}
        self.t = c["time_s"]
        self.mag = np.column_stack([c["mag_x"], c["mag_y"], c["mag_z"]])
        q = np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])
        self.q = q / np.linalg.norm(q, axis=1)[:, None]
        self.R = rotation_matrices(self.q)
        self.os_bias = (np.column_stack([c["os_bias_x"], c["os_bias_y"], c["os_bias_z"]])
                        if "os_bias_x" in c else None)
        # Heading about the vertical: swing-twist angle, unwrapped (README "heading_excursion_deg").
        self.twist_deg = np.degrees(np.unwrap(2.0 * np.arctan2(self.q[:, 3], self.q[:, 0])))

    @property
    def phone(self):
        return self.meta["device_key"]

    @property
    def date(self):
        return self.meta["date_iso"]

    @property
    def motion(self):
        return self.meta["motion"]

    def shifted_R(self, offset_s):
        """Body->NED rotations at t + offset_s (normalised linear interpolation of the quaternions
        between the bracketing rows; the end rows are held): the pairing `--time-offset` gives."""
        tt = self.t + offset_s
        j = np.clip(np.searchsorted(self.t, tt), 1, len(self.t) - 1)
        a = np.clip((tt - self.t[j - 1]) / (self.t[j] - self.t[j - 1]), 0.0, 1.0)[:, None]
        q0, q1 = self.q[j - 1], self.q[j]
        q1 = q1 * np.sign(np.sum(q0 * q1, axis=1))[:, None]
        q = (1 - a) * q0 + a * q1
        return rotation_matrices(q / np.linalg.norm(q, axis=1)[:, None])

    def heading_errors_deg(self, calibrated, declination_deg, mask=None, R=None):
        """|azimuth of R * calibrated - declination| per sample (deg); R: the logged rotations
        (default) or others, one per sample."""
        R = (self.R if R is None else R) if mask is None else (self.R if R is None else R)[mask]
        n = np.einsum("nij,nj->ni", R, calibrated)
        return np.abs(wrap_deg(np.degrees(np.arctan2(n[:, 1], n[:, 0])) - declination_deg))

    def windows(self, max_windows):
        """Non-overlapping (i0, i1) index ranges: 5-15 s with a 70-90 deg heading range."""
        out, i, n = [], 0, len(self.t)
        while i < n and len(out) < max_windows:
            j_min = np.searchsorted(self.t, self.t[i] + WINDOW_MIN_S)
            j_max = np.searchsorted(self.t, self.t[i] + WINDOW_MAX_S, side="right")
            if j_min >= n:
                break
            h = self.twist_deg[i:j_max]
            span = np.maximum.accumulate(h) - np.minimum.accumulate(h)  # range of [i, i + k]
            k = np.nonzero(span[j_min - i - 1:] >= TURN_MIN_DEG)[0]
            if len(k) and span[j_min - i - 1 + k[0]] <= TURN_MAX_DEG:
                j = j_min + k[0]  # exclusive end: the window is [i, j)
                out.append((i, j))
                i = j
            else:
                i = np.searchsorted(self.t, self.t[i] + 0.5)  # try a start 0.5 s later
        return out


def oracle_calibration(rec, field_ned):
    """Affine least squares on the recording itself: A*raw + c = R^T * field (model, body)."""
    target = np.einsum("nji,j->ni", rec.R, field_ned)
    X = np.column_stack([rec.mag, np.ones(len(rec.mag))])
    P = np.linalg.lstsq(X, target, rcond=None)[0]
    return X @ P


# ----------------------------------------------------------------------------- magcal calls

class Magcal:
    def __init__(self, binary, place, model, tmp):
        self.binary, self.place, self.model, self.tmp = binary, place, model, tmp
        self.fallback_used = False  # the default model refused the date: --model igrf14 was used
        self.calls = 0

    def site(self, date):
        return ["--lat", str(self.place["lat"]), "--lon", str(self.place["lon"]),
                "--alt", str(self.place["alt_m"]), "--date", date]

    def run(self, args, date):
        """Runs `magcal ARGS site`; retries with --model igrf14 when the default model refuses
        the date. Returns (CompletedProcess, model flags used)."""
        model = ["--model", self.model] if self.model else []
        cmd = [self.binary] + args + self.site(date)
        r = subprocess.run(cmd + model, capture_output=True, text=True, timeout=600)
        self.calls += 1
        if r.returncode != 0 and not self.model and refuses_date(r.stderr):
            model = ["--model", "igrf14"]
            r = subprocess.run(cmd + model, capture_output=True, text=True, timeout=600)
            self.calls += 1
            self.fallback_used = True
        return r, model

    def field(self, date):
        """Model field NED (uT) and declination (deg) at the hall on `date` (magcal field)."""
        r, _ = self.run(["field", "--format", "json"], date)
        if r.returncode != 0:
            return None
        j = json.loads(r.stdout)
        ned = find_number_list(j, ("ned_uT", "field_ned_uT"))
        if ned is None:
            nt = find_number_list(j, ("ned_nT", "field_ned_nT"))
            ned = None if nt is None else [v / 1000.0 for v in nt]
        if ned is None:
            ned = [find_number(j, k) for k in ("north_nT", "east_nT", "down_nT")]
            ned = None if None in ned else [v / 1000.0 for v in ned]
        decl = find_number(j, "declination_deg")
        if ned is None or decl is None:
            return None
        return np.array(ned, float), float(decl)

    def calibrate(self, log, date, tag, extra):
        """One calibrate run. Returns a dict: accepted, params (or None), reason."""
        p = os.path.join(self.tmp, tag + ".json")
        if os.path.exists(p):
            os.remove(p)
        r, _ = self.run(["calibrate", log, "-o", p, "--quiet"] + extra, date)
        params = json.load(open(p)) if os.path.exists(p) else None
        accepted = r.returncode == 0 and params is not None and params.get("passed", False)
        reason = "" if accepted else refusal_reason(r, params)
        return {"accepted": accepted, "params": params, "reason": reason}


def refuses_date(stderr):
    s = stderr.lower()
    return ("valid" in s or "extrapolat" in s) and ("model" in s or "wmm" in s)


def unit_hint(reason):
    """Whether a refusal is the CLI's magnetometer-unit check."""
    return "--mag-unit" in reason or "looks like" in reason


def find_number(j, key):
    if isinstance(j, dict):
        for k, v in j.items():
            if k == key and isinstance(v, (int, float)):
                return float(v)
            x = find_number(v, key)
            if x is not None:
                return x
    elif isinstance(j, list):
        for v in j:
            x = find_number(v, key)
            if x is not None:
                return x
    return None


def find_number_list(j, keys):
    if isinstance(j, dict):
        for k, v in j.items():
            if k in keys and isinstance(v, list) and len(v) == 3:
                return [float(x) for x in v]
            x = find_number_list(v, keys)
            if x is not None:
                return x
    elif isinstance(j, list):
        for v in j:
            x = find_number_list(v, keys)
            if x is not None:
                return x
    return None


def refusal_reason(r, params):
    """A short reason: the failed quality checks of a (forced) params file, else stderr."""
    if params is not None and not params.get("passed", True):
        failed = [c for c in params.get("checks", []) if isinstance(c, dict) and not c.get("passed", True)]
        if failed:
            return "; ".join(c.get("message") or c.get("reason") or c.get("name", "?") for c in failed)
    lines = [l.strip() for l in (r.stderr or "").splitlines() if l.strip()]
    err = [l for l in lines if "error" in l]
    text = (err or lines or ["exit status %d" % r.returncode])[0]
    text = re.sub(r"^magcal: error: ", "", text)
    text = re.sub(r"^\S+\.csv(:\d+)*: ", "", text)  # the temporary file name says nothing
    return text


def short_reason(reason):
    """The reason with numbers replaced by '#', to count refusals of the same kind."""
    return re.sub(r"-?\d+(\.\d+)?", "#", reason)[:150]


def expected_accuracy(params):
    """(key, value) of an expected per-sample heading accuracy field, if the params have one."""
    def walk(j, prefix=""):
        if isinstance(j, dict):
            for k, v in j.items():
                name = prefix + k
                if "expected" in k and k.endswith("_deg") and isinstance(v, (int, float)):
                    return name, float(v)
                x = walk(v, name + ".")
                if x:
                    return x
        return None
    return walk(params)


def apply_params(params, raw):
    M, b = np.array(params["soft_iron"], float), np.array(params["bias"], float)
    return (raw - b) @ M.T


def declination_of(params, fallback):
    rf = params.get("reference_field") or {}
    return float(rf.get("declination_deg", fallback))


# ----------------------------------------------------------------------------- tables

def fmt(x, digits=2):
    return "—" if x is None or (isinstance(x, float) and math.isnan(x)) else ("%.*f" % (digits, x))


def mean(xs):
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


def table(title, command, head, rows):
    print("\n### %s\n" % title)
    print("`%s`\n" % command)
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(str(c) for c in r) + " |")


def inria_parser(description):
    """An argument parser with what every inria-phones script takes: MAGCAL and --data."""
    here = os.path.dirname(os.path.abspath(__file__))
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("magcal", help="the magcal CLI binary (e.g. build/bin/magcal)")
    ap.add_argument("--data", default=os.path.join(here, "..", "..", "shared", "data", "real", "inria-phones"),
                    help="the inria-phones folder (default ../shared/data/real/inria-phones)")
    return ap


def main():
    ap = inria_parser(__doc__.split("\n")[0])
    ap.add_argument("--model", default="", help="magnetic model for every call (default: the CLI's, igrf14 "
                    "when that refuses the date)")
    ap.add_argument("--max-windows", type=int, default=3, help="windows per recording (default 3)")
    ap.add_argument("--jobs", type=int, default=2, help="magcal processes at a time (default 2)")
    ap.add_argument("--detail", action="store_true", help="also print one row per calibration and pair")
    ap.add_argument("--calibrate-flags", default="", help="extra flags for every calibrate call, e.g. "
                    "\"--reference-heading-sigma 2.5\" (default: none, the default flags)")
    a = ap.parse_args()
    command = "bench/real_phones.py " + " ".join(shlex.quote(x) for x in sys.argv[1:])
    if not os.path.isfile(os.path.join(a.data, "trials.json")):
        print("real_phones.py: no trials.json in %s (pass --data)" % a.data, file=sys.stderr)
        return 2
    if not os.access(a.magcal, os.X_OK):
        print("real_phones.py: %s is not an executable" % a.magcal, file=sys.stderr)
        return 2
    t_start = time.time()
    meta = json.load(open(os.path.join(a.data, "trials.json")))
    place = meta["place"]
    recs = {k: Recording(k, v, os.path.join(a.data, k + ".csv"))
            for k, v in sorted(meta["trials"].items()) if not v.get("disturbed")}
    # The disturbed recordings (magnets near the walk) only feed the monitor's table.
    disturbed = [Recording(k, v, os.path.join(a.data, k + ".csv"))
                 for k, v in sorted(meta["trials"].items()) if v.get("disturbed")]
    groups = {}
    for r in recs.values():
        groups.setdefault((r.phone, r.date), []).append(r.name)
    phones = sorted({r.phone for r in recs.values()})

    with tempfile.TemporaryDirectory(prefix="magcal-real-phones-") as tmp:
        mc = Magcal(a.magcal, place, a.model, tmp)
        # Model field per date (baselines); trials.json's WMM2015 value if magcal field fails.
        fields = {}
        every = list(recs.values()) + disturbed
        for d in sorted({r.date for r in every}):
            f = mc.field(d)
            if f is None:
                m = next(r.meta["model_field"] for r in every if r.date == d)
                f = (np.array(m["NED_uT"], float), float(m["decl_deg"]))
                print("note: magcal field failed for %s; baselines use trials.json's %s" % (d, m["model"]))
            fields[d] = f
        # Baselines per evaluation recording.
        os_err, oracle_err = {}, {}
        for r in recs.values():
            ned, decl = fields[r.date]
            oracle_err[r.name] = r.heading_errors_deg(oracle_calibration(r, ned), decl)
            if r.os_bias is not None:
                os_err[r.name] = r.heading_errors_deg(r.mag - r.os_bias, decl)

        # Calibration sets: whole recordings, then windows.
        sets = []
        for r in recs.values():
            if len(groups[(r.phone, r.date)]) < 2:
                continue  # nothing to evaluate on
            sets.append({"kind": "whole", "rec": r, "label": r.motion, "log": r.path, "i0": 0, "i1": len(r.t)})
            for w, (i0, i1) in enumerate(r.windows(a.max_windows)):
                log = os.path.join(tmp, "%s_w%d.csv" % (r.name, w))
                with open(log, "w") as f:
                    f.write(r.header)
                    f.writelines(r.lines[i0:i1])
                turn = np.ptp(r.twist_deg[i0:i1])
                sets.append({"kind": "window", "rec": r, "log": log, "i0": i0, "i1": i1,
                             "label": "%s %.1f-%.1f s (%.0f°)" % (r.motion, r.t[i0], r.t[i1 - 1], turn)})

        def forced(k, s, tag, extra):
            """A --force run; when the CLI's unit check stops it (a phone's hard iron looks like a
            unit mistake to it), the run is repeated on the set with a constant c subtracted from
            the raw readings and c added back to the bias: an exact change of variables for the
            bias, diagonal and affine models (the bias is free), which only moves the readings'
            magnitude past that check."""
            d = s["rec"].date
            res = mc.calibrate(s["log"], d, "s%d_%s" % (k, tag), extra)
            if res["params"] is not None or not unit_hint(res["reason"]):
                return res
            r, i0, i1 = s["rec"], s["i0"], s["i1"]
            c = r.mag[i0:i1].mean(0) - np.einsum("nji,j->ni", r.R[i0:i1], fields[d][0]).mean(0)
            log = os.path.join(tmp, "s%d_%s_shifted.csv" % (k, tag))
            cols = np.column_stack([r.t[i0:i1], r.mag[i0:i1] - c, r.q[i0:i1]])
            np.savetxt(log, cols, delimiter=",", fmt=["%.4f"] * 4 + ["%.7f"] * 4,
                       header="time_s,mag_x,mag_y,mag_z,qw,qx,qy,qz", comments="")
            res = mc.calibrate(log, d, "s%d_%s_shifted" % (k, tag), extra)
            if res["params"] is not None:
                res["params"]["bias"] = list(np.array(res["params"]["bias"], float) + c)
                res["shifted"] = True
            return res

        def calibrate_set(k):
            s = sets[k]
            d = s["rec"].date
            s["default"] = mc.calibrate(s["log"], d, "s%d_default" % k, shlex.split(a.calibrate_flags))
            s["forced"] = s["default"] if s["default"]["accepted"] else forced(
                k, s, "forced", ["--force"] + shlex.split(a.calibrate_flags))
            if not s["default"]["accepted"] and s["forced"]["params"] is not None and not s["forced"].get("shifted"):
                s["default"]["reason"] = refusal_reason(subprocess.CompletedProcess([], 1, "", ""), s["forced"]["params"]) \
                    or s["default"]["reason"]
            s["diagonal"] = forced(k, s, "diag", ["--fit", "diagonal", "--force"])

        with concurrent.futures.ThreadPoolExecutor(max(1, a.jobs)) as ex:
            list(ex.map(calibrate_set, range(len(sets))))

        # Pairs: (set, evaluation recording) with the mean errors of every method.
        pairs = []
        for s in sets:
            r = s["rec"]
            for ev_name in groups[(r.phone, r.date)]:
                if ev_name == r.name:
                    continue
                ev = recs[ev_name]
                decl = fields[ev.date][1]
                p = {"set": s, "eval": ev, "oracle": float(oracle_err[ev_name].mean()),
                     "os": float(os_err[ev_name].mean()) if ev_name in os_err else None}
                for m in ("default", "forced", "diagonal"):
                    prm = s[m]["params"] if (m != "default" or s[m]["accepted"]) else None
                    p[m] = (float(ev.heading_errors_deg(apply_params(prm, ev.mag), declination_of(prm, decl)).mean())
                            if prm is not None else None)
                pairs.append(p)

        # Online: monitor on every recording (undisturbed first, then the disturbed ones).
        mon_recs = list(recs.values()) + disturbed

        def monitor(k, auto=False):
            """One monitor run; auto: with --time-offset auto, evaluated with the pairing it applied
            (the reference attitude at t + offset from each re-pairing on)."""
            r = mon_recs[k]
            tag = "m%d%s" % (k, "_auto" if auto else "")
            evp, trp = os.path.join(tmp, tag + ".jsonl"), os.path.join(tmp, tag + "_trace.csv")
            for f in (evp, trp):
                if os.path.exists(f):
                    os.remove(f)
            res, _ = mc.run(["monitor", r.path, "-o", evp, "--trace", trp, "--quiet"] +
                            (["--time-offset", "auto"] if auto else []), r.date)
            out = {"rec": r, "ok": res.returncode == 0 and os.path.exists(evp), "reason": "", "events": {}}
            if not out["ok"]:
                out["reason"] = refusal_reason(res, None)
                return out
            events = [json.loads(l) for l in open(evp) if l.strip()]
            for e in events:
                out["events"][e["event"]] = out["events"].get(e["event"], 0) + 1
                if e["event"] == "time_offset" and "toff" not in out:  # the first (before a calibration, or after the first)
                    out["toff"] = (1000 * e["time_offset"]["estimated_s"], 1000 * e["time_offset"]["stddev_s"],
                                   float(e["time_s"]) - r.t[0])
            # The pairing per sample: the logged one until a re-pairing (auto), then its offset.
            R_used = r.R.copy()
            for e in events:
                if e["event"] == "time_offset" and "applied_from_now_s" in e["time_offset"]:
                    later = r.t > float(e["time_s"])
                    R_used[later] = r.shifted_R(e["time_offset"]["applied_from_now_s"])[later]
            cal = np.full(r.mag.shape, np.nan)
            first = None
            for e in events:
                prm = e.get("params")
                if not prm or "soft_iron" not in prm:
                    continue
                t0 = float(e["time_s"])
                first = t0 if first is None else first
                sel = r.t >= t0 - 1e-9
                b = np.array(prm.get("bias_uT", prm.get("bias")), float)
                cal[sel] = (r.mag[sel] - b) @ np.array(prm["soft_iron"], float).T
            out["first_s"] = None if first is None else first - r.t[0]
            trace = np.genfromtxt(trp, delimiter=",", names=True, dtype=None, encoding="utf-8") \
                if os.path.exists(trp) else None
            trace_status = trace["status"] if trace is not None else np.array([])
            out["calibrated_frac"] = float(np.mean(trace_status != "uncalibrated")) if len(trace_status) else 0.0
            out["trusted_frac"] = float(np.mean(trace_status == "ok")) if len(trace_status) else 0.0
            sel = np.isfinite(cal[:, 0])
            out["n"] = int(sel.sum())
            if out["n"]:
                decl = fields[r.date][1]
                err = np.full(len(r.t), np.nan)
                err[sel] = r.heading_errors_deg(cal[sel], decl, sel, R_used)
                out["magcal"] = float(np.nanmean(err[sel]))
                for tag, st in (("trusted_err", "ok"), ("flagged_err", "disturbed")):
                    m = sel & (trace_status == st) if len(trace_status) == len(r.t) else np.zeros(len(r.t), bool)
                    out[tag] = float(np.mean(err[m])) if m.any() else None
                # The monitor's expected heading σ per row (trace heading_sigma_deg) against this
                # script's own error, over the trusted rows: RMS of error / σ (1 when honest).
                if trace is not None and "heading_sigma_deg" in trace.dtype.names and len(trace_status) == len(r.t):
                    sg = np.asarray(trace["heading_sigma_deg"], float)
                    m = sel & (trace_status == "ok") & np.isfinite(sg) & (sg > 0) & np.isfinite(err)
                    out["z_rms"] = float(np.sqrt(np.mean((err[m] / sg[m]) ** 2))) if m.any() else None
                out["os"] = float(os_err[r.name][sel].mean()) if r.name in os_err else None
                out["oracle"] = float(oracle_err[r.name][sel].mean()) if r.name in oracle_err else None
            return out

        with concurrent.futures.ThreadPoolExecutor(max(1, a.jobs)) as ex:
            online_all = list(ex.map(monitor, range(len(mon_recs))))
            online_auto = list(ex.map(lambda k: monitor(k, True), range(len(recs))))
        online, online_dist = online_all[:len(recs)], online_all[len(recs):]
        calls = mc.calls
        fallback = mc.fallback_used

    # ------------------------------------------------------------------ print
    print("## Real phones (Inria benchmark): `%s`\n" % command)
    print("- data: %s (%d undisturbed recordings, %d phones); %d calibration sets (%d whole recordings, "
          "%d windows of 5-15 s with a 70-90° heading change), %d same-day evaluation pairs"
          % ("the Inria recordings (" + os.path.basename(os.path.normpath(a.data)) + ", not in the repository)", len(recs), len(phones), len(sets), sum(s["kind"] == "whole" for s in sets),
             sum(s["kind"] == "window" for s in sets), len(pairs)))
    print("- model: %s; baselines' field and declination: %s"
          % ("--model " + a.model if a.model else
             ("the CLI default refused the 2016 dates; --model igrf14 was used" if fallback else "the CLI default"),
             ", ".join("%s %.2f°" % (d, f[1]) for d, f in sorted(fields.items()))))
    print("- \"diagonal\" and \"magcal forced\" are run with `--force`: they give numbers even when magcal's checks "
          "reject the fit. OS = Android's own hard-iron estimate (no OS column on the iPhones). oracle = affine fit "
          "on the evaluation recording itself (the hall's floor).")
    n_shift = sum(bool(s[m].get("shifted")) for s in sets for m in ("forced", "diagonal"))
    if n_shift:
        print("- %d of the %d forced runs stopped at the CLI's unit check even with --force; they were run on the "
              "readings minus a constant c (≈ the hard iron: mean raw minus the mean model field in the body frame), "
              "with c added back to the bias — an exact change of variables for these models." % (n_shift, 2 * len(sets)))
    print("- %d magcal runs, %.0f s" % (calls, time.time() - t_start))

    def summarize(kind, subset_phone=None):
        ss = [s for s in sets if s["kind"] == kind and (subset_phone is None or s["rec"].phone == subset_phone)]
        ps = [p for p in pairs if p["set"]["kind"] == kind and (subset_phone is None or p["set"]["rec"].phone == subset_phone)]
        acc = [p for p in ps if p["set"]["default"]["accepted"]]
        acc_os = [p for p in acc if p["os"] is not None]
        all_os = [p for p in ps if p["os"] is not None]
        return {
            "sets": len(ss), "accepted": sum(s["default"]["accepted"] for s in ss), "pairs": len(ps),
            "acc_pairs": len(acc),
            "acc_magcal": mean([p["default"] for p in acc]), "acc_os": mean([p["os"] for p in acc_os]),
            "acc_magcal_os": mean([p["default"] for p in acc_os]),
            "acc_oracle": mean([p["oracle"] for p in acc]), "acc_diag": mean([p["diagonal"] for p in acc]),
            "acc_forced": mean([p["forced"] for p in acc]),
            "all_forced": mean([p["forced"] for p in ps]), "all_diag": mean([p["diagonal"] for p in ps]),
            "all_os": mean([p["os"] for p in all_os]), "all_forced_os": mean([p["forced"] for p in all_os]),
            "all_oracle": mean([p["oracle"] for p in ps]),
            "reasons": reason_counts(ss),
        }

    def failed_checks(kind, phone):
        agg = {}
        for s in sets:
            if s["kind"] != kind or (phone is not None and s["rec"].phone != phone) or not s["forced"]["params"]:
                continue
            for c in s["forced"]["params"].get("checks", []):
                if isinstance(c, dict) and not c.get("passed", True):
                    e = agg.setdefault(c.get("code") or c.get("name", "?"), [0, [], set()])
                    e[0] += 1
                    if isinstance(c.get("value"), (int, float)):
                        e[1].append(float(c["value"]))
                    if isinstance(c.get("limit"), (int, float)):
                        e[2].add(float(c["limit"]))
        out = []
        for code, (n, vals, lims) in sorted(agg.items(), key=lambda kv: -kv[1][0]):
            v = "" if not vals else ("%.3g" % vals[0] if len(vals) == 1 else "%.3g–%.3g" % (min(vals), max(vals)))
            out.append("%d× %s (%s; %s)" % (n, code, v, "/".join("%g" % x for x in sorted(lims))))
        return "; ".join(out) or "—"

    def reason_counts(ss):
        c = {}
        for s in ss:
            if not s["default"]["accepted"]:
                k = short_reason(s["default"]["reason"])
                c[k] = c.get(k, 0) + 1
        return "; ".join("%d× %s" % (n, k) for k, n in sorted(c.items(), key=lambda kv: -kv[1])) or "—"

    for kind, title in (("whole", "Calibration on whole recordings"), ("window", "Calibration on 5-15 s windows with a 70-90° turn")):
        rows = []
        for ph in phones + [None]:
            S = summarize(kind, ph)
            rows.append(["**all**" if ph is None else ph, "%d/%d" % (S["accepted"], S["sets"]), S["acc_pairs"],
                         fmt(S["acc_magcal"]), fmt(S["acc_os"]), fmt(S["acc_diag"]), fmt(S["acc_oracle"]), fmt(S["acc_forced"]),
                         S["pairs"], fmt(S["all_forced"]), fmt(S["all_diag"]), fmt(S["all_os"]), fmt(S["all_oracle"])])
        table(title + ": mean heading error (deg) on the other same-day recordings", command,
              ["phone", "accepted", "accepted pairs", "magcal", "OS", "diagonal", "oracle", "magcal forced",
               "all pairs", "magcal forced", "diagonal", "OS", "oracle"], rows)
        print("\nColumns 4-8: over the pairs whose calibration magcal accepted with default flags (OS over its "
              "Android pairs only); columns 10-13: over all pairs.")
        rrows = [["**all**" if ph is None else ph, summarize(kind, ph)["reasons"], failed_checks(kind, ph)]
                 for ph in phones + [None]]
        table(title + ": refusals (default flags) and their reasons", command,
              ["phone", "refused: count × reason", "failed quality checks of the forced fit: sets × check (values; limit)"],
              rrows)

    # Worst accepted calibration against its own statement.
    wrows = []
    for s in sets:
        if not s["default"]["accepted"]:
            continue
        prm = s["default"]["params"]
        ps = [p for p in pairs if p["set"] is s]
        if not ps:
            continue
        worst = max(ps, key=lambda p: p["default"])
        sigma = prm.get("heading_std_deg")
        exp = expected_accuracy(prm)
        bound = None if sigma is None else 3 * sigma + 3
        # The oracle on the same evaluation recording is the hall's floor there: the error
        # above it is what the calibration itself adds.
        excess = worst["default"] - worst["oracle"]
        # Item 4: the observed mean error at most 1.5 × the expected accuracy (1σ), or, with the
        # site floor the oracle shows, its excess over the oracle at most that.
        within_exp = None if not exp else worst["default"] <= 1.5 * exp[1]
        within_exp_floor = None if not exp else excess <= 1.5 * exp[1]
        yn = lambda ok: "—" if ok is None else ("yes" if ok else "**no**")
        wrows.append((worst["default"], [s["rec"].phone, s["kind"], s["label"], worst["eval"].motion, fmt(worst["default"]),
                      fmt(sigma), "%s %s" % (exp[0], fmt(exp[1])) if exp else "—", fmt(bound),
                      "—" if bound is None else ("yes" if worst["default"] <= bound else "**no**"),
                      fmt(worst["oracle"]), fmt(excess),
                      "—" if bound is None else ("yes" if excess <= bound else "**no**"),
                      yn(within_exp), yn(within_exp_floor)]))
    wrows.sort(key=lambda x: -x[0])
    table("Accepted calibrations: worst evaluation against 3σ + 3°", command,
          ["phone", "set", "calibration", "worst evaluation", "error", "stated σ (heading_std_deg)",
           "expected accuracy", "3σ + 3°", "within", "oracle (floor)", "error − oracle", "excess within",
           "error ≤ 1.5 × expected", "excess ≤ 1.5 × expected"],
          [w[1] for w in wrows] or [["—"] * 14])

    over = [(p["forced"], p["set"]["forced"]["params"].get("heading_std_deg")) for p in pairs
            if p["forced"] is not None and p["set"]["forced"]["params"].get("heading_std_deg") is not None]
    n_over = sum(1 for e, sg in over if e > 3 * sg + 3)
    print("\nFor comparison, the forced fits (whatever magcal's checks said): %d of %d pairs exceed 3σ + 3° of their "
          "own stated σ (median stated σ %s°, median error %s°)."
          % (n_over, len(over), fmt(float(np.median([sg for _, sg in over])) if over else None),
             fmt(float(np.median([e for e, _ in over])) if over else None)))

    # The batch estimate of each recording's time offset: `calibrate`'s report on the whole recording.
    batch_toff = {}
    for st in sets:
        prm = st["forced"]["params"] if st["kind"] == "whole" and st.get("forced") else None
        to = (prm or {}).get("time_offset") or {}
        if to.get("determined") and "estimated_s" in to:
            batch_toff[st["rec"].name] = (1000 * to["estimated_s"], 1000 * to.get("stddev_s", 0.0))
    toff_diffs = []
    orows, ok_online = [], []
    for o, oa in zip(online, online_auto):
        r = o["rec"]
        o["auto"] = oa.get("magcal")
        if not o["ok"]:
            orows.append([r.phone, r.motion, r.date, "refused: " + o["reason"][:90]] + ["—"] * 11)
            continue
        ev = ", ".join("%s %d" % kv for kv in sorted(o["events"].items())) or "none"
        toff = "—"
        if "toff" in o:
            toff = "%.1f ± %.1f at %.0f s" % o["toff"]
            if r.name in batch_toff:
                toff += " / %.1f ± %.1f" % batch_toff[r.name]
                toff_diffs.append(o["toff"][0] - batch_toff[r.name][0])
        orows.append([r.phone, r.motion, r.date, fmt(o["first_s"], 1), "%.0f%%" % (100 * o["calibrated_frac"]),
                      "%.0f%%" % (100 * o["trusted_frac"]), fmt(o.get("magcal")), fmt(o.get("trusted_err")),
                      fmt(o.get("os")), fmt(o.get("oracle")), toff, fmt(o.get("auto")), fmt(o.get("z_rms")), ev])
        if o.get("n"):
            ok_online.append(o)
    n_first = sum(1 for o in online if o.get("first_s") is not None and o["first_s"] <= FIRST_CAL_LIMIT_S)
    orows.append(["**all**", "%d recordings" % len(online), "", "%d/%d within %.0f s" % (n_first, len(online), FIRST_CAL_LIMIT_S),
                  "", "%.0f%%" % (100 * (mean([o.get("trusted_frac", 0.0) for o in online]) or 0.0)),
                  fmt(mean([o["magcal"] for o in ok_online])), fmt(mean([o.get("trusted_err") for o in ok_online])),
                  fmt(mean([o["os"] for o in ok_online if o["os"] is not None])), fmt(mean([o["oracle"] for o in ok_online])),
                  "%d/%d reported" % (sum("toff" in o for o in online), len(online)),
                  fmt(mean([o["auto"] for o in ok_online if o.get("auto") is not None])),
                  "median %s" % fmt(float(np.median(zs))) if (zs := [o["z_rms"] for o in ok_online if o.get("z_rms") is not None]) else "—",
                  ""])
    table("Online: `magcal monitor` from an uncalibrated start (heading error from the first accepted calibration on)",
          command, ["phone", "recording", "date", "first calibration (s)", "samples calibrated", "heading trusted",
                    "magcal (deg)", "magcal when trusted", "OS same samples", "oracle same samples",
                    "time offset (ms): online event / batch", "magcal, --time-offset auto (deg)",
                    "error / expected σ (RMS, trusted rows)", "events"], orows)
    print("\n\"heading trusted\": the trace's status ok (calibrated, and the environment monitor sees no "
          "deviation); \"magcal when trusted\": the heading error over those samples. \"time offset\": the "
          "monitor's `time_offset` event (estimate ± σ, and when it came) / `calibrate`'s estimate on the whole "
          "recording (`time_offset.estimated_s` of its params file, when determined). \"--time-offset auto\": the "
          "same run re-pairing the rows with the reported offset from that event on, evaluated with that pairing "
          "(the reference attitude at t + offset). \"error / expected σ\": the RMS over the trusted rows of this "
          "script's heading error over the trace's `heading_sigma_deg` (the expected heading error of the monitor's "
          "calibration, `OnlineCalibrator::expected_heading_sigma_deg()`): 1 when that σ is honest.")
    zs_all = [o["z_rms"] for o in ok_online if o.get("z_rms") is not None]
    if zs_all:
        print("Error / expected σ over %d recordings: median %.2f, range %.2f–%.2f."
              % (len(zs_all), float(np.median(zs_all)), min(zs_all), max(zs_all)))
    if toff_diffs:
        print("Online minus batch time offset over %d recordings: mean %+.1f ms, largest |difference| %.1f ms."
              % (len(toff_diffs), float(np.mean(toff_diffs)), float(np.max(np.abs(toff_diffs)))))

    drows = []
    for o in online_dist:
        r = o["rec"]
        if not o["ok"]:
            drows.append([r.phone, r.motion, r.date, "refused: " + o["reason"][:90]] + ["—"] * 3)
            continue
        drows.append([r.phone, r.motion, r.date, "%.0f%%" % (100 * o["calibrated_frac"]),
                      "%.0f%%" % (100 * o["trusted_frac"]), fmt(o.get("trusted_err")), fmt(o.get("flagged_err"))])
    drows.append(["**all**", "%d recordings" % len(online_dist), "",
                  "%.0f%%" % (100 * (mean([o.get("calibrated_frac", 0.0) for o in online_dist]) or 0.0)),
                  "%.0f%%" % (100 * (mean([o.get("trusted_frac", 0.0) for o in online_dist]) or 0.0)),
                  fmt(mean([o.get("trusted_err") for o in online_dist])),
                  fmt(mean([o.get("flagged_err") for o in online_dist]))])
    table("Online on the disturbed recordings (magnets near the walk): what the monitor trusts and what it flags",
          command, ["phone", "recording", "date", "samples calibrated", "heading trusted", "error when trusted (deg)",
                    "error when flagged disturbed (deg)"], drows)

    # Targets (issue 13, item 5).
    W, Wn = summarize("whole"), summarize("window")
    on_mag_os = [(o["magcal"], o["os"]) for o in ok_online if o["os"] is not None]
    worst_ok = [w for w in wrows if w[1][8] == "**no**"]
    excess_bad = [w for w in wrows if w[1][11] == "**no**"]
    exp_bad = [w for w in wrows if w[1][12] == "**no**"]
    exp_floor_bad = [w for w in wrows if w[1][13] == "**no**"]

    def verdict(ok):
        return "—" if ok is None else ("met" if ok else "**not met**")

    trows = [
        ["accepted whole-recording calibrations: mean ≤ phone OS on the same (Android) evaluation recordings",
         "%s vs OS %s" % (fmt(W["acc_magcal_os"]), fmt(W["acc_os"])),
         verdict(None if W["acc_os"] is None or W["acc_magcal_os"] is None else W["acc_magcal_os"] <= W["acc_os"])],
        ["accepted whole-recording calibrations: mean ≤ 1.5 × oracle",
         "%s vs 1.5 × %s" % (fmt(W["acc_magcal"]), fmt(W["acc_oracle"])),
         verdict(None if W["acc_magcal"] is None else W["acc_magcal"] <= 1.5 * W["acc_oracle"])],
        ["at least half of the whole recordings accepted", "%d/%d" % (W["accepted"], W["sets"]),
         verdict(2 * W["accepted"] >= W["sets"])],
        ["accepted windows: mean ≤ phone OS", "%s vs OS %s" % (fmt(Wn["acc_magcal_os"]), fmt(Wn["acc_os"])),
         verdict(None if Wn["acc_os"] is None or Wn["acc_magcal_os"] is None else Wn["acc_magcal_os"] <= Wn["acc_os"])],
        ["no accepted calibration off by more than 3σ + 3°", "%d of %d accepted exceed it" % (len(worst_ok), len(wrows)),
         verdict(None if not wrows else not worst_ok)],
        ["(the same for the error above the evaluation recording's oracle floor)",
         "%d of %d accepted exceed it" % (len(excess_bad), len(wrows)), verdict(None if not wrows else not excess_bad)],
        ["(item 4) accepted calibrations: worst mean error ≤ 1.5 × their expected accuracy plus the site floor "
         "that the oracle shows (the error above the oracle ≤ 1.5 × the expected accuracy)",
         "%d of %d accepted exceed it" % (len(exp_floor_bad), len(wrows)), verdict(None if not wrows else not exp_floor_bad)],
        ["(stricter than item 4: without the site floor) worst mean error ≤ 1.5 × the expected accuracy",
         "%d of %d accepted exceed it" % (len(exp_bad), len(wrows)), verdict(None if not wrows else not exp_bad)],
        ["online: mean ≤ phone OS on the same samples",
         "%s vs OS %s" % (fmt(mean([x for x, _ in on_mag_os])), fmt(mean([y for _, y in on_mag_os]))),
         verdict(None if not on_mag_os else mean([x for x, _ in on_mag_os]) <= mean([y for _, y in on_mag_os]))],
        ["online: first calibration within the first minute on most recordings", "%d/%d" % (n_first, len(online)),
         verdict(2 * n_first > len(online))],
        ["(item 4) online: no environment_changed event on the undisturbed recordings",
         "%d events on %d of %d recordings" % (sum(o["events"].get("environment_changed", 0) for o in online),
                                             sum(1 for o in online if o["events"].get("environment_changed", 0)),
                                             len(online)),
         verdict(not any(o["events"].get("environment_changed", 0) for o in online))],
    ]
    table("Targets (issue 13, item 5)", command, ["target", "measured", "result"], trows)
    print("\n\"—\": no accepted calibration (or no OS figure) to judge.")

    if a.detail:
        drows = []
        for p in pairs:
            s = p["set"]
            prm = s["default"]["params"] if s["default"]["accepted"] else s["forced"]["params"]
            drows.append([s["rec"].phone, s["kind"], s["label"], p["eval"].motion,
                          "accepted" if s["default"]["accepted"] else "refused: " + s["default"]["reason"][:80],
                          (prm or {}).get("fit", "—"), fmt((prm or {}).get("heading_std_deg")),
                          fmt(p["default"]), fmt(p["forced"]), fmt(p["diagonal"]), fmt(p["os"]), fmt(p["oracle"])])
        table("Every pair", command, ["phone", "set", "calibration", "evaluation", "default flags", "fit", "σ", "magcal",
                                       "forced", "diagonal", "OS", "oracle"], drows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
