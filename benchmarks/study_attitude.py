#!/usr/bin/env python3
"""Attitude in the beam correction: the level model against the rolled one (docs/pose.md).

1. A simulated survey whose vehicle rolls up to +-5 deg (sinusoid, 7 s), speckle and all.
   Because the reflectivity map is known, each canonical bin is divided by the reflectivity
   under it (bins and map cells are both 0.05 m), which leaves only what the correction got
   wrong: ``recovery`` is the median |c / (gain x reflectivity) - 1|; ``balance`` the median
   over pings of |ln(port mean / starboard mean)| of that ratio; ``evenness`` the
   coefficient of variation over 5 deg incidence bins (sss-canonical evenness) of the raw
   canonical values and of the ratio.
2. The real XTF (test/data/xtf, roll -2.4 .. 3.9 deg): evenness of every law with
   ``use_attitude`` false and true, and the port/starboard balance of the default law.

Prints the tables; ``--figures DIR`` writes the PNGs docs/pose.md shows.

    .venv/bin/python benchmarks/study_attitude.py [--figures docs/img]
"""

from __future__ import annotations

import argparse
import warnings
from pathlib import Path

import numpy as np

from sss_canonical_ros.core.pipeline import TransformSet
from sss_canonical_ros.evaluation.evenness import AngleProfile, measure_evenness
from sss_canonical_ros.io.survey import SurveySource
from sss_canonical_ros.sim import SurveyOptions, simulate_survey
from sss_canonical_ros.sim.forward import side_cells
from sss_canonical_ros.sim.survey import canonical_config

XTF = Path(__file__).resolve().parent.parent / "test" / "data" / "xtf" / "scotsman-iver2.xtf"
OPTIONS = SurveyOptions(lines=2, pings=700, samples=1024, slant_range=40.0, altitudes=(7.0, 10.0),
                        roll_amplitude_deg=5.0, roll_period_s=7.0, blocks=20, seed=0)


def _ratio(survey, line, canonical: np.ndarray) -> np.ndarray:
    """Canonical / (gain x full scale x reflectivity under each bin), display order."""
    m = canonical.shape[1] // 2
    column = survey.seafloor.column_of(line.offset)
    out = np.empty_like(canonical, dtype=np.float64)
    for side in (0, 1):
        refl, _ = side_cells(survey.seafloor, column, side, m)
        refl = refl[: canonical.shape[0]].astype(np.float64) * (
            survey.gain * survey.options.full_scale)
        if side == 0:
            out[:, :m] = canonical[:, :m] / refl[:, ::-1]
        else:
            out[:, m:] = canonical[:, m:] / refl
    return out


def _balance(rows: np.ndarray) -> np.ndarray:
    m = rows.shape[1] // 2
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.log(np.nanmean(rows[:, :m], axis=1) / np.nanmean(rows[:, m:], axis=1))


def _evenness(grid, rows: np.ndarray, alts: np.ndarray, nadir: float) -> float:
    profile = AngleProfile(grid, nadir)
    profile.add(rows.astype(np.float32), alts)
    return float(profile.coefficient_of_variation)


def simulated(figures: Path | None) -> None:
    assert OPTIONS.map_resolution == OPTIONS.ground_resolution
    survey = simulate_survey(OPTIONS)
    cfg = canonical_config(OPTIONS)
    results: dict[str, dict[str, list]] = {"level": {}, "rolled": {}}
    for line in survey.lines:
        for model in results:
            ts = TransformSet(cfg)
            rolls = line.rolls_deg if model == "rolled" else None
            c = ts(line.raw, line.altitudes, cfg.slant_resolution, rolls)
            ratio = _ratio(survey, line, c)
            r = results[model]
            r.setdefault("recovery", []).append(np.nanmedian(np.abs(ratio - 1.0)))
            r.setdefault("balance", []).append(_balance(ratio))
            r.setdefault("evenness", []).append(_evenness(ts.grid, c, line.altitudes,
                                                          cfg.nadir_angle_deg))
            r.setdefault("evenness_ratio", []).append(_evenness(ts.grid, ratio, line.altitudes,
                                                                cfg.nadir_angle_deg))
            r.setdefault("ratio", []).append(ratio)
    rolls = np.concatenate([ln.rolls_deg for ln in survey.lines])
    print(f"simulated survey: {OPTIONS.lines} lines x {OPTIONS.pings} pings x 2x"
          f"{OPTIONS.samples}, roll +-{OPTIONS.roll_amplitude_deg:g} deg over "
          f"{OPTIONS.roll_period_s:g} s, law {OPTIONS.law}, speckle {OPTIONS.speckle_looks:g} "
          f"looks, seed {OPTIONS.seed}")
    header = (f"{'model':>7} | {'recovery':>8} | {'balance':>7} | {'balance |roll|>3':>16} | "
              f"{'evenness':>8} | {'evenness of ratio':>17}")
    print(header)
    print("-" * len(header))
    for model, r in results.items():
        b = np.concatenate(r["balance"])
        print(f"{model:>7} | {np.mean(r['recovery']):8.4f} | {np.nanmedian(np.abs(b)):7.4f} | "
              f"{np.nanmedian(np.abs(b[np.abs(rolls) > 3])):16.4f} | "
              f"{np.mean(r['evenness']):8.4f} | {np.mean(r['evenness_ratio']):17.4f}")
    if figures is None:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110)
    for model, colour in (("level", "tab:red"), ("rolled", "tab:blue")):
        b = np.concatenate(results[model]["balance"])
        ax.plot(rolls, b, ".", ms=2.5, color=colour, label=f"{model} beam model")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("roll, deg (REP 103: + lowers starboard)")
    ax.set_ylabel("ln(port / starboard)")
    ax.set_title("Simulated survey: port/starboard balance per ping")
    ax.legend(markerscale=4)
    fig.tight_layout()
    fig.savefig(figures / "attitude_sim_balance.png")
    plt.close(fig)

    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.4), dpi=110, sharey=True)
    m = results["level"]["ratio"][0].shape[1] // 2
    g = (np.arange(m) + 0.5) * cfg.ground_resolution
    line_rolls = survey.lines[0].rolls_deg
    for ax, (name, sel) in zip(axes, (("roll > +3 deg", line_rolls > 3),
                                      ("roll < -3 deg", line_rolls < -3)), strict=True):
        for model, style in (("level", "--"), ("rolled", "-")):
            ratio = results[model]["ratio"][0][sel]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # the nadir bins: no data
                port = np.nanmean(ratio[:, :m][:, ::-1], axis=0)
                starboard = np.nanmean(ratio[:, m:], axis=0)
            ax.plot(g, port, style, color="tab:orange", lw=1, label=f"port, {model}")
            ax.plot(g, starboard, style, color="tab:green", lw=1, label=f"starboard, {model}")
        ax.axhline(1.0, color="0.5", lw=0.8)
        ax.set_title(f"line 0, {name}")
        ax.set_xlabel("ground range, m")
    axes[0].set_ylabel("canonical / (gain x reflectivity)")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figures / "attitude_sim_profile.png")
    plt.close(fig)


def real(figures: Path | None) -> None:
    print(f"\nreal XTF {XTF.name}: evenness (CV over incidence bins, lower is more even)")
    reports = {flag: measure_evenness(SurveySource(XTF, {"use_attitude": flag}))
               for flag in (False, True)}
    laws = list(reports[False].cv)
    header = f"{'use_attitude':>12} | " + " | ".join(f"{law:>8}" for law in laws)
    print(header)
    print("-" * len(header))
    for flag, rep in reports.items():
        print(f"{str(flag).lower():>12} | " + " | ".join(f"{rep.cv[law]:8.4f}" for law in laws))

    from sss_canonical_ros.io.survey import Survey

    with Survey(XTF) as survey:
        pings = [p for p in survey if p.ok]
    rows = np.stack([p.row for p in pings])
    alts = np.array([p.altitude for p in pings])
    roll = np.array([p.pose.roll_deg for p in pings])
    dr = float(pings[0].slant_resolution)
    cfg = survey.pipeline.config_for(dr)
    balance = {}
    for model, rolls in (("level", None), ("rolled", roll)):
        c = TransformSet(cfg)(rows, alts, dr, rolls)
        balance[model] = _balance(c)
    print(f"\nreal XTF, law {cfg.lambertian_law}: port/starboard balance")
    print(f"{'model':>7} | {'median |ln(p/s)|':>16} | {'corr(ln(p/s), roll)':>19}")
    for model, b in balance.items():
        ok = np.isfinite(b) & np.isfinite(roll)
        corr = float(np.corrcoef(b[ok], roll[ok])[0, 1])
        print(f"{model:>7} | {np.nanmedian(np.abs(b)):16.4f} | {corr:+19.3f}")
    if figures is None:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), dpi=110)
    for model, colour in (("level", "tab:red"), ("rolled", "tab:blue")):
        ax.plot(roll, balance[model], ".", ms=4, color=colour, label=f"{model} beam model")
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel("SensorRoll, deg")
    ax.set_ylabel("ln(port / starboard)")
    ax.set_title(f"{XTF.name}: port/starboard balance per ping ({cfg.lambertian_law})")
    ax.legend(markerscale=2)
    fig.tight_layout()
    fig.savefig(figures / "attitude_xtf_balance.png")
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figures", type=Path, default=None, metavar="DIR",
                    help="write the figures of docs/pose.md into DIR")
    args = ap.parse_args()
    simulated(args.figures)
    real(args.figures)


if __name__ == "__main__":
    main()
