#!/usr/bin/env python3
"""The pandas + numpy pipeline a user would write instead of `magcal calibrate`.

Same method as magcal's diagonal fit (Wahdan et al.): rotate the model earth field
[N, E, D] (uT) into the body frame with each row's reference attitude q_nb
(body -> NED, Hamilton, scalar first; h_body = R(q_nb)^T h_ned), then per axis i
solve h_body_i = A_i * h'_i - B_i by least squares (numpy.linalg.lstsq), where h'
is the raw reading: A = 1/gamma, B = b/gamma, so bias b = B/A, scale gamma = 1/A.
Then the calibrated heading error against the reference heading (mean |e|, p95),
like magcal's post-fit quality pass.

The model field is ONE value for the whole log (--field-ned-uT N,E,D, e.g. from
`magcal field --format json` at the log's position and date): the benchmark logs
are simulated at a fixed point, where magcal's field cache also evaluates the
model once. Rows without a reference heading are left out of the fit.

Usage: calibrate_numpy.py LOG.csv --field-ned-uT N,E,D [-o params.json]
"""
import argparse
import json
import sys

import numpy as np
import pandas as pd


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("log")
    ap.add_argument("--field-ned-uT", required=True, help="model field N,E,D (uT)")
    ap.add_argument("-o", "--output", help="write A, B, bias, scale as JSON")
    a = ap.parse_args()
    h_ned = np.array([float(x) for x in a.field_ned_uT.split(",")])
    if h_ned.shape != (3,):
        print("--field-ned-uT needs three numbers", file=sys.stderr)
        return 2

    need = ["mag_x", "mag_y", "mag_z", "qw", "qx", "qy", "qz"]
    header = pd.read_csv(a.log, comment="#", nrows=0).columns
    missing = [c for c in need if c not in header]
    if missing:
        print(f"{a.log}: missing columns {missing}", file=sys.stderr)
        return 3
    cols = need + (["heading_deg"] if "heading_deg" in header else [])
    df = pd.read_csv(a.log, comment="#", usecols=cols, dtype=np.float64)
    if "heading_deg" in df.columns:
        df = df[df["heading_deg"].notna()]
    mag = df[["mag_x", "mag_y", "mag_z"]].to_numpy(dtype=np.float64)
    q = df[["qw", "qx", "qy", "qz"]].to_numpy(dtype=np.float64)
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    # R(q_nb) maps body -> NED; h_body = R^T h_ned, row by row (n x 3 x 3).
    R = np.empty((len(q), 3, 3))
    R[:, 0, 0] = 1 - 2 * (y * y + z * z)
    R[:, 0, 1] = 2 * (x * y - w * z)
    R[:, 0, 2] = 2 * (x * z + w * y)
    R[:, 1, 0] = 2 * (x * y + w * z)
    R[:, 1, 1] = 1 - 2 * (x * x + z * z)
    R[:, 1, 2] = 2 * (y * z - w * x)
    R[:, 2, 0] = 2 * (x * z - w * y)
    R[:, 2, 1] = 2 * (y * z + w * x)
    R[:, 2, 2] = 1 - 2 * (x * x + y * y)
    h_body = np.einsum("nji,j->ni", R, h_ned)

    A = np.empty(3)
    B = np.empty(3)
    rms = np.empty(3)
    ones = np.ones(len(mag))
    for i in range(3):
        M = np.column_stack([mag[:, i], -ones])
        sol, *_ = np.linalg.lstsq(M, h_body[:, i], rcond=None)
        A[i], B[i] = sol
        rms[i] = np.sqrt(np.mean((M @ sol - h_body[:, i]) ** 2))

    # Calibrated heading error: rotate the calibrated field into NED with q_nb and
    # compare its horizontal direction with the model's (= magcal heading_error).
    h_cal = A * mag - B
    h_n = np.einsum("nij,nj->ni", R, h_cal)
    err = np.degrees(np.arctan2(h_ned[1], h_ned[0]) - np.arctan2(h_n[:, 1], h_n[:, 0]))
    err = (err + 180.0) % 360.0 - 180.0
    out = {
        "samples": int(len(mag)),
        "A": A.tolist(),
        "B_uT": B.tolist(),
        "bias_uT": (B / A).tolist(),
        "scale": (1.0 / A).tolist(),
        "residual_rms_uT": rms.tolist(),
        "heading_error_mean_abs_deg": float(np.mean(np.abs(err))),
        "heading_error_p95_abs_deg": float(np.percentile(np.abs(err), 95)),
    }
    text = json.dumps(out, indent=2)
    if a.output:
        with open(a.output, "w") as f:
            f.write(text + "\n")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
