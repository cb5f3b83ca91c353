"""The paper's case study from Python: one run, a 9-point sweep of the
proportional gain, and a PID written in Python run at 1 kHz.

    pip install ./crates/cprrm-py     # once (needs a Rust toolchain)
    python examples/python/case_study.py [--out DIR]

Headless: the plots are written as PNG files with matplotlib's Agg backend
when matplotlib is installed, and skipped with a message otherwise. The
run's own figures (the CLI's figures 3-19) are always written, as SVG.
"""

import argparse
import os
import time

import numpy as np

import cprrm


def python_pid(kp=75.5, ki=10.5, kd=0.9, u_max=12.0, h=1e-3):
    """The paper's PID on the winch angles as a sampled-data controller:
    u = kp e + ki z + kd edot [V] clamped to +-u_max, with conditional
    integration (z += h e unless clamped in the direction of e)."""
    z = None

    def control(t, measured, reference):
        nonlocal z
        e = reference["theta"] - measured["theta"]          # [rad]
        edot = reference["thetadot"] - measured["thetadot"]  # [rad/s]
        if z is None:
            z = np.zeros_like(e)
        v = kp * e + ki * z + kd * edot
        clamped = np.abs(v) > u_max
        z = z + np.where(clamped & (e * v > 0), 0.0, h * e)
        return np.clip(v, -u_max, u_max)

    return control


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/python_case_study", help="output directory")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)

    # 1. The case study.
    s = cprrm.Scenario.preset("paper")
    r = cprrm.simulate(s)
    print(r.summary_text())
    print(f"simulated in {r.elapsed_s * 1e3:.1f} ms (Rust)")
    for stem, svg in r.figures("svg").items():
        with open(os.path.join(args.out, stem + ".svg"), "wb") as f:
            f.write(svg)

    # 2. A 9-point sweep of the proportional gain, in parallel in Rust.
    kps = list(np.linspace(40, 120, 9))
    t0 = time.perf_counter()
    sw = cprrm.sweep(s, vary={"controller.kp": kps})
    dt = time.perf_counter() - t0
    print(f"sweep: {len(kps)} runs in {dt:.2f} s")
    for kp, e, u in zip(sw["controller.kp"], sw["max_position_error_m"], sw["max_abs_voltage_v"]):
        print(f"  kp = {kp:6.1f} V/rad: max |p_ref - p| = {e * 1e3:.3f} mm, max |u| = {u:.2f} V")

    # 3. A PID written in Python, at 1 kHz, against the Rust one.
    s1k = s.copy()
    s1k.set("controller.period_s", 0.001)
    rust = cprrm.simulate(s1k)
    t0 = time.perf_counter()
    mine = cprrm.simulate(s1k, controller=python_pid())
    wall = time.perf_counter() - t0
    diff = max(np.max(np.abs(rust.trace[k] - mine.trace[k])) for k in "xyz")
    print(
        f"Python PID at 1 kHz: {mine.controller_calls} calls in {wall:.2f} s "
        f"({(wall - rust.elapsed_s) / mine.controller_calls * 1e6:.1f} us per call over the Rust run); "
        f"largest position difference to the Rust sampled PID {diff:.2e} m"
    )

    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: skipping the plots (pip install matplotlib)")
        print(f"wrote the figures of the run to {args.out}")
        return

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    ax[0].plot(sw["controller.kp"], np.asarray(sw["max_position_error_m"]) * 1e3, "o-")
    ax[0].set_ylabel("max |p_ref - p| [mm]")
    ax[1].plot(sw["controller.kp"], sw["max_abs_voltage_v"], "o-")
    ax[1].set_ylabel("max |u| [V]")
    ax[1].set_xlabel("controller.kp [V/rad]")
    fig.suptitle("Sweep of the proportional gain (paper case study)")
    fig.savefig(os.path.join(args.out, "sweep_kp.png"), dpi=100)

    fig, ax = plt.subplots(figsize=(7, 4))
    t = mine.trace["t"]
    for i in (1, 2, 3):
        ax.plot(t, mine.trace[f"u{i}"], label=f"u{i} (Python PID)")
        ax.plot(t, rust.trace[f"u{i}"], "k:", lw=0.8)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("voltage [V]")
    ax.legend()
    ax.set_title("Python PID at 1 kHz (dotted: the Rust sampled PID)")
    fig.savefig(os.path.join(args.out, "python_pid.png"), dpi=100)
    print(f"wrote the figures and plots to {args.out}")


if __name__ == "__main__":
    main()
