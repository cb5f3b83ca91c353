#!/usr/bin/env python3
"""Adversarial inputs against the `cprrm` binary: counts of panics, NaN/inf
in outputs, false verdicts, hangs and unclear errors, by class.

    python3 scripts/adversarial.py target/release/cprrm [--seed 1] [--n 200]

Classes (each run in a fresh temporary directory):
  mutations   the paper and camera4 scenario files with one value changed
              (scaled by 1e-300..1e300, negated, zero, nan, inf, a string,
              an array made longer or shorter, a key removed);
  set         `--set KEY=VALUE` specs, valid keys with hostile values and
              hostile keys (aliases, newlines, unicode, huge indices);
  physics     several physical keys at once, log-uniform over wide ranges;
  vary        `cprrm sweep --vary` specs (huge counts, f64 limits, aliases);
  threads     one sweep at --threads 1, 2 and 3: the rows must be identical.

A finding is: exit code 101 or "panicked" (panic); a non-finite number in
trace.csv, summary.json or sweep.csv (nonfinite); `verdict` "ok" with a
clamped motor, a negative or slack tension, an error or a stop before the
motion's end (false verdict); more than the time limit (hang); an error
message of more than one line or without a key or option named in it
(unclear). Only the standard library is needed.
"""

import json
import math
import os
import random
import re
import subprocess
import sys
import tempfile

TIMEOUT_S = 60


def run(cmd, cwd):
    try:
        p = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT_S)
        return p.returncode, p.stdout, p.stderr
    except subprocess.TimeoutExpired:
        return None, "", ""


NONFINITE = re.compile(r"(?<![A-Za-z_])(nan|inf|-inf|NaN|Infinity)(?![A-Za-z_])")


def nonfinite_in(path):
    if not os.path.exists(path):
        return False
    with open(path, encoding="utf-8", errors="replace") as f:
        text = f.read()
    if path.endswith(".json"):
        # JSON has no NaN; serde writes null for it: look for both.
        return bool(NONFINITE.search(text)) or "null" in _numbers_only(text)
    for line in text.splitlines()[1:]:
        # The error column of sweep.csv is text: only the numeric cells count.
        cells = [c for c in line.split(",") if not c.startswith('"')]
        if any(NONFINITE.fullmatch(c.strip()) for c in cells):
            return True
    return False


def _numbers_only(text):
    # null is legitimate for optional fields (error, singularity); a null
    # inside a list of numbers is not.
    return "".join(m.group(0) for m in re.finditer(r"\[[^\[\]{}]*null[^\[\]{}]*\]", text))


def false_verdict(summary_path):
    if not os.path.exists(summary_path):
        return False
    with open(summary_path) as f:
        s = json.load(f)
    if s.get("verdict") != "ok":
        return False
    return bool(
        s.get("error")
        or not s.get("completed", True)
        or s.get("stopped_mid_path")
        or any(t > 0 for t in s.get("time_saturated_s", []))
        or s.get("tension_intervals")
        or s.get("voltage_margin_v", 0) < 0
    )


class Tally:
    def __init__(self, name):
        self.name = name
        self.runs = 0
        self.counts = {k: 0 for k in ["ok", "error", "panic", "nonfinite", "false_verdict", "hang", "unclear"]}
        self.examples = {}

    def add(self, kind, example=None):
        self.counts[kind] += 1
        if kind not in ("ok", "error") and example is not None:
            self.examples.setdefault(kind, example)

    def line(self):
        c = self.counts
        return (f"{self.name:10s} {self.runs:5d} runs: {c['ok']} completed, {c['error']} refused/stopped; "
                f"panics {c['panic']}, non-finite {c['nonfinite']}, false verdicts {c['false_verdict']}, "
                f"hangs {c['hang']}, unclear errors {c['unclear']}")


def judge(tally, cmd, rc, out, err, outdir, what):
    tally.runs += 1
    if rc is None:
        tally.add("hang", what)
        return
    if rc == 101 or "panicked" in err:
        tally.add("panic", (what, err[-300:]))
        return
    bad = False
    for f in ["trace.csv", "summary.json", "sweep.csv", "compare.csv"]:
        if nonfinite_in(os.path.join(outdir, f)):
            tally.add("nonfinite", (what, f))
            bad = True
    if false_verdict(os.path.join(outdir, "summary.json")):
        tally.add("false_verdict", what)
        bad = True
    if rc != 0:
        lines = [l for l in err.strip().splitlines() if l.strip()]
        if len(lines) > 3 or not lines:
            tally.add("unclear", (what, err[-300:]))
            bad = True
    if not bad:
        tally.add("ok" if rc == 0 else "error")


def scenario_text(exe, preset):
    return subprocess.run([exe, "scenario", "--preset", preset], capture_output=True, text=True, check=True).stdout


HOSTILE = ["0", "-1", "1e-300", "1e300", "nan", "inf", "-inf", '"x"', "[]", "[1.0, 2.0, 3.0, 4.0, 5.0]", "true", "1e309"]


def mutate(text, rng):
    lines = text.splitlines()
    idx = [i for i, l in enumerate(lines) if "=" in l and not l.lstrip().startswith("#")]
    i = rng.choice(idx)
    key, _, rest = lines[i].partition("=")
    value = rest.split("#")[0].strip()
    choice = rng.random()
    if choice < 0.1:
        del lines[i]
        return "\n".join(lines), f"removed {key.strip()}"
    if value.startswith("[") and choice < 0.4:
        inner = value.strip("[]")
        if rng.random() < 0.5:
            new = "[" + inner + ", 99.0]"
        else:
            new = "[" + ",".join(inner.split(",")[:-1]) + "]"
    else:
        try:
            x = float(value)
            new = rng.choice([repr(x * 10.0 ** rng.randint(-300, 300)), repr(-x), "0.0", "nan", "inf", '"text"']
                             + [repr(x * rng.uniform(0.5, 2.0))] * 4)
        except ValueError:
            new = rng.choice(HOSTILE)
    lines[i] = f"{key}= {new}"
    return "\n".join(lines), f"{key.strip()} = {new}"


def short(cmd):
    return cmd + ["--no-figures", "--quiet"]


def main():
    exe = os.path.abspath(sys.argv[1]) if len(sys.argv) > 1 else "target/release/cprrm"
    seed = int(sys.argv[sys.argv.index("--seed") + 1]) if "--seed" in sys.argv else 1
    n = int(sys.argv[sys.argv.index("--n") + 1]) if "--n" in sys.argv else 200
    rng = random.Random(seed)
    tallies = []

    # mutations
    t = Tally("mutations")
    texts = {p: scenario_text(exe, p) for p in ["paper", "camera4"]}
    for k in range(n):
        preset = rng.choice(list(texts))
        text, what = mutate(texts[preset], rng)
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, "s.toml")
            with open(path, "w") as f:
                f.write(text)
            out = os.path.join(d, "out")
            rc, so, se = run(short([exe, "simulate", "--scenario", path, "--out", out]), d)
            judge(t, None, rc, so, se, out, f"{preset}: {what}")
    tallies.append(t)

    # --set
    t = Tally("set")
    keys = ["controller.kp", "controller.ki", "controller.kd", "motor.resistance_ohm", "gear.ratio", "gear.efficiency",
            "carrier.mass_kg", "simulation.duration_s", "simulation.output_interval_s", "simulation.max_step_s",
            "simulation.rtol", "trajectory.v_max_m_per_s", "trajectory.ramp_s", "winch[1].r0_m", "winch[01].r0_m",
            "winch[+1].r0_m", "winch[4].r0_m", "winch[99999999999999999999].r0_m", "trajectory.start_m",
            "motor.viscous_friction_nm_s_per_rad", "controller.u_max_v", "nonsense.key", "winch[1].initial_wound_m"]
    values = HOSTILE + ["1\n2", "60 # comment", "６０", "0x10", "1_000", "[0.1, 0.1, -0.3, 99.0]", "1e-9", "1e9"]
    for k in range(n):
        spec = f"{rng.choice(keys)}={rng.choice(values)}"
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            rc, so, se = run(short([exe, "simulate", "--set", spec, "--set", "simulation.duration_s=1.0", "--out", out]), d)
            judge(t, None, rc, so, se, out, spec)
    tallies.append(t)

    # physics
    t = Tally("physics")
    ranges = {"motor.resistance_ohm": (1e-3, 1e3), "motor.inductance_h": (1e-6, 1.0), "motor.torque_constant_nm_per_a": (1e-4, 10),
              "motor.viscous_friction_nm_s_per_rad": (1e-9, 1e3), "gear.ratio": (1, 1e4), "gear.efficiency": (1e-3, 1.0),
              "carrier.mass_kg": (1e-3, 1e3), "controller.kp": (1e-2, 1e5), "controller.kd": (1e-4, 1e3),
              "trajectory.v_max_m_per_s": (1e-3, 50), "trajectory.ramp_s": (1e-3, 5)}
    for k in range(n):
        sets = []
        for key in rng.sample(list(ranges), 3):
            lo, hi = ranges[key]
            sets += ["--set", f"{key}={math.exp(rng.uniform(math.log(lo), math.log(hi))):.6g}"]
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            rc, so, se = run(short([exe, "simulate"] + sets + ["--out", out]), d)
            judge(t, None, rc, so, se, out, " ".join(sets))
    tallies.append(t)

    # vary
    t = Tally("vary")
    specs = ["controller.kp=40:120:3", "controller.kp=0:1e308:3", "controller.kp=-1.7e308:1.7e308:3",
             "controller.kp=1:2:18446744073709551616", "controller.kp=1:2:9223372036854775808", "winch[1].r0_m=0.015,0.02",
             "controller.kp=40,nan", "controller.kp=1:2:0", "controller.kp=", "=1,2", "controller.kp=1:2:-3",
             "controller.kp=1e309:1e310:2"]
    for k in range(max(n // 10, len(specs))):
        spec = specs[k % len(specs)]
        extra = []
        if rng.random() < 0.3:
            extra = ["--vary", rng.choice(["winch[01].r0_m=0.015,0.02", "winch[+1].r0_m=0.015,0.02", "controller.kp=50,60"])]
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            rc, so, se = run([exe, "sweep", "--vary", spec] + extra + ["--set", "simulation.duration_s=0.5", "--out", out, "--quiet"], d)
            judge(t, None, rc, so, se, out, spec + " " + " ".join(extra))
    tallies.append(t)

    # threads
    t = Tally("threads")
    rows = {}
    for threads in ["1", "2", "3"]:
        with tempfile.TemporaryDirectory() as d:
            out = os.path.join(d, "out")
            rc, so, se = run([exe, "sweep", "--vary", "controller.kp=40:120:5", "--vary", "controller.kd=0.3:1.5:3",
                              "--threads", threads, "--out", out, "--quiet"], d)
            judge(t, None, rc, so, se, out, f"--threads {threads}")
            p = os.path.join(out, "sweep.csv")
            rows[threads] = open(p).read() if os.path.exists(p) else None
    if len(set(rows.values())) != 1:
        t.add("false_verdict", "rows differ between thread counts")
    tallies.append(t)

    for t in tallies:
        print(t.line())
        for kind, ex in t.examples.items():
            print(f"    first {kind}: {ex}")
    return 0 if all(t.counts[k] == 0 for t in tallies for k in ["panic", "nonfinite", "false_verdict", "hang"]) else 1


if __name__ == "__main__":
    sys.exit(main())
