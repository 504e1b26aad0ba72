"""How much of a rub's true contact fraction a casing sensor could ever see (issue 15): the share of
contact passes too weak to show, and what an oracle that sees every contact above a threshold reads.

    .venv/bin/python benchmarks/severity_observability.py [--records 300] [--seed 11] \\
        [--override n_blades=16 ...] [--out benchmarks/results/severity_observability.md]

The truth (``contact_fraction``, ``blades_in_contact``: docs/contract.md) counts every pass with any
contact, a graze of a micrometre included. The simulator gives each pass's normal-force impulse
(``simulate.RigBatchResult.contact_impulse_n_s``); a contact shorter than the casing mode's period
sets the amplitude of the ring-down after it by its impulse (the ring's energy goes as its square). This draws rub records as ``rubdx
generate`` does (``dataset=paper_rig`` and the overrides; a draw is redrawn, up to the config's
``max_attempts``, until the simulated outcome is its class), and for each threshold X takes an
oracle that sees exactly the contacts whose impulse exceeds X times the record's largest:

- ``naive``: the seen fraction and the seen blades (at least one) as the estimates;
- ``learned``: a gradient-boosting regressor of the true fraction from what the oracle sees (the
  seen fraction, the seen blades' share, the seen impulses' quantiles over the largest), 5-fold
  cross-validated over the records: the priors of the draw put to use, as a trained model would.

MAE of the fraction and the share of counts within one blade (the learned count: max(1, rint(f N)),
as rubdx's models count), against the issue's aims (MAE <= 0.08, 85 % within one). A detector that
sees down to X = 0.1 sees a pass 20 dB weaker in energy than the record's strongest.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
THRESHOLDS = (0.01, 0.02, 0.05, 0.1, 0.2)  # of the record's largest impulse: -40 to -14 dB in energy
FOLDS = 5


def rub_records(n: int, seed: int, overrides: list[str]) -> list[dict]:
    """``n`` rub records (light and severe as the draw gives them) of ``rubdx generate``'s draw:
    per record its class, n_blades, true fraction and count, and per pass impulse (N s) and blade."""
    from rubdx.classes import label_of
    from rubdx.commands.cli import compose
    from rubdx.datagen.draw import draw_record
    from rubdx.datagen.generate import GenerateSpec
    from rubdx.datagen.simulate import simulate_rig

    spec = GenerateSpec.from_config(compose("generate", ["out=unused", "dataset=paper_rig", f"seed={seed}",
                                                          f"n_per_class={n}", *overrides]))
    rub = [i for i in range(spec.n_records) if draw_record(spec.draw, seed, i, 0).target.endswith("_rub")][:n]
    out, attempts = [], {i: 0 for i in rub}
    while attempts and len(out) < n:
        draws = [d for d in (draw_record(spec.draw, seed, i, a) for i, a in attempts.items()) if d.feasible]
        done = set()
        if not draws:  # every pending draw infeasible: redrawn
            attempts = {i: a + 1 for i, a in attempts.items() if a + 1 < spec.max_attempts}
            continue
        res = simulate_rig([d.params for d in draws], rngs=[np.random.default_rng(d.noise_seed) for d in draws],
                           **spec.simulate_kwargs())
        for j, d in enumerate(draws):
            ok = not (res.diverged[j] or res.bearing_unloaded[j]
                      or res.max_interference_m[j] > spec.draw.interference_cap_m)
            if ok and label_of(res.contact_fraction[j], d.params.unbalance_grade_mm_s) == d.target:
                out.append({"label": d.target, "n_blades": d.params.n_blades, "fraction": res.contact_fraction[j],
                            "blades": int(res.blades_in_contact[j]), "impulse": res.contact_impulse_n_s[j],
                            "blade": res.pass_blade[j]})
                done.add(d.index)
        attempts = {i: a + 1 for i, a in attempts.items() if i not in done and a + 1 < spec.max_attempts}
    return out[:n]


def seen_by_oracle(rec: dict, x: float) -> dict:
    """What an oracle sees that detects the contacts over ``x`` times the record's largest impulse."""
    imp, n = rec["impulse"], rec["n_blades"]
    seen = imp > x * imp.max()
    rel = np.sort(imp[seen] / imp.max())
    q = np.quantile(rel, (0.0, 0.1, 0.5)) if rel.size else np.zeros(3)
    b_seen = max(1, np.unique(rec["blade"][seen]).size)
    return {"f_seen": seen.mean(), "b_seen": b_seen, "share_seen": b_seen / n,
            "q0": q[0], "q10": q[1], "q50": q[2], "weak_share": float((imp[imp > 0] <= x * imp.max()).mean())}


def oracle_table(records: list[dict], seed: int) -> pd.DataFrame:
    """Per threshold: the weak contacts' share and the naive and learned oracles' MAE / within one."""
    from sklearn.ensemble import HistGradientBoostingRegressor
    from sklearn.model_selection import KFold

    f = np.array([r["fraction"] for r in records])
    b = np.array([r["blades"] for r in records])
    n = np.array([r["n_blades"] for r in records], float)
    rows = []
    for x in THRESHOLDS:
        s = pd.DataFrame([seen_by_oracle(r, x) for r in records])
        naive_f, naive_b = s["f_seen"].to_numpy(), s["b_seen"].to_numpy()
        X = np.column_stack([s[["f_seen", "share_seen", "q0", "q10", "q50"]].to_numpy(), n])
        learned = np.empty(len(f))
        for fit, held in KFold(FOLDS, shuffle=True, random_state=seed).split(X):
            reg = HistGradientBoostingRegressor(max_iter=200, min_samples_leaf=5, random_state=seed)
            learned[held] = np.clip(reg.fit(X[fit], f[fit]).predict(X[held]), 0.0, 1.0)
        learned_b = np.maximum(1.0, np.rint(learned * n))
        rows.append({"threshold (of the largest impulse)": f"{x:g} ({20 * np.log10(x):.0f} dB)",
                     "contact passes under it": f"{s['weak_share'].mean():.1%}",
                     "naive MAE": round(float(np.abs(naive_f - f).mean()), 4),
                     "naive within one": round(float((np.abs(naive_b - b) <= 1).mean()), 3),
                     "learned MAE": round(float(np.abs(learned - f).mean()), 4),
                     "learned within one": round(float((np.abs(learned_b - b) <= 1).mean()), 3)})
    return pd.DataFrame(rows)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--records", type=int, default=300)
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--override", nargs="*", default=[], help="rubdx generate overrides, e.g. n_blades=16")
    ap.add_argument("--out", type=Path)
    a = ap.parse_args()
    records = rub_records(a.records, a.seed, a.override)
    f = np.array([r["fraction"] for r in records])
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from evaluation_protocol import markdown_table, publish

    text = (f"`{' '.join(sys.argv)}`: {len(records)} rub records, mean fraction {f.mean():.3f}, "
            f"{np.mean(f >= 1.0):.0%} at 1.0\n\n{markdown_table(oracle_table(records, a.seed), index=False)}\n")
    publish(text, a.out)


if __name__ == "__main__":
    main()
