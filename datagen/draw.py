"""Domain randomisation: what one record of a dataset is drawn from.

Every record's random stream is ``numpy.random.default_rng([seed, index, attempt])``, so a record
depends only on the dataset seed, its index and which attempt it is, never on the batch, worker or
executor that computes it. Record ``index`` is drawn for class ``CLASSES[index % 4]``; its label is
read afterwards from the simulated outcome (``rubdx.classes.label_of``), and a draw whose outcome
misses its class is redrawn with the next attempt.

The blade clearance is drawn relative to the largest excursion of a blade tip the linear model
predicts, ``s = |whirl of the disk relative to the casing| + max(tip errors, 0)``, as
``clearance_scale * s``: above 1 no blade should touch, between 0 and 1 only the passes near the
whirl's peak do, below 0 the tips interfere at rest. For the rub classes the predicted interference
s - clearance is capped at ``interference_cap_m`` (default 0.1 mm): a nylon block or an abradable
seal is indented or rubbed by tens of um up to about 0.1 mm; deeper incursions cut the block away
(abradable seal rub tests run incursion depths of 0.02-0.5 mm at the very most, most at <= 0.1-0.2 mm:
e.g. Bounazef et al., Wear 2004; Fois et al., Wear 2017; a rub rig's own block, paper Sec. 4.1).
A draw whose capped clearance cannot give its class (a severe rub needs the tips to interfere
nearly at rest, so a whirl above the cap makes it a light rub) is marked ``feasible=False`` and
redrawn without being simulated; the simulated ``max_interference_m`` is checked again in
``datagen.generate``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np

from rubdx.datagen.rig import RIG_CONFIG_ONLY_KEYS, TABLE_FIELDS, RigParams, rig_params, static_equilibrium, steady_state_initial
from rubdx.errors import ConfigError
from rubdx.classes import (CLASSES, RUB_CLASSES, NORMAL_MAX_GRADE_MM_S, UNBALANCE_MAX_GRADE_MM_S,
                           UNBALANCE_MIN_GRADE_MM_S, label_of)

RIG_KEYS = {f.name for f in fields(RigParams)}
# keys a dataset draws itself and so cannot appear in `randomize`
DRAWN_ELSEWHERE = {"speed_hz", "n_blades", "unbalance_grade_mm_s", "blade_clearance_m", "tip_errors_m"}


@dataclass(frozen=True)
class Range:
    """A closed interval drawn uniformly, or log-uniformly when ``log`` (then low > 0)."""

    key: str
    low: float
    high: float
    log: bool = False
    choice: bool = False  # draw one of the two bounds, each with probability 1/2

    @staticmethod
    def parse(key: str, value) -> "Range":
        if isinstance(value, dict):
            unknown = set(value) - {"low", "high", "log", "choice"}
            if unknown:
                raise ConfigError(f"{key}: unknown field(s) {sorted(unknown)} (use low, high, log, choice)")
            low, high, log = value.get("low"), value.get("high"), bool(value.get("log", False))
            choice = bool(value.get("choice", False))
        elif isinstance(value, (list, tuple)) and len(value) == 2:
            (low, high), log, choice = value, False, False
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            low = high = value
            log, choice = False, False
        else:
            raise ConfigError(f"{key}: expected [low, high], {{low, high, log}} or a number, got {value!r}")
        try:
            low, high = float(low), float(high)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}: bounds must be numbers, got {value!r}") from None
        if not (math.isfinite(low) and math.isfinite(high)):
            raise ConfigError(f"{key}: bounds must be finite, got [{low}, {high}]")
        if low > high:
            raise ConfigError(f"{key}: empty range [{low}, {high}] (low > high)")
        if log and low <= 0:
            raise ConfigError(f"{key}: a log-uniform range needs low > 0, got {low}")
        return Range(key, low, high, log, choice)

    def draw(self, rng: np.random.Generator) -> float:
        if self.low == self.high:
            return self.low
        if self.choice:
            return self.low if rng.uniform() < 0.5 else self.high
        if self.log:
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))


@dataclass(frozen=True)
class ClassDraw:
    """How records of one class are drawn: unbalance grade ranges and the clearance scale."""

    grade_ranges: tuple[Range, ...]
    clearance_scale: Range

    def draw_grade(self, rng: np.random.Generator) -> float:
        """Log-uniform over the union of the grade ranges (each chosen by its log width)."""
        widths = np.array([math.log(r.high / r.low) if r.high > r.low else 1e-12 for r in self.grade_ranges])
        pick = int(rng.choice(len(self.grade_ranges), p=widths / widths.sum()))
        return self.grade_ranges[pick].draw(rng)


@dataclass(frozen=True)
class DrawSpec:
    """Everything a record's parameters are drawn from (validated on construction)."""

    base: dict
    speed_hz: Range
    n_blades: int
    randomize: tuple[Range, ...]
    classes: dict
    interference_cap_m: float = 1.0e-4

    @staticmethod
    def from_config(rig: dict, speed_hz, n_blades, randomize: dict, classes: dict,
                    interference_cap_m: float = 1.0e-4) -> "DrawSpec":
        base = dict(rig)
        try:
            rig_params(base, n_blades=n_blades)  # the fixed rig itself must be valid
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        if not isinstance(n_blades, int) or isinstance(n_blades, bool) or n_blades < 2:
            raise ConfigError(f"n_blades must be a whole number >= 2, got {n_blades!r}")
        speed = Range.parse("speed_hz", speed_hz)
        if speed.low <= 0:
            raise ConfigError(f"speed_hz: speeds must be > 0 Hz, got [{speed.low}, {speed.high}]")
        ranges = []
        for key, value in (randomize or {}).items():
            if key in DRAWN_ELSEWHERE:
                raise ConfigError(f"randomize.{key}: drawn by the dataset itself, set it at the top level "
                                  "or in classes")
            if key not in RIG_KEYS and key not in RIG_CONFIG_ONLY_KEYS:
                raise ConfigError(f"randomize.{key}: not a rig parameter")
            if key in TABLE_FIELDS:
                raise ConfigError(f"randomize.{key}: a table of the rig (conf/rig), not drawn")
            r = replace(Range.parse(f"randomize.{key}", value), key=key)
            for bound in {r.low, r.high}:  # the ends of the range must make a valid rig
                try:
                    rig_params(base, n_blades=n_blades, **{key: bound})
                except ValueError as exc:
                    raise ConfigError(f"randomize.{key}: bound {bound} gives an invalid rig ({exc})") from None
            ranges.append(r)
        missing = [c for c in CLASSES if c not in (classes or {})]
        unknown = [c for c in (classes or {}) if c not in CLASSES]
        if missing or unknown:
            raise ConfigError(f"classes: need exactly {list(CLASSES)}; missing {missing}, unknown {unknown}")
        parsed = {}
        for name in CLASSES:
            c = dict(classes[name])
            extra = set(c) - {"unbalance_grade_mm_s", "clearance_scale"}
            if extra:
                raise ConfigError(f"classes.{name}: unknown key(s) {sorted(extra)}")
            grades = c.get("unbalance_grade_mm_s")
            if grades and not isinstance(grades[0], (list, tuple, dict)):
                grades = [grades]
            if not grades:
                raise ConfigError(f"classes.{name}.unbalance_grade_mm_s: give at least one range")
            grade_ranges = tuple(Range.parse(f"classes.{name}.unbalance_grade_mm_s", g) for g in grades)
            for g in grade_ranges:
                _check_grade_range(name, g)
            parsed[name] = ClassDraw(grade_ranges, Range.parse(f"classes.{name}.clearance_scale",
                                                               c.get("clearance_scale")))
        if (isinstance(interference_cap_m, bool) or not isinstance(interference_cap_m, (int, float))
                or not math.isfinite(interference_cap_m) or interference_cap_m <= 0):
            raise ConfigError(f"interference_cap_m: must be a number > 0 (m), got {interference_cap_m!r}")
        return DrawSpec(base, speed, n_blades, tuple(ranges), parsed, float(interference_cap_m))


def _check_grade_range(name: str, g: Range) -> None:
    """Grades the contract allows for a class: no draw between G2.5 and G6.3, none above G40."""
    key = f"classes.{name}.unbalance_grade_mm_s"
    if g.low <= 0:
        raise ConfigError(f"{key}: grades must be > 0 mm/s, got {g.low}")
    if g.high > UNBALANCE_MAX_GRADE_MM_S:
        raise ConfigError(f"{key}: above G{UNBALANCE_MAX_GRADE_MM_S:g} ({g.high})")
    if g.high > NORMAL_MAX_GRADE_MM_S and g.low < UNBALANCE_MIN_GRADE_MM_S:
        raise ConfigError(f"{key}: [{g.low}, {g.high}] reaches into G{NORMAL_MAX_GRADE_MM_S:g}-"
                          f"G{UNBALANCE_MIN_GRADE_MM_S:g}, which is never drawn")
    if name == "normal" and g.high > NORMAL_MAX_GRADE_MM_S:
        raise ConfigError(f"{key}: a normal machine is at most G{NORMAL_MAX_GRADE_MM_S:g}")
    if name == "unbalance" and g.low < UNBALANCE_MIN_GRADE_MM_S:
        raise ConfigError(f"{key}: unbalance starts at G{UNBALANCE_MIN_GRADE_MM_S:g}")


def tip_excursion_scale_m(p: RigParams) -> float:
    """|disk-minus-casing x whirl| of the linearised rig at its speed plus the longest tip error (m)."""
    q = static_equilibrium(p)
    y0 = steady_state_initial(p, q)
    whirl = math.hypot(y0[0] - q[0] - (y0[2] - q[2]), (y0[10] - y0[12]) / p.omega_rad_s)
    return whirl + max(0.0, max(p.tip_errors_m))


@dataclass(frozen=True)
class RecordDraw:
    """One drawn record: its parameters, target class and the extra drawn quantities."""

    index: int
    attempt: int
    target: str
    params: RigParams
    clearance_scale: float
    tip_error_std_m: float
    noise_seed: int
    feasible: bool = True  # False: the capped clearance cannot give the target class; redraw unsimulated


def draw_record(spec: DrawSpec, seed: int, index: int, attempt: int) -> RecordDraw:
    """Draw record ``index`` (attempt ``attempt``) of the dataset with ``seed``."""
    rng = np.random.default_rng([seed, index, attempt])
    target = CLASSES[index % len(CLASSES)]
    cls = spec.classes[target]
    values = {r.key: r.draw(rng) for r in spec.randomize}
    speed = spec.speed_hz.draw(rng)
    grade = cls.draw_grade(rng)
    tip_std = values.pop("tip_error_std_m", spec.base.get("tip_error_std_m", 0.0))
    values.pop("tip_seed", None)
    tips = tuple(rng.normal(0.0, tip_std, spec.n_blades))
    scale = cls.clearance_scale.draw(rng)
    noise_seed = int(rng.integers(0, 2**63 - 1))
    base = {k: v for k, v in spec.base.items() if k not in RIG_CONFIG_ONLY_KEYS}
    p = rig_params(base, **values, speed_hz=speed, n_blades=spec.n_blades, unbalance_grade_mm_s=grade,
                   tip_errors_m=tips, blade_clearance_m=1.0)
    s = tip_excursion_scale_m(p)
    clearance = scale * s
    feasible = True
    if target in RUB_CLASSES:
        # the interference the linear orbit predicts, s - clearance, at most the cap
        clearance = max(clearance, s - spec.interference_cap_m)
        if target == "severe_rub" and clearance > 0.0:
            feasible = False  # more than half of the blades touch only with tips interfering at rest
    p = replace(p, blade_clearance_m=clearance)
    return RecordDraw(index, attempt, target, p, scale, float(tip_std), noise_seed, feasible)


def draw_outcome(d: RecordDraw, res, j: int, interference_cap_m: float) -> str | None:
    """The class record j of ``res`` (its ``simulate_rig`` result, drawn as ``d``) falls in, or why
    it is no record: diverged, a rattling bearing, an interference over the cap (``datagen.generate``)."""
    if res.diverged[j]:
        return "diverged"
    if res.bearing_unloaded[j]:
        return "bearing unloaded (rattle)"
    if res.max_interference_m[j] > interference_cap_m:
        return f"interference {res.max_interference_m[j]:.3g} m over the cap"
    return label_of(res.contact_fraction[j], d.params.unbalance_grade_mm_s)
