#!/usr/bin/env python3
"""Validates params files written by the built `magcal calibrate` against
docs/params.schema.json with a real JSON Schema validator (python3-jsonschema).

Run by ctest (test params_schema_valid, tests/CMakeLists.txt):
    validate_params_schema.py --cli build/bin/magcal \
        --schema docs/params.schema.json --work build/tests/tmp/params_schema

Cases (all on logs simulated by `magcal simulate`, so nothing is hard-coded):
  - a walk that passes (`--fit auto`, exit 0, "passed": true);
  - the same walk with every `--fit` kind, written with `--force` where the
    quality checks reject it (sphere/ellipsoid on a walk);
  - a walk that turns too little, calibrated with `--force`: exit 5 and
    "passed": false;
  - the calibrations in `magcal monitor`'s events on the passing walk;
and negative cases, so the test can fail: copies of a valid file with a wrong
type, a missing required key, an unknown key or a wrong array length must NOT
validate.

Exit codes: 0 all good, 1 a check failed, 77 python3-jsonschema is not
installed (ctest reports the test as skipped; install it with
`apt-get install python3-jsonschema` or scripts/deps.sh).
"""
import argparse
import copy
import json
import pathlib
import shutil
import subprocess
import sys

SKIP = 77

try:
    import jsonschema
    from jsonschema import validators
except ImportError:
    print("SKIP: python3-jsonschema is not installed "
          "(apt-get install python3-jsonschema, or scripts/deps.sh); "
          "params files not validated against docs/params.schema.json")
    sys.exit(SKIP)

WHERE = ["--lat", "51.08", "--lon", "-114.13", "--alt", "1100", "--date", "2026-06-01"]
failures = []


def fail(msg):
    failures.append(msg)
    print("FAIL: " + msg)


def run(cli, args):
    p = subprocess.run([cli] + args, capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr


def simulate(cli, work, name, extra):
    out = work / (name + ".csv")
    code, _, err = run(cli, ["simulate"] + WHERE + extra + ["-o", str(out)])
    if code != 0:
        raise SystemExit("magcal simulate failed (%d): %s" % (code, err))
    return out


def errors_of(validator, doc):
    return sorted(validator.iter_errors(doc), key=lambda e: list(e.absolute_path))


def check_valid(validator, path, doc, label):
    errs = errors_of(validator, doc)
    if errs:
        for e in errs:
            loc = "/".join(str(x) for x in e.absolute_path) or "(root)"
            fail("%s (%s): %s: %s" % (label, path, loc, e.message))
    else:
        print("ok   %-40s valid (fit %s, passed %s)" % (label, doc.get("fit"), doc.get("passed")))


def check_invalid(validator, doc, label):
    errs = errors_of(validator, doc)
    if not errs:
        fail("negative case '%s' validated, but the schema must reject it" % label)
    else:
        msg = errs[0].message
        print("ok   %-40s rejected: %s" % ("negative: " + label, msg if len(msg) <= 100 else msg[:97] + "..."))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cli", required=True, help="the built magcal binary")
    ap.add_argument("--schema", required=True, help="docs/params.schema.json")
    ap.add_argument("--work", required=True, help="scratch directory (re-created)")
    a = ap.parse_args()

    schema = json.loads(pathlib.Path(a.schema).read_text(encoding="utf-8"))
    cls = validators.validator_for(schema)
    cls.check_schema(schema)  # the schema itself is valid for its $schema draft
    validator = cls(schema)
    print("validator: jsonschema %s" % cls.__name__)

    work = pathlib.Path(a.work)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)

    # A walk that passes with the default automatic model choice.
    walk = simulate(a.cli, work, "walk",
                    ["--scenario", "dangling", "--seed", "3", "--duration-s", "40", "--heading-turn-deg", "120"])
    passed_path = work / "params_auto.json"
    code, _, err = run(a.cli, ["calibrate", str(walk), "-o", str(passed_path)])
    if code != 0:
        fail("calibrate --fit auto on the good walk exited %d (expected 0): %s" % (code, err.strip()))
    passed_doc = json.loads(passed_path.read_text(encoding="utf-8"))
    if passed_doc.get("passed") is not True:
        fail("the good walk's params file has passed = %r, expected true" % passed_doc.get("passed"))
    check_valid(validator, passed_path, passed_doc, "auto, passed")

    # Every --fit kind (forced when the quality checks reject it).
    for kind in ["diagonal", "affine", "bias", "sphere", "ellipsoid"]:
        path = work / ("params_%s.json" % kind)
        code, _, err = run(a.cli, ["calibrate", str(walk), "-o", str(path), "--fit", kind, "--force"])
        if code not in (0, 5) or not path.exists():
            fail("calibrate --fit %s --force exited %d without a params file: %s" % (kind, code, err.strip()))
            continue
        doc = json.loads(path.read_text(encoding="utf-8"))
        if doc.get("passed") is not (code == 0):
            fail("--fit %s: exit %d but passed = %r" % (kind, code, doc.get("passed")))
        check_valid(validator, path, doc, "--fit %s (exit %d)" % (kind, code))

    # A rejected calibration written with --force: exit 5, "passed": false.
    short = simulate(a.cli, work, "short",
                     ["--scenario", "dangling", "--seed", "5", "--duration-s", "30", "--heading-turn-deg", "30"])
    forced_path = work / "params_forced.json"
    code, _, err = run(a.cli, ["calibrate", str(short), "-o", str(forced_path), "--force"])
    if code != 5:
        fail("calibrate --force on the short walk exited %d (expected 5, rejected)" % code)
    if not forced_path.exists():
        fail("calibrate --force did not write %s" % forced_path)
    else:
        forced_doc = json.loads(forced_path.read_text(encoding="utf-8"))
        if forced_doc.get("passed") is not False:
            fail("the forced params file has passed = %r, expected false" % forced_doc.get("passed"))
        if not any(c.get("passed") is False for c in forced_doc.get("checks", [])):
            fail("the forced params file lists no failed check")
        check_valid(validator, forced_path, forced_doc, "--force, rejected")

    # `magcal monitor`: every calibration in its events (params, candidate) is a
    # params document from the same writer.
    events_path = work / "events.jsonl"
    code, _, err = run(a.cli, ["monitor", str(walk), "-o", str(events_path), "--quiet"])
    if code != 0 or not events_path.exists():
        fail("monitor on the good walk exited %d without events: %s" % (code, err.strip()))
    else:
        docs = []
        for line in events_path.read_text(encoding="utf-8").splitlines():
            e = json.loads(line)
            docs += [(e["event"], e[k]) for k in ("params", "candidate") if k in e]
        if not any(ev == "calibrated" for ev, _ in docs):
            fail("monitor on the good walk emitted no calibrated event with params")
        for ev, doc in docs:
            check_valid(validator, events_path, doc, "monitor %s event" % ev)

    # Negative cases: the schema must reject each of these.
    def mutated(fn):
        d = copy.deepcopy(passed_doc)
        fn(d)
        return d

    check_invalid(validator, mutated(lambda d: d.update(bias="-10.9 -59.8 -10.9")), "bias is a string")
    check_invalid(validator, mutated(lambda d: d.update(passed="true")), "passed is a string")
    check_invalid(validator, mutated(lambda d: d["soft_iron"][1].__setitem__(0, None)), "soft_iron element is null")
    check_invalid(validator, mutated(lambda d: d["coverage"].update(samples=12.5)), "coverage.samples not integer")
    check_invalid(validator, mutated(lambda d: d.pop("soft_iron")), "soft_iron missing")
    check_invalid(validator, mutated(lambda d: d["bias"].pop()), "bias has 2 elements")
    check_invalid(validator, mutated(lambda d: d.update(fit="quadric")), "fit not a FitKind")
    check_invalid(validator, mutated(lambda d: d.update(unit="nT")), "unit is not uT")
    check_invalid(validator, mutated(lambda d: d.update(bias_uT=[0, 0, 0])), "unknown key")
    check_invalid(validator, mutated(lambda d: d.update(fit="affine", scale=[1, 1, 1])), "scale on an affine fit")

    if failures:
        print("%d failure(s)" % len(failures))
        return 1
    print("all params files valid; all negative cases rejected")
    return 0


if __name__ == "__main__":
    sys.exit(main())
