"""The worked example of docs/identify.md: a synthetic hammer test → the identified law.

Run: ``python scripts/identify_example.py [OUT_DIR]`` (default docs/images). Writes
``identify-record.csv`` (the synthetic record) in the current directory and
``OUT_DIR/identify.png`` (the record, the identified response and the residual), and
prints what docs/identify.md quotes.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import flangedyn as fd
from flangedyn.identify import identify
from flangedyn.record import Record, model_channel, write_record_csv


def main(out_dir: Path) -> None:
    # the joint under test: the article's bilinear flange (Fig. 22) with 2 % damping,
    # hit at t0 = 0.05 s; two channels: the rotation and an accelerometer at 1.2 m
    base = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear"))
    truth = fd.System(1000.0, 2500.0, 1.0, base.spring, damping=base.damping_for_ratio(0.02))
    t = np.linspace(0.0, 1.0, 2000)
    after = t >= 0.05
    run = fd.simulate(truth, theta_dot0=1.0, t_eval=t[after] - 0.05)
    rng = np.random.default_rng(2026)
    channels = {}
    for name in ("theta", "accel@1.2"):
        y = np.zeros(t.size)
        y[after] = model_channel(run, name)
        channels[name] = y + 0.02 * y.std() * rng.standard_normal(t.size)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_record_csv("identify-record.csv", t, channels)
    record = Record(t, channels)

    known = fd.System(1000.0, 2500.0, 1.0, fd.make_spring("bilinear"))
    res = identify(record, known, fit=("a", "b", "damping", "theta_dot0", "t0"))
    print(json.dumps({k: res.as_dict()[k] for k in ("estimates", "interval95", "rms",
                                                      "r2", "warnings", "n_simulations")},
                     indent=1))
    print(f"seconds: {res.seconds:.2f}")
    auto = identify(record, known, fit=("damping", "theta_dot0", "t0"), model="auto")
    for c in auto.candidates:
        print(f"{c['model']:>9}: BIC {c['bic']:.1f}")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for ax, name, unit in ((axes[0], "theta", "rad"), (axes[1], "accel@1.2", "m/s²")):
        ax.plot(t, record.channels[name], ".", ms=2, color="0.6", label="record (2 % noise)")
        ax.plot(t, res.fitted[name], lw=1, color="C3", label="identified model")
        ax.set_ylabel(f"{name} [{unit}]")
        ax.legend(loc="upper right", fontsize=8)
    for name, colour in (("theta", "C0"), ("accel@1.2", "C1")):
        e = (res.fitted[name] - record.channels[name]) / record.channels[name].std()
        axes[2].plot(t, e, lw=0.5, color=colour, label=name)
    axes[2].set_ylabel("residual / channel std")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(loc="upper right", fontsize=8)
    est = res.estimates
    axes[0].set_title(f"identified: a = {est['a'] / 1e6:.3f}e6, b = {est['b'] / 1e6:.3f}e6 "
                      f"N/m, ζ = {100 * est['zeta']:.2f} %, θ̇0 = {est['theta_dot0']:.3f} "
                      f"rad/s, t0 = {est['t0'] * 1e3:.2f} ms", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / "identify.png", dpi=110)
    from PIL import Image   # a palette PNG: small enough for a repository
    img = Image.open(out_dir / "identify.png").convert("RGB")
    img.quantize(colors=128, method=Image.Quantize.MEDIANCUT,
                 dither=Image.Dither.NONE).save(out_dir / "identify.png", optimize=True)


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/images"))
