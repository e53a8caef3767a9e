#!/usr/bin/env python3
"""Generate tests/data/igrf14_vectors.csv: IGRF-14 field values from an evaluator
that shares no code with GeographicLib (or with magcal's converter).

It reads data/magnetic/raw/IGRF14.shc directly, interpolates the Gauss
coefficients linearly in decimal years between the 5-year columns (the 2030
column is the 2025 model + 5 years of predictive secular variation, so linear
interpolation 2025..2030 is exactly "2025 model + SV·(t − 2025)"), converts the
geodetic WGS84 position to geocentric spherical coordinates, sums the Schmidt
semi-normalised spherical harmonics (no Condon–Shortley phase) for
B = −∇V, V = a Σ (a/r)^(n+1) Σ (g cos mλ + h sin mλ) P_n^m(cos θ), and rotates
(B_r, B_θ, B_φ) into geodetic north, east, down.

Run once (needs numpy; ppigrf only for the optional cross-check):
    python3 scripts/make_igrf_vectors.py [--check-ppigrf]
The random points are seeded, so the output is reproducible.
"""
import argparse
import csv
import math
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SHC = os.path.join(ROOT, "data", "magnetic", "raw", "IGRF14.shc")
OUT = os.path.join(ROOT, "tests", "data", "igrf14_vectors.csv")

A_WGS84 = 6378137.0
F_WGS84 = 1.0 / 298.257223563
E2 = F_WGS84 * (2.0 - F_WGS84)
R_REF = 6371200.0


def read_shc(path):
    with open(path) as f:
        lines = [l for l in f if not l.startswith("#") and l.strip()]
    params = lines[0].split()
    nmax = int(params[1])
    times = np.array([float(x) for x in lines[1].split()])
    g = np.zeros((len(times), nmax + 1, nmax + 1))
    h = np.zeros_like(g)
    for l in lines[2:]:
        v = l.split()
        n, m = int(v[0]), int(v[1])
        vals = np.array([float(x) for x in v[2:]])
        if m >= 0:
            g[:, n, m] = vals
        else:
            h[:, n, -m] = vals
    return nmax, times, g, h


def coeffs_at(t, times, g, h):
    if t <= times[0]:
        i = 0
    elif t >= times[-1]:
        i = len(times) - 2
    else:
        i = int(np.searchsorted(times, t, side="right")) - 1
        i = min(i, len(times) - 2)
    w = (t - times[i]) / (times[i + 1] - times[i])
    return g[i] + w * (g[i + 1] - g[i]), h[i] + w * (h[i + 1] - h[i])


def geodetic_to_geocentric(lat_deg, h_m):
    """Returns (r in m, geocentric colatitude theta in rad, psi = geodetic − geocentric latitude)."""
    phi = math.radians(lat_deg)
    sphi, cphi = math.sin(phi), math.cos(phi)
    nu = A_WGS84 / math.sqrt(1.0 - E2 * sphi * sphi)
    rho = (nu + h_m) * cphi          # distance from the rotation axis
    z = (nu * (1.0 - E2) + h_m) * sphi
    r = math.hypot(rho, z)
    lat_gc = math.atan2(z, rho)
    return r, math.pi / 2 - lat_gc, phi - lat_gc


def schmidt_legendre(nmax, theta):
    """P[n,m](cos θ) Schmidt semi-normalised (no Condon–Shortley phase), and dP/dθ."""
    x, s = math.cos(theta), math.sin(theta)
    P = np.zeros((nmax + 1, nmax + 1))
    dP = np.zeros_like(P)
    P[0, 0] = 1.0
    for n in range(1, nmax + 1):
        # diagonal: P_n^n = sqrt((2n-1)/(2n)) s P_{n-1}^{n-1} (for n > 1); P_1^1 = s
        k = math.sqrt((2.0 * n - 1.0) / (2.0 * n)) if n > 1 else 1.0
        P[n, n] = k * s * P[n - 1, n - 1]
        dP[n, n] = k * (x * P[n - 1, n - 1] + s * dP[n - 1, n - 1])
        for m in range(0, n):
            a = (2.0 * n - 1.0) / math.sqrt(n * n - m * m)
            b = math.sqrt(((n - 1.0) ** 2 - m * m) / (n * n - m * m)) if n - 1 >= m else 0.0
            pn2 = P[n - 2, m] if n - 2 >= m else 0.0
            dpn2 = dP[n - 2, m] if n - 2 >= m else 0.0
            P[n, m] = a * x * P[n - 1, m] - b * pn2
            dP[n, m] = a * (x * dP[n - 1, m] - s * P[n - 1, m]) - b * dpn2
    return P, dP


def field_ned(t, lat_deg, lon_deg, h_m, model):
    nmax, times, G, H = model
    g, h = coeffs_at(t, times, G, H)
    r, theta, psi = geodetic_to_geocentric(lat_deg, h_m)
    lam = math.radians(lon_deg)
    P, dP = schmidt_legendre(nmax, theta)
    br = bt = bp = 0.0
    s = math.sin(theta)
    for n in range(1, nmax + 1):
        f = (R_REF / r) ** (n + 2)
        for m in range(0, n + 1):
            c, sn = math.cos(m * lam), math.sin(m * lam)
            gc = g[n, m] * c + h[n, m] * sn
            br += f * (n + 1) * gc * P[n, m]
            bt += -f * gc * dP[n, m]
            if s > 1e-15:
                bp += f * m * (g[n, m] * sn - h[n, m] * c) * P[n, m] / s
            elif m == 1:
                # limit at the geographic pole: P_n^1/sinθ → dP_n^1/dθ / cosθ
                bp += f * m * (g[n, m] * sn - h[n, m] * c) * dP[n, m] / math.cos(theta)
    # geocentric (north = −B_θ, east = B_φ, down = −B_r), rotated by ψ to geodetic
    n_gc, e, d_gc = -bt, bp, -br
    north = n_gc * math.cos(psi) + d_gc * math.sin(psi)
    down = -n_gc * math.sin(psi) + d_gc * math.cos(psi)
    return north, e, down


def derived(n, e, d):
    hh = math.hypot(n, e)
    return hh, math.sqrt(hh * hh + d * d), math.degrees(math.atan2(e, n)), math.degrees(math.atan2(d, hh))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=120)
    ap.add_argument("--check-ppigrf", action="store_true", help="compare with ppigrf (independent code)")
    args = ap.parse_args()
    model = read_shc(SHC)
    rng = np.random.default_rng(20250101)
    pts = []
    # fixed points: the poles, near-pole latitudes, epoch boundaries, range ends
    for t, lat, lon, h in [(1900.0, 90.0, 0.0, 0.0), (2030.0, -90.0, 0.0, 10000.0), (1995.0, 89.99, 45.0, 500.0),
                           (2000.0, -89.99, -120.0, 0.0), (2024.999, 0.0, 0.0, 0.0), (2025.0, 45.0, 7.0, 300.0),
                           (1997.5, 89.9, 170.0, 5000.0), (2027.25, -89.9, -10.0, 1.0)]:
        pts.append((t, lat, lon, h))
    while len(pts) < args.count:
        t = float(rng.uniform(1900.0, 2030.0))
        u = rng.uniform()
        if u < 0.15:
            lat = float(rng.uniform(85.0, 90.0)) * (1 if rng.uniform() < 0.5 else -1)
        else:
            lat = math.degrees(math.asin(float(rng.uniform(-1.0, 1.0))))
        lon = float(rng.uniform(-180.0, 360.0))
        h = float(rng.uniform(0.0, 10000.0))
        pts.append((round(t, 6), round(lat, 6), round(lon, 6), round(h, 3)))
    rows = []
    for t, lat, lon, h in pts:
        n, e, d = field_ned(t, lat, lon, h, model)
        hh, ff, dec, inc = derived(n, e, d)
        rows.append((t, lat, lon, h, n, e, d, hh, ff, dec, inc))
    if args.check_ppigrf:
        import datetime
        import ppigrf
        worst = 0.0
        for t, lat, lon, h, n, e, d, *_ in rows:
            if abs(lat) > 89.999:
                continue
            # ppigrf interpolates linearly in *datetime* between the epochs (so a 5-year
            # interval with 2 leap days weighs differently from decimal years); give it
            # the datetime with the same interpolation weight as decimal year t.
            times = model[1]
            i = min(max(int(np.searchsorted(times, t, side="right")) - 1, 0), len(times) - 2)
            w = (t - times[i]) / (times[i + 1] - times[i])
            t0 = datetime.datetime(int(times[i]), 1, 1)
            t1 = datetime.datetime(int(times[i + 1]), 1, 1)
            when = t0 + (t1 - t0) * w
            be, bn, bu = ppigrf.igrf(lon, lat, h / 1000.0, when)
            dn = abs(float(np.ravel(bn)[0]) - n)
            de = abs(float(np.ravel(be)[0]) - e)
            dd = abs(float(np.ravel(bu)[0]) + d)
            worst = max(worst, dn, de, dd)
        print(f"max |this − ppigrf| over {len(rows)} points: {worst:.6f} nT", file=sys.stderr)
    with open(OUT, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        f.write("# IGRF-14 reference values from scripts/make_igrf_vectors.py (independent of GeographicLib)\n")
        w.writerow(["decimal_year", "lat_deg", "lon_deg", "alt_m", "north_nT", "east_nT", "down_nT",
                    "horizontal_nT", "total_nT", "declination_deg", "inclination_deg"])
        for r in rows:
            w.writerow([repr(r[0]), repr(r[1]), repr(r[2]), repr(r[3])] + [f"{x:.6f}" for x in r[4:9]] +
                       [f"{x:.8f}" for x in r[9:]])
    print(f"wrote {OUT} ({len(rows)} points)", file=sys.stderr)


if __name__ == "__main__":
    main()
