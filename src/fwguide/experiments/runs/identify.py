"""`fwguide identify`: the JSBSim bank loop's step response and its kinematic τ_φ."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fwguide.atomic import write_atomic, write_json_atomic
from fwguide.plants.identification import BankIdentification, identify_bank_response


def identify_to(aircraft: str, airspeed_mps: float, step_deg: float, out_dir: Path) -> tuple[BankIdentification, list[Path]]:
    result = identify_bank_response(aircraft, float(airspeed_mps), float(step_deg))
    time_s = np.asarray(result.time_s)
    bank = np.asarray(result.bank_deg)
    every = max(1, int(round(0.01 / (time_s[1] - time_s[0])))) if time_s.size > 1 else 1
    data = {**result.summary(), "response": {"time_s": time_s[::every].tolist(), "bank_deg": bank[::every].tolist()}}
    out_dir.mkdir(parents=True, exist_ok=True)
    written = [write_json_atomic(out_dir / "identification.json", data),
               write_atomic(out_dir / "identification.png", lambda tmp: _plot(result, tmp))]
    return result, written


def _plot(result: BankIdentification, target: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    time_s = np.asarray(result.time_s)
    bank = np.asarray(result.bank_deg)
    fig, ax = plt.subplots(figsize=(8, 4.5), constrained_layout=True)
    ax.plot(time_s, bank, label=f"JSBSim {result.aircraft} at {result.airspeed_mps:g} m/s")
    lag = bank[0] + (result.step_deg - bank[0]) * (1.0 - np.exp(-time_s / result.roll_time_constant_s))
    ax.plot(time_s, lag, "--", label=f"first-order lag τ_φ = {result.roll_time_constant_s:.3f} s")
    ax.axhline(result.step_deg, color="k", lw=0.5)
    ax.axvline(result.t63_s, color="grey", lw=0.5)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("bank [deg]")
    ax.set_title(f"bank step {result.step_deg:g}°: t63 {result.t63_s:.2f} s, overshoot {result.overshoot_percent:.1f} %, "
                 f"settling (5 %) {result.settling_time_s:.2f} s")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(target, format="png", dpi=110)
    plt.close(fig)
