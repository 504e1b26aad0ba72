"""The batched, vectorised rig kernel (issue 18): a record's bytes do not depend on its batch, and
the batched kernel agrees with the scalar reference kernel."""
from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rubdx.datagen.rig import rig_params
from rubdx.datagen.simulate import SimulationDiverged, simulate_rig

FS = 20480.0
DURATION_S = 0.1  # short records: the identities below hold sample by sample, whatever the length
NO_CONTACT_M = 1e-3
SEVERE_CLEARANCE_M = -60e-6

# Batched vs scalar: the two kernels evaluate the same equations but round differently (inverse
# masses instead of divisions, a polynomial sin/cos within ~1 ulp of libm, the stage-4 time
# (s+1) h instead of s h + h): ~1e-16 relative per operation. Over a record that grows through the
# contact's kinks and the float32 output to at most 2.3e-9 relative RMS on the default dataset draw
# (benchmarks/results/simulator_batched.md). 1e-6 keeps three decades of margin and is still four
# decades below the integrator's own error (halving the step moves the 1X and BPF lines ~1e-3).
AGREEMENT_REL_RMS = 1e-6


def _sim(params, batch_size=16, seeds=None, **kw):
    seeds = range(len(params)) if seeds is None else seeds
    kw.setdefault("duration_s", DURATION_S)
    return simulate_rig(params, fs_hz=FS, rngs=[np.random.default_rng(s) for s in seeds],
                        batch_size=batch_size, **kw)


def _record(res, i) -> dict:
    """Everything simulate_rig returns for record i, as bytes."""
    out = {"acc": res.acceleration_m_s2[i].tobytes(), "passes": res.contact_passes[i].tobytes(),
           "impulses": res.contact_impulse_n_s[i].tobytes(), "pass_blade": res.pass_blade[i].tobytes()}
    for name in ("contact_fraction", "peak_contact_force_n", "n_revolutions", "blades_in_contact",
                 "max_interference_m", "rub_work_j_per_rev", "bearing_unloaded", "min_loaded_balls",
                 "transient_s", "diverged"):
        out[name] = np.asarray(getattr(res, name)[i]).tobytes()
    if res.displacement_m is not None:
        out["disp"] = res.displacement_m[i].tobytes()
    return out


def _lane(res, i: int) -> int:
    """The lane record i ran in: simulate_rig orders a call's records by decreasing transient."""
    steps = np.round(res.transient_s / 1e-6).astype(np.int64)
    return int(np.flatnonzero(np.lexsort((np.arange(len(steps)), -steps)) == i)[0])


@pytest.fixture(scope="module")
def mixed(rig_cfg) -> list:
    """Contact and no-contact records, different speeds, blade counts, ball counts and damping
    (so different transients, hence different step counts within one batch)."""
    return [
        rig_params(rig_cfg),  # light rub, 35 Hz
        rig_params(rig_cfg, blade_clearance_m=NO_CONTACT_M, speed_hz=22.0, shaft_damping_ratio=0.03),
        rig_params(rig_cfg, blade_clearance_m=SEVERE_CLEARANCE_M, speed_hz=47.5, unbalance_grade_mm_s=16.0),
        rig_params(rig_cfg, n_blades=9, tip_errors_m=None, speed_hz=28.0, shaft_damping_ratio=0.05),
        rig_params(rig_cfg, blade_clearance_m=NO_CONTACT_M, speed_hz=41.0, unbalance_grade_mm_s=25.0,
                   speed_fluctuation_frac=0.003, speed_fluctuation_hz=1.7),
        rig_params(rig_cfg, bearing_balls_per_row=10, speed_hz=33.0, shaft_damping_ratio=0.06),
        rig_params(rig_cfg, blade_clearance_m=SEVERE_CLEARANCE_M, n_blades=9, tip_errors_m=None,
                   speed_hz=38.0, shaft_damping_ratio=0.025),
    ]


def test_a_record_alone_in_a_batch_of_7_and_of_32_at_any_position_gives_the_same_bytes(mixed) -> None:
    target = mixed[0]
    alone = _sim([target], seeds=[99], return_displacement=True)
    fillers = [replace(p, unbalance_phase_rad=0.3 * k) for k, p in enumerate(mixed[1:] * 6)][:31]
    lanes = set()
    for where, size in ((0, 7), (3, 7), (6, 7), (0, 32), (15, 32), (31, 32)):
        others = fillers[: size - 1]
        batch = others[:where] + [target] + others[where:]
        seeds = list(range(where)) + [99] + list(range(where + 1, size))
        res = _sim(batch, seeds=seeds, return_displacement=True, batch_size=32)
        assert _record(res, where) == _record(alone, 0), (where, size)
        lanes.add((size, _lane(res, where)))
    assert len(lanes) >= 5, lanes  # the record ran in different lanes of the vector loops


def test_a_mixed_batch_gives_each_record_exactly_what_it_gives_alone(mixed) -> None:
    together = _sim(mixed, seeds=range(len(mixed)))
    assert together.contact_fraction[1] == 0 and together.contact_fraction[2] > 0.5  # the mix is mixed
    assert set(together.n_passes // together.n_revolutions) == {9, 12}
    assert len(set(np.round(together.transient_s, 6))) >= 5  # records needing different step counts
    for i, p in enumerate(mixed):
        alone = _sim([p], seeds=[i])
        assert _record(together, i) == _record(alone, 0), i
    for b in (1, 3):  # and whatever the batch size
        other = _sim(mixed, seeds=range(len(mixed)), batch_size=b)
        for i in range(len(mixed)):
            assert _record(other, i) == _record(together, i), (b, i)


def test_batched_and_scalar_kernels_agree(mixed) -> None:
    batched = _sim(mixed, return_displacement=True)
    scalar = _sim(mixed, return_displacement=True, batch_size=0)
    for i in range(len(mixed)):
        a = batched.acceleration_m_s2[i].astype(np.float64)
        b = scalar.acceleration_m_s2[i].astype(np.float64)
        assert np.sqrt(np.mean((a - b) ** 2)) <= AGREEMENT_REL_RMS * np.sqrt(np.mean(b**2)), i
        assert np.array_equal(batched.contact_passes[i], scalar.contact_passes[i]), i
        np.testing.assert_allclose(batched.contact_impulse_n_s[i], scalar.contact_impulse_n_s[i], rtol=0,
                                   atol=AGREEMENT_REL_RMS * max(scalar.contact_impulse_n_s[i].max(), 1e-30),
                                   err_msg=str(i))
        assert np.array_equal(batched.pass_blade[i], scalar.pass_blade[i]), i
        np.testing.assert_allclose(batched.displacement_m[i], scalar.displacement_m[i], rtol=0,
                                   atol=AGREEMENT_REL_RMS * np.abs(scalar.displacement_m[i]).max())
    for name in ("peak_contact_force_n", "max_interference_m", "rub_work_j_per_rev"):
        np.testing.assert_allclose(getattr(batched, name), getattr(scalar, name), rtol=AGREEMENT_REL_RMS,
                                   atol=0, err_msg=name)
    for name in ("n_revolutions", "blades_in_contact", "min_loaded_balls", "bearing_unloaded", "transient_s"):
        assert np.array_equal(getattr(batched, name), getattr(scalar, name)), name


def test_a_diverging_record_does_not_touch_its_neighbours(rig_cfg, mixed) -> None:
    wild = rig_params(rig_cfg, unbalance_grade_mm_s=2e5, blade_clearance_m=NO_CONTACT_M)
    res = _sim([mixed[0], wild, mixed[2]], seeds=[0, 1, 2], raise_on_divergence=False)
    assert list(res.diverged) == [False, True, False] and np.isnan(res.acceleration_m_s2[1]).all()
    for i, j in ((0, 0), (2, 2)):
        assert _record(res, i) == _record(_sim([mixed[j]], seeds=[i]), 0)
    with pytest.raises(SimulationDiverged, match="unbalance_grade_mm_s=200000"):
        _sim([mixed[0], wild])


def test_batch_size_is_validated(rig_cfg) -> None:
    with pytest.raises(ValueError, match="batch_size"):
        _sim([rig_params(rig_cfg)], batch_size=-1)


def test_dataset_bytes_do_not_depend_on_the_batch_size(tmp_path: Path) -> None:
    from rubdx.commands.cli import compose
    from rubdx.datagen.generate import GenerateSpec, run_generation

    cfg = compose("generate", [f"out={tmp_path / 'unused'}", "n_per_class=2", "duration_s=0.25",
                               "records_per_part=4", "seed=11"])
    spec = GenerateSpec.from_config(cfg)
    outs = {}
    for b in (1, 3, 16):
        outs[b] = run_generation(replace(spec, out=tmp_path / f"b{b}", batch_size=b), log=lambda _: None)

    def content(root: Path) -> dict:
        return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
                if p.is_file() and p.name != "manifest.json"}

    assert content(outs[1]) == content(outs[3]) == content(outs[16])
