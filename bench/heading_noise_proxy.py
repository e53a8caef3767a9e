#!/usr/bin/python3
"""Which heading-blind residual predicts the heading noise? A check of the quality budget's field term.

The post-calibration heading checks (include/magcal/quality.hpp, heading_budget()) need the
per-sample heading noise of a correct calibration without measuring it on the heading itself
(that would excuse any calibration error). They take it from a residual component that does
not turn the heading. This script compares two candidates with the component that does, on
the Inria phone recordings (../shared/data/real/inria-phones, not in the repository):

  * east  = the calibrated field's horizontal component across the local horizontal field
            (what turns the heading: its sigma over H is the heading noise);
  * along = the horizontal component along the local horizontal field (the budget's proxy
            until 2026-12-20): it mixes the field-intensity error (cos I) with the dip error;
  * dip   = the component perpendicular to the local field in its magnetic meridian plane
            (the proxy since): sensor noise, field-direction variations and an attitude
            error about east (x F) enter it as they enter the east component (attitude errors
            about down x H and about north x the vertical field), so for errors alike in every
            direction its sigma equals the east one; intensity variations stay out of it.

Each undisturbed recording is calibrated on itself with `magcal calibrate REC --force`
(default flags otherwise); the residual is R * soft_iron * (raw - bias) - (model + the fit's
local-field offset) in NED, about its mean. Figures are sigma / H in degrees.

Usage: bench/heading_noise_proxy.py MAGCAL [--data DIR]
Needs /usr/bin/python3 with numpy. Exit status 0 when the table was produced, 2 on bad usage.
"""

import json
import os
import shlex
import sys
import tempfile

import numpy as np

from real_phones import Magcal, Recording, apply_params, inria_parser


def components(rec, params):
    """sigma (deg, over H) of the east, along and dip residual components of `params` on `rec`."""
    n = np.einsum("nij,nj->ni", rec.R, apply_params(params, rec.mag))
    local = np.array(params["reference_field"]["field_ned_uT"], float)
    local = local + np.array(params.get("local_field_offset_ned_uT", [0.0, 0.0, 0.0]), float)
    H, F = np.hypot(local[0], local[1]), np.linalg.norm(local)
    u = local[:2] / H
    d = n - local
    east = d[:, :2] @ np.array([-u[1], u[0]])
    along = d[:, :2] @ u
    dip = (local[2] * along - H * d[:, 2]) / F
    return [np.degrees(np.std(c) / H) for c in (east, along, dip)]


def main():
    a = inria_parser(__doc__.split("\n")[0]).parse_args()
    if not os.path.isfile(os.path.join(a.data, "trials.json")):
        print("heading_noise_proxy.py: no trials.json in %s (pass --data)" % a.data, file=sys.stderr)
        return 2
    meta = json.load(open(os.path.join(a.data, "trials.json")))
    command = "bench/heading_noise_proxy.py " + " ".join(shlex.quote(x) for x in sys.argv[1:])
    rows, ratios = [], {"along": [], "dip": []}
    with tempfile.TemporaryDirectory(prefix="magcal-proxy-") as tmp:
        mc = Magcal(a.magcal, meta["place"], "", tmp)
        for k, v in sorted(meta["trials"].items()):
            if v.get("disturbed"):
                continue
            rec = Recording(k, v, os.path.join(a.data, k + ".csv"))
            res = mc.calibrate(rec.path, rec.date, k, ["--force"])
            if res["params"] is None:
                rows.append((rec.phone, rec.motion, "—", "—", "—", "—", "—"))
                continue
            east, along, dip = components(rec, res["params"])
            ratios["along"].append(along / east)
            ratios["dip"].append(dip / east)
            rows.append((rec.phone, rec.motion, "%.2f" % east, "%.2f" % along, "%.2f" % dip,
                         "%.2f" % (along / east), "%.2f" % (dip / east)))
    print("### Heading-blind residuals against the heading-turning one (sigma / H, deg)\n")
    print("`%s`\n" % command)
    print("| phone | recording | east (turns the heading) | along | dip | along / east | dip / east |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    for name in ("along", "dip"):
        x = np.array(ratios[name])
        if len(x):
            print("| **%s / east** | %d recordings | | | | mean %.2f | min %.2f, max %.2f |"
                  % (name, len(x), x.mean(), x.min(), x.max()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
