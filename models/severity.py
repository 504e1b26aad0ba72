"""How many blades touch and how hard: severity regressors beside a baseline classifier (issue 15;
the evidence behind a label is ``models.signatures``).

``SeverityClassifier`` is the last step of a baseline's pipeline: the fitted classifier (its
``predict_proba`` is the model's) and a regressor fitted on the same features of the training
split's rub records for ``contact_fraction`` (docs/contract.md, Dataset layout). The blade count is
the estimated fraction's worth of the recording's own blades, fraction x ``n_blades`` rounded: a
steady rub on k of N blades has a fraction of k / N, and the truth's ``blades_in_contact`` is that
on 89-99 % of the simulated rub records; models fitted since session 19 read it as the count most
likely within one blade of the truth (``models.blade_count``). Models saved before session 14 carry a second regressor,
of the share of blades in contact ``blades_in_contact / n_blades`` (older ones: of the count), which
read the count worse than the fraction's worth on 12 of 19 test conditions, unseen machines most
(benchmarks/results/severity.md); they keep it. ``consistent_severity`` makes an estimate agree with
the label: 0 for a record read as normal or unbalance, a fraction of at most 0.5 for a light rub
and above 0.5 for a severe one (the contract's boundary).

The regressors read, beside those features, the record's ``severity_profile``
(``features.envelope_slots``: the casing band's envelope per blade slot and per blade pass, in the
whole band and round its strongest mode), which the classifier does not; models fitted since session
14 read it with the ``onset_readings`` (``readings``), older ones without. Models saved before the
profile read the envelope's onsets in the blades regressor only (``profile`` absent), and older ones
(``onset_band_hz`` None or absent) the features only.

The regressors do not read the shaft speed (``UNREAD_FEATURES``), which the classifier does: in the
simulated draw severe rubs are more often at high speed (40 % of the rubs at 20-25 Hz, 56 % at
40-50 Hz: a severe rub at low speed more often breaks the interference cap and is redrawn), a prior
no machine shares. Read by the regressors, it cost the light/severe split 2-3 records on every
protocol set (hgb in distribution 10 -> 12, 9 blades 3 -> 5, the 6-8 kHz casing 6 -> 9;
benchmarks/results/speed_feature.md). Models saved before it read every feature
(``feature_columns`` absent).

Models fitted since session 16 carry a third regressor, of the friction work per revolution
(``rub_work_j_per_rev``, J, in log10) over the fraction's inputs (``work_regressor``; ``rub_work``):
on held-out seeds, under noise down to -5 dB, on 16 blades and a 6-8 kHz casing it ranks the rub
records' work at 0.93-0.96 over four decades, the median estimate within a factor 1.3-1.5; on a
machine it was not trained for the ranking holds (0.87-0.97) but the level does not (comp8: a
factor 5.0, 1.5 after ``rubdx adapt``; benchmarks/results/severity.md). A recording's estimate is
the mean over its windows (work adds over time). Older models give NaN.

The blade slots that ring are counted by one rule, ``features.ring_slots.ringing_onsets``, here
(``slots_ringing``: the ``evidence`` column, ``models.signatures``) as in the report
(``rubdx.report.blades``). No model reads the count.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pandas as pd
from sklearn.base import BaseEstimator, ClassifierMixin

from rubdx.classes import CLASS_ID
from rubdx.cores import usable_cores
from rubdx.features.envelope_slots import (ONSET_QUANTILES, PROFILE_SIZE, READINGS_PROFILE_SIZE, onset_profile,
                                          profile_and_slots, severity_profile)
from rubdx.features.ring_slots import readings_ringing_share, ringing_share
from rubdx.features.slot_inputs import slot_inputs_of
from rubdx.models.blade_count import fit_count_rule
from rubdx.models.metrics import WORK_FLOOR_J
from rubdx.models.rub_split import SPLIT_FOLDS, fit_rub_split, out_of_fold, split_folds, split_rubs

RUB_IDS = (CLASS_ID["light_rub"], CLASS_ID["severe_rub"])
SEVERE_FLOOR = 0.5  # the contract's light/severe boundary: severe has more than half the passes
UNREAD_FEATURES = ("log_speed_hz",)  # features the regressors leave to the classifier (module docstring)


def regressor_columns(names) -> list[int] | None:
    """Indices of the features named ``names`` that the regressors read: all but UNREAD_FEATURES
    (None: all of them, or no names given)."""
    if names is None:
        return None
    names = list(names)
    keep = [i for i, n in enumerate(names) if n not in UNREAD_FEATURES]
    return None if len(keep) == len(names) else keep


def _per_row(frame: pd.DataFrame, band_hz: tuple[float, float], fn) -> list:
    """``fn(signal, fs_hz, speed_hz, n_blades, band)`` per row of a model input frame (``signal`` in
    m/s^2, ``fs_hz``, ``speed_hz``, ``n_blades``), the band ``band_hz`` (Hz) capped below Nyquist."""
    def one(row) -> object:
        x, fs, speed, n = row
        hi = min(band_hz[1], 0.5 * float(fs))
        return fn(np.asarray(x, np.float64), float(fs), float(speed), int(n), (min(band_hz[0], hi), hi))

    rows = list(zip(frame["signal"], frame["fs_hz"], frame["speed_hz"], frame["n_blades"]))
    threads = min(usable_cores(), len(rows))
    if threads < 2:
        return [one(r) for r in rows]
    # the FFTs (scipy.fft) and the TSA kernels (numba, nogil) release the GIL: rows run on every core
    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(one, rows))


def slots_ringing(frame: pd.DataFrame, band_hz: tuple[float, float]) -> np.ndarray:
    """Per row of a model input frame, the share of its blade slots that ring in the envelope of
    ``band_hz`` (``ringing_share``: the evidence's ``signatures.SLOTS_RINGING`` column beside the features)."""
    return np.asarray(_per_row(frame, band_hz, ringing_share), float).reshape(len(frame))


def onset_profiles(frame: pd.DataFrame, band_hz: tuple[float, float]) -> np.ndarray:
    """(rows, ONSET_QUANTILES): per row of a model input frame, the envelope TSA's sorted slot onsets
    in ``band_hz`` (``features.envelope_slots.onset_profile``): what the blades regressor of a model
    saved before ``severity_profiles`` reads."""
    return np.asarray(_per_row(frame, band_hz, onset_profile), float).reshape(len(frame), ONSET_QUANTILES)


def severity_profiles(frame: pd.DataFrame, band_hz: tuple[float, float], readings: bool = False) -> np.ndarray:
    """(rows, PROFILE_SIZE), with ``readings`` (rows, READINGS_PROFILE_SIZE): per row of a model input
    frame, ``features.envelope_slots.severity_profile`` in ``band_hz`` (Hz): the regressors' inputs
    after the features."""
    size = READINGS_PROFILE_SIZE if readings else PROFILE_SIZE

    def one(x, fs, speed, n, band) -> np.ndarray:
        return severity_profile(x, fs, speed, n, band, readings)

    return np.asarray(_per_row(frame, band_hz, one), float).reshape(len(frame), size)


def profiles_and_slots(frame: pd.DataFrame, band_hz: tuple[float, float]) -> tuple[np.ndarray, list, np.ndarray]:
    """((rows, READINGS_PROFILE_SIZE) ``severity_profiles(..., readings=True)``, per row the per-slot
    networks' inputs ``features.slot_inputs.slot_inputs``: (n_blades, SLOT_SIZE) slot rows and
    (RECORD_SIZE,) record inputs, (rows,) the share of blade slots that ring, ``slots_ringing``'s)
    of a model input frame in ``band_hz`` (Hz), from one pass over each record
    (``envelope_slots.profile_and_slots``; the ring rule reads the same onsets)."""
    def one(x, fs, speed, n, band):
        profile, sr = profile_and_slots(x, fs, speed, n, band)
        return profile, slot_inputs_of(sr, n), readings_ringing_share(sr, n)

    got = _per_row(frame, band_hz, one)
    return (np.asarray([g[0] for g in got], float).reshape(len(frame), READINGS_PROFILE_SIZE), [g[1] for g in got],
            np.asarray([g[2] for g in got], float).reshape(len(frame)))


class SeverityRegressors(BaseEstimator):
    """Fitted severity regressors over a feature matrix: contact fraction and blades in contact.

    ``blades_regressor`` None (models since session 14): the count is the estimated fraction times
    the recording's blade count. ``blade_share``: the blades regressor estimates blades_in_contact /
    n_blades (models from before it, without the attribute, estimate the count). ``onset_band_hz``:
    the casing band (Hz) of the rows' extra inputs (``profiles_of``), read after the features: with
    ``profile`` by the regressors, the ``severity_profiles``; without it (models saved before them)
    by the blades regressor only, the ``onset_profiles``; None, or absent in older models: the
    features only. The
    CNN's model carries one beside its network, over the baselines' features (``models.cnn_train``).
    ``rub_split``: (slope, intercept) of ``models.rub_split``, with which the model parts light from
    severe by the estimated fraction (``split_proba``); None, or absent in models saved before it:
    the classifier's own split. ``feature_columns``: the columns of the feature matrix the
    regressors read (``regressor_columns``); None, or absent in models saved before it: all.
    ``readings``: with ``profile``, the profiles are ``severity_profiles(..., readings=True)``
    (False, or absent in models saved before them: without). ``work_regressor``: log10 of the rub
    work per revolution (J) from the fraction regressor's inputs (``rub_work``); None, or absent in
    models saved before it: no estimate. ``slot_nets``: per-slot networks (``models.slot_net``) whose
    mean fraction is averaged with the regressor's where the two differ by at most ``slot_limit``
    (``slot_fraction``); None, or absent in models saved before them: the regressor alone.
    ``count_rule``: a ``models.blade_count.CountRule`` of the training rows' out-of-fold fractions,
    which reads the count (``final_estimates``); None, or absent in models saved before session 19:
    the fraction's worth of blades."""

    def __init__(self, fraction_regressor=None, blades_regressor=None, blade_share=True, onset_band_hz=None,
                 profile=False, rub_split=None, feature_columns=None, readings=False, work_regressor=None,
                 slot_nets=None, slot_limit=None, count_rule=None):
        self.fraction_regressor = fraction_regressor
        self.blades_regressor = blades_regressor
        self.blade_share = blade_share
        self.onset_band_hz = onset_band_hz
        self.profile = profile
        self.rub_split = rub_split
        self.feature_columns = feature_columns
        self.readings = readings
        self.work_regressor = work_regressor
        self.slot_nets = slot_nets
        self.slot_limit = slot_limit
        self.count_rule = count_rule

    def __sklearn_is_fitted__(self) -> bool:
        return self.fraction_regressor is not None

    def fit(self, X, y):  # the parts are fitted by fit_regressors / fit_severity; refitting is not offered
        raise NotImplementedError(f"{type(self).__name__} is assembled from fitted parts (fit_regressors, fit_severity)")

    @property
    def reads_profiles(self) -> bool:
        """Whether ``severity`` needs the rows' ``profiles_of``."""
        return getattr(self, "onset_band_hz", None) is not None

    def profiles_of(self, frame: pd.DataFrame) -> np.ndarray | None:
        """The extra inputs ``severity`` reads for the rows of a model input frame (None: none)."""
        if not self.reads_profiles:
            return None
        if getattr(self, "profile", False):
            return severity_profiles(frame, tuple(self.onset_band_hz), getattr(self, "readings", False))
        return onset_profiles(frame, tuple(self.onset_band_hz))

    @property
    def reads_slots(self) -> bool:
        """Whether ``slot_fraction`` needs the rows' slots (``inputs_of``)."""
        return bool(getattr(self, "slot_nets", None))

    def inputs_of(self, frame: pd.DataFrame) -> tuple[np.ndarray | None, list | None, np.ndarray | None]:
        """(``profiles_of``, the per-slot networks' inputs, the share of slots that ring in
        ``onset_band_hz``) of the rows of a model input frame, all from one pass over each record for
        a model with networks; the last two None for a model without them."""
        if not self.reads_slots:
            return self.profiles_of(frame), None, None
        return profiles_and_slots(frame, tuple(self.onset_band_hz))

    def slot_fraction(self, fraction: np.ndarray, slots: list | None) -> np.ndarray:
        """The raw contact fraction read with the per-slot networks: the mean of ``fraction`` (the
        regressor's, ``severity``) and the networks' mean where the two differ by at most
        ``slot_limit``, else ``fraction`` (benchmarks/results/severity.md, session 18); ``fraction``
        itself for a model without networks. ``slots``: the rows' slots (``inputs_of``)."""
        if not self.reads_slots:
            return np.asarray(fraction, float)
        if slots is None:
            raise ValueError(f"{type(self).__name__}.slot_fraction: this model's networks read the rows' slots "
                             "(inputs_of(frame))")
        from rubdx.models.slot_net import guarded_mean, mean_estimate

        f_s = mean_estimate(self.slot_nets, [s for s, _ in slots], np.stack([r for _, r in slots]))[0]
        return guarded_mean(fraction, f_s, self.slot_limit)

    def final_estimates(self, fraction: np.ndarray, blades: np.ndarray, n_blades: np.ndarray,
                        slots: list | None) -> tuple[np.ndarray, np.ndarray]:
        """(contact fraction, blades in contact) as predict reads them, before the label's bounds, from
        ``severity``'s raw (``fraction``, ``blades``): the fraction with the networks (``slot_fraction``),
        the count by the ``count_rule``, else the fraction's worth of ``n_blades`` (older models with
        networks) or ``blades`` (older models without)."""
        if self.reads_slots:
            fraction = self.slot_fraction(fraction, slots)
            blades = fraction * np.asarray(n_blades, float)
        rule = getattr(self, "count_rule", None)
        return fraction, (blades if rule is None else rule.count(fraction, n_blades))

    def severity(self, X, n_blades=None, profiles=None) -> tuple[np.ndarray, np.ndarray]:
        """Raw (contact fraction, blades in contact) estimates per row, before the label's bounds;
        ``n_blades`` per row (or one value) turns the estimated fraction (or a share of blades) into a
        count;
        ``profiles``: the rows' ``profiles_of``, for a model that ``reads_profiles``."""
        name = type(self).__name__
        X, with_profiles = self._inputs(X, profiles, "severity")
        fraction_in = with_profiles if getattr(self, "profile", False) else X
        fraction = np.asarray(self.fraction_regressor.predict(fraction_in), float)
        if self.blades_regressor is None:
            blades = fraction  # the fraction's worth of blades
        else:
            blades = np.asarray(self.blades_regressor.predict(with_profiles), float)
            if not getattr(self, "blade_share", False):
                return fraction, blades  # a model of the count itself
        if n_blades is None:
            raise ValueError(f"{name}.severity: n_blades is needed to count the blades")
        return fraction, blades * np.asarray(n_blades, float)

    def _inputs(self, X, profiles, caller: str) -> tuple[np.ndarray, np.ndarray]:
        """(the feature columns the regressors read, the same followed by the rows' profiles when
        the model ``reads_profiles``)."""
        columns = getattr(self, "feature_columns", None)
        X = np.asarray(X) if columns is None else np.asarray(X)[:, columns]
        if not self.reads_profiles:
            return X, X
        if profiles is None:
            raise ValueError(f"{type(self).__name__}.{caller}: this model's regressors read the rows' profiles_of(frame)")
        return X, np.column_stack([X, profiles])

    def rub_work(self, X, profiles=None) -> np.ndarray | None:
        """Raw estimates of the rub's friction work per revolution (J) per row, before the label's
        bounds (``consistent_rub_work``), from the fraction regressor's inputs; None for a model
        without ``work_regressor``."""
        regressor = getattr(self, "work_regressor", None)
        if regressor is None:
            return None
        X, with_profiles = self._inputs(X, profiles, "rub_work")
        return 10.0 ** np.asarray(regressor.predict(with_profiles if getattr(self, "profile", False) else X), float)

    def split_proba(self, proba: np.ndarray, fraction: np.ndarray) -> np.ndarray:
        """``proba`` with its rub probability parted into light and severe by the raw ``fraction``
        estimates (``rub_split.split_rubs``); unchanged for a model without ``rub_split``."""
        split = getattr(self, "rub_split", None)
        return np.asarray(proba, float) if split is None else split_rubs(proba, fraction, tuple(split))


class SeverityClassifier(ClassifierMixin, SeverityRegressors):
    """A fitted classifier plus ``SeverityRegressors`` over the same feature matrix: the last step
    of a baseline's pipeline (its ``predict_proba`` is the model's)."""

    def __init__(self, classifier=None, fraction_regressor=None, blades_regressor=None, blade_share=True,
                 onset_band_hz=None, profile=False, rub_split=None, feature_columns=None, readings=False,
                 work_regressor=None, slot_nets=None, slot_limit=None, count_rule=None):
        super().__init__(fraction_regressor, blades_regressor, blade_share, onset_band_hz, profile, rub_split,
                         feature_columns, readings, work_regressor, slot_nets, slot_limit, count_rule)
        self.classifier = classifier

    def __sklearn_is_fitted__(self) -> bool:
        return self.classifier is not None and self.fraction_regressor is not None

    @property
    def classes_(self) -> np.ndarray:
        return self.classifier.classes_

    def predict_proba(self, X) -> np.ndarray:
        """The classifier's probabilities (the model's reads ``split_proba`` after them, with the
        rows' profiles: ``models.loading.LoadedModel``)."""
        return self.classifier.predict_proba(X)

    def predict(self, X) -> np.ndarray:
        return self.classifier.predict(X)


def fit_regressors(F: np.ndarray, labels: np.ndarray, fraction: np.ndarray, seed: int,
                   profiles: np.ndarray | None = None, band_hz: tuple[float, float] | None = None,
                   groups: np.ndarray | None = None, feature_names=None,
                   work: np.ndarray | None = None, slots: list | None = None,
                   blades: np.ndarray | None = None) -> SeverityRegressors:
    """The contact-fraction regressor (the count is the fraction's worth of blades: module
    docstring), on the rub rows of ``F`` followed, when given, by the rows' ``profiles``
    (``severity_profiles`` of ``band_hz``, with or without readings: told by their width). With
    ``groups`` (the record of each row: a record and
    its noisy copies share one) and at least ``rub_split.SPLIT_FOLDS`` records of each rub class,
    also the light/severe split by the estimated fraction, fitted on out-of-fold estimates
    (``rub_split``). ``feature_names`` (of ``F``'s columns): the regressors leave out
    ``UNREAD_FEATURES``; None: they read every column. ``work`` (J per revolution, per row): also the
    regressor of its log10 on the rub rows, over the fraction's inputs. ``slots`` (per row its
    ``profiles_and_slots`` slots entry, None off the rub rows) with ``blades`` (``blades_in_contact`` per
    row) and the split's folds: also per-slot networks and their guard (``slot_net.fit_slot_nets``).
    With the split, the count's rule from the out-of-fold fractions as read (``blade_count``)."""
    from sklearn.ensemble import HistGradientBoostingRegressor

    if profiles is not None and np.shape(profiles)[1:] not in ((PROFILE_SIZE,), (READINGS_PROFILE_SIZE,)):
        raise ValueError(f"fit_regressors: profiles must be severity_profiles, (rows, {PROFILE_SIZE}) or with "
                         f"readings (rows, {READINGS_PROFILE_SIZE}); got {np.shape(profiles)}")
    rub = np.isin(labels, RUB_IDS)
    columns = regressor_columns(feature_names)
    if columns is not None and len(feature_names) != np.shape(F)[1]:
        raise ValueError(f"fit_regressors: {len(feature_names)} feature names for {np.shape(F)[1]} columns")
    F = np.asarray(F) if columns is None else np.asarray(F)[:, columns]
    X = (F if profiles is None else np.column_stack([F, profiles]))[rub]

    def regressor() -> HistGradientBoostingRegressor:
        return HistGradientBoostingRegressor(max_iter=200, min_samples_leaf=5, random_state=seed)

    fraction_regressor = regressor().fit(X, np.asarray(fraction, float)[rub])
    work_regressor = None
    if work is not None:  # over the fraction's inputs X
        work_regressor = regressor().fit(X, np.log10(np.maximum(np.asarray(work, float)[rub], WORK_FLOOR_J)))
    split, nets, limit, rule = None, None, None, None
    if groups is not None:
        severe = np.asarray(labels)[rub] == CLASS_ID["severe_rub"]
        g = np.asarray(groups)[rub]
        if min(len(np.unique(g[severe])), len(np.unique(g[~severe]))) >= SPLIT_FOLDS:
            fraction_in = X if profiles is not None else np.asarray(F)[rub]
            oof = out_of_fold(regressor, fraction_in, np.asarray(fraction, float)[rub], g, severe, seed)
            split, read = fit_rub_split(oof, severe), oof
            if slots is not None and profiles is not None:
                rub_slots = [slots[i] for i in np.flatnonzero(rub)]
                from rubdx.models.slot_net import fit_slot_nets, guarded_mean

                nets, limit, nets_oof = fit_slot_nets(rub_slots, np.asarray(fraction, float)[rub],
                                                      np.asarray(blades, float)[rub], oof, split_folds(severe, g, seed),
                                                      seed)
                read = guarded_mean(oof, nets_oof, limit)
            rule = fit_count_rule(read, np.asarray(fraction, float)[rub])
    band = None if profiles is None else tuple(float(b) for b in band_hz)
    readings = profiles is not None and np.shape(profiles)[1] == READINGS_PROFILE_SIZE
    return SeverityRegressors(fraction_regressor, None, blade_share=True, onset_band_hz=band,
                              profile=profiles is not None, rub_split=split, feature_columns=columns, readings=readings,
                              work_regressor=work_regressor, slot_nets=nets, slot_limit=limit, count_rule=rule)


def fit_severity(classifier, F: np.ndarray, labels: np.ndarray, fraction: np.ndarray, seed: int,
                 profiles: np.ndarray | None = None, band_hz: tuple[float, float] | None = None,
                 groups: np.ndarray | None = None, feature_names=None,
                 work: np.ndarray | None = None, slots: list | None = None,
                 blades: np.ndarray | None = None) -> SeverityClassifier:
    """The fitted ``classifier`` with ``fit_regressors``' regressors (same arguments) beside it."""
    r = fit_regressors(F, labels, fraction, seed, profiles, band_hz, groups, feature_names, work, slots, blades)
    return SeverityClassifier(classifier, **r.get_params(deep=False))


def consistent_severity(label_id: int, fraction: float, blades: float, n_blades: int) -> tuple[float, float]:
    """(fraction, blades) bounded by the label: 0 off the rub classes; a light rub at most half
    the passes and at least one blade; a severe rub above half the passes and more than half
    the blades' worth (a steady rub on k of N blades has fraction k/N)."""
    if label_id not in RUB_IDS:
        return 0.0, 0.0
    eps = 1.0 / (2 * n_blades)
    if label_id == CLASS_ID["light_rub"]:
        f = float(np.clip(fraction, 0.0, SEVERE_FLOOR))
        b = float(np.clip(np.rint(blades), 1, n_blades))
    else:
        f = float(np.clip(fraction, SEVERE_FLOOR + eps, 1.0))
        b = float(np.clip(np.rint(blades), n_blades // 2 + 1, n_blades))
    return f, b


def consistent_rub_work(label_id: int, work_j: float) -> float:
    """The rub work estimate (J per revolution) bounded by the label: 0 off the rub classes; NaN
    stays NaN (a model without the work regressor)."""
    if np.isnan(work_j):
        return float("nan")
    return float(work_j) if label_id in RUB_IDS else 0.0
