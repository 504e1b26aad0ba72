"""``TrainSettings``: what one baseline training run is given (``rubdx.commands.train.settings``
parses conf/train.yaml into it; ``rubdx.models.train.train_baseline`` runs it; the CNN's settings
carry one for the regressors beside the network). Kept apart from the trainers so that the
command line checks a config, and refuses a bad one, without importing them."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path


@dataclass(frozen=True)
class TrainSettings:
    """One training run: data, split, model spec (conf/model), features, augmentation, tracking.

    ``model`` is the conf/model mapping (name, kind, estimator, params...), ``features`` the
    ``CasingFeatures`` keyword arguments, ``params`` the resolved config logged as the run's
    parameters. ``noise_copies`` noisy copies of each training record at an SNR drawn from
    ``noise_snr_db`` (dB re. the record's RMS); ``severity_copies`` more of each training rub
    record, at an SNR in ``severity_snr_db``, for the severity regressors only.
    """

    data: Path
    seed: int
    val_fraction: float
    test_fraction: float
    model: dict
    features: dict
    noise_copies: int
    noise_snr_db: tuple[float, float]
    tracking_uri: str | None
    experiment: str
    run_name: str | None
    params: dict
    extra_metadata: dict = field(default_factory=dict)  # merged into the model's metadata (rubdx adapt: the machine)
    artifacts: dict = field(default_factory=dict)  # artifact name -> text, logged with the run
    level_log_rms: tuple[float, float] | None = None  # levels the domain must cover too (the machine's recordings)
    severity_copies: int = 0
    severity_snr_db: tuple[float, float] = (0.0, 0.0)
