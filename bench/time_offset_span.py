#!/usr/bin/python3
"""Does the time-offset estimate recover a known lag? The span of the rate's central difference.

The bundled sample log (data/samples/dangling_walk.csv: 50 Hz, 1 deg of white heading noise and
0.5 deg of tilt noise in its reference) is rewritten with every attitude column moved k rows
earlier, so that the reading at t reflects the attitude logged at t - k * 20 ms: a known lag.

  * `magcal calibrate LAGGED --force` reports the estimated offset (its time_offset.estimated_s):
    the estimator in include/magcal/time_offset.hpp as the CLI runs it;
  * the residual form of the estimate with the simulator's true calibration
    (data/samples/dangling_walk.truth.json), sum(r . hdot) / sum(|hdot|^2), with hdot the
    central difference over +-j samples: how much a noisy reference attitude in the regressor
    dilutes the estimate at each span (docs/design/time_offset.md, "Why not the neighbours").

Usage: /usr/bin/python3 bench/time_offset_span.py build/bin/magcal   (numpy; a few seconds)
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
LOG = os.path.join(HERE, "..", "data", "samples", "dangling_walk.csv")
TRUTH = os.path.join(HERE, "..", "data", "samples", "dangling_walk.truth.json")
ATTITUDE_COLUMNS = ("heading_deg", "pitch_deg", "roll_deg", "qw", "qx", "qy", "qz")


def lagged_rows(header, rows, k):
    """The rows with every attitude column taken from k rows later (the last k rows dropped)."""
    cols = [header.index(c) for c in ATTITUDE_COLUMNS]
    out = []
    for i in range(len(rows) - k):
        r = list(rows[i])
        for c in cols:
            r[c] = rows[i + k][c]
        out.append(r)
    return out


def residual_form_ms(a, header, truth, j):
    """1000 * sum(r . hdot) / sum(|hdot|^2) with the true calibration, hdot over +-j samples."""
    ix = {c: header.index(c) for c in header}
    t = a[:, ix["time_s"]]
    raw = a[:, [ix["mag_x"], ix["mag_y"], ix["mag_z"]]]
    w, x, y, z = (a[:, ix[c]] for c in ("qw", "qx", "qy", "qz"))
    R = np.empty((len(w), 3, 3))  # body -> NED
    R[:, 0, 0] = 1 - 2 * (y * y + z * z); R[:, 0, 1] = 2 * (x * y - w * z); R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z); R[:, 1, 1] = 1 - 2 * (x * x + z * z); R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y); R[:, 2, 1] = 2 * (y * z + w * x); R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    f = np.array(truth["reference_field"]["field_ned_uT"])
    h = np.einsum("nji,j->ni", R, f)
    cal = truth["calibration"]
    r = (raw - np.array(cal["bias_uT"])) @ np.array(cal["soft_iron"]).T - h
    hd = (h[2 * j:] - h[:-2 * j]) / (t[2 * j:] - t[:-2 * j])[:, None]
    return 1000 * np.sum(r[j:-j] * hd) / np.sum(hd * hd)


def main():
    if len(sys.argv) != 2 or not os.access(sys.argv[1], os.X_OK):
        print(__doc__.split("Usage: ")[1].strip(), file=sys.stderr)
        return 2
    magcal = sys.argv[1]
    with open(LOG) as fh:
        header = fh.readline().strip().split(",")
        rows = [line.strip().split(",") for line in fh if line.strip()]
    truth = json.load(open(TRUTH))
    print("## Time offset: a known lag of the sample log: `/usr/bin/python3 bench/time_offset_span.py %s`\n" % magcal)
    print("| lag (ms) | calibrate estimate (ms) | residual form, +-1 sample (ms) | +-3 (ms) | +-5 (ms) | +-10 (ms) |")
    print("|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory(prefix="magcal-time-offset-") as tmp:
        for k in (1, 2, 3):
            lagged = lagged_rows(header, rows, k)
            path = os.path.join(tmp, "lag%d.csv" % k)
            with open(path, "w") as fh:
                fh.write(",".join(header) + "\n")
                fh.writelines(",".join(r) + "\n" for r in lagged)
            p = os.path.join(tmp, "p%d.json" % k)
            res = subprocess.run([magcal, "calibrate", path, "--force", "-q", "-o", p], capture_output=True, text=True)
            est = json.load(open(p)).get("time_offset", {}).get("estimated_s") if os.path.exists(p) else None
            a = np.array(lagged, dtype=float)
            forms = [residual_form_ms(a, header, truth, j) for j in (1, 3, 5, 10)]
            print("| %d | %s | %s |" % (-20 * k, "%.1f" % (1000 * est) if est is not None else
                                        "— (%s)" % res.stderr.strip()[:60],
                                        " | ".join("%.1f" % v for v in forms)))
    print("\n+-1 sample is the neighbour difference; the estimator's default half_span_s = 0.05 s is +-3 "
          "samples at 50 Hz.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
