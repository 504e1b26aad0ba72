"""Train / validation / test splits by record, stratified by class, seeded.

Every window of a record goes with its record (docs/contract.md, "Dataset layout"): the split is made on records."""
from __future__ import annotations

import numpy as np
import pandas as pd
from sklearn.model_selection import train_test_split

from rubdx.classes import CLASSES
from rubdx.errors import ConfigError


def split_records(records: pd.DataFrame, val_fraction: float, test_fraction: float, seed: int) -> dict[str, pd.DataFrame]:
    """Split the rows of ``records`` into train, val and test (stratified on ``label_id``)."""
    if not (0 <= val_fraction < 1 and 0 < test_fraction < 1 and val_fraction + test_fraction < 1):
        raise ConfigError(f"split: need 0 <= val < 1, 0 < test < 1, val + test < 1; got {val_fraction}, {test_fraction}")
    if records["record_id"].duplicated().any():
        raise ValueError("record_id must be unique to split by record")
    y = records["label_id"].to_numpy()
    n_min = int(np.bincount(y).min()) if len(y) else 0
    for name, frac in (("test_fraction", test_fraction), ("val_fraction", val_fraction)):
        if frac > 0 and n_min * frac < 1:
            raise ConfigError(f"split.{name}={frac}: the smallest class has {n_min} records, too few to put "
                              f"one in every split; generate more records (n_per_class) or raise the fraction")
    absent = [c for i, c in enumerate(CLASSES) if not (y == i).any()]
    if absent:
        raise ConfigError(f"data: no record of class(es) {absent}; a model is trained on all of {list(CLASSES)}")
    try:
        rest, test = train_test_split(records, test_size=test_fraction, stratify=y, random_state=seed)
        if val_fraction == 0:
            return {"train": rest, "val": rest.iloc[:0], "test": test}
        train, val = train_test_split(rest, test_size=val_fraction / (1 - test_fraction),
                                      stratify=rest["label_id"].to_numpy(), random_state=seed + 1)
    except ValueError:  # scikit-learn: a class too small to stratify once the other split took its share
        train = records.iloc[:0]
    if len(np.unique(train["label_id"])) < len(CLASSES):
        raise ConfigError(f"split: val_fraction={val_fraction} and test_fraction={test_fraction} leave a class without "
                          "training records; lower them or generate more records (n_per_class)")
    return {"train": train, "val": val, "test": test}
