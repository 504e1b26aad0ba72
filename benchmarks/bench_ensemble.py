"""What an ensemble's shared inputs save: `rubdx predict model=[A,B]`'s read of a batch of records
with the members' features and severity profiles computed once (``models.loading._inputs``),
against the same members each computing their own (the read before), in the same process.

    .venv/bin/python benchmarks/bench_ensemble.py --models URI_A URI_B [--tracking-uri URI] --data DIR
        [--records 200] [--repeats 3]

Both reads give the same probabilities (checked here, to the bit); the ratio is what matters on
these noisy machines, best of ``--repeats``.
"""
from __future__ import annotations

import argparse
import time

import numpy as np


def _best(fn, repeats: int) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    from rubdx.dataset import Dataset
    from rubdx.models.ensemble import EnsembleModel
    from rubdx.models.loading import load_model

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", nargs="+", required=True)
    ap.add_argument("--tracking-uri")
    ap.add_argument("--data", required=True)
    ap.add_argument("--records", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    pair = EnsembleModel([load_model(u, a.tracking_uri) for u in a.models])
    data = Dataset(a.data)
    frame = data.frame(data.records.iloc[: a.records])
    pair.predict_members(frame.iloc[:2])  # warm-up: numba kernels, torch threads

    def separate() -> list[np.ndarray]:
        """The members each with inputs of their own: the first explained, the rest asked for probabilities."""
        first = pair.members[0].predict_explained(frame)[0]
        return [first] + [m.predict_proba(frame) for m in pair.members[1:]]

    t_sep, p_sep = _best(separate, a.repeats)
    t_shared, (p_shared, _, _) = _best(lambda: pair.predict_members(frame), a.repeats)
    same = all(np.array_equal(x, y) for x, y in zip(p_sep, p_shared))
    n = len(frame)
    print(f"{' + '.join(pair.names)} on {n} records: separate inputs {n / t_sep:.1f} records/s, "
          f"shared {n / t_shared:.1f} records/s: {t_sep / t_shared:.2f}x; the same probabilities: {same}")


if __name__ == "__main__":
    main()
