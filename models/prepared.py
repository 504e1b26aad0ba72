"""One recording (or DATASET record) made ready for a model, or the reason it is not: what
``models.predict`` prepares and classifies, and ``models.row_flags`` judges."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rubdx.recordings import DEFAULT_N_BLADES


@dataclass
class Prepared:
    """One input ready for the model, or the reason it is not."""

    file: str
    windows: np.ndarray | None = None  # (n_windows, n_samples) float32 at the model's rate
    fs_hz: float | None = None  # the recording's own rate
    speed_hz: float | None = None
    speed_source: str | None = None
    n_blades: int = DEFAULT_N_BLADES
    error: str = ""
    record_id: str | None = None
    scaling: str = ""  # what turned the file's raw values into m/s^2 (rubdx.recordings.Recording); '': not read
    speed_confidence: float = float("nan")  # of an estimated speed, 0-1 (record_speed_confidence); NaN: given
    signal_speed_hz: float = float("nan")  # beside a given speed, the signal's own where it is confident and
    #                                        differs by more than SPEED_DISAGREEMENT (row_flags.check_given_speed); NaN: agrees
    stated_unit: str | None = None  # the unit its file states (Recording.unit), where no scale= was given
    #                                 (row_flags.unread_unit)
    clipped: tuple | None = None  # (rails, samples) where its raw samples pile up at an extreme (row_flags.clipped_rails)
    read_at: np.ndarray | None = None  # the windows its row was read from (classify: pooling.read_windows); None: all
    window_starts: np.ndarray | None = None  # each window's first sample at the model's rate; None: k * n_samples
    #                                          (predict.fit_to_model: the last one ends where the recording does)

    def window_start_s(self, k: int, fs_hz: float) -> float:
        """When window ``k`` starts in the recording (s), its samples at the model's rate ``fs_hz``."""
        start = k * self.windows.shape[1] if self.window_starts is None else int(self.window_starts[k])
        return start / fs_hz

    @property
    def windows_read(self) -> np.ndarray | None:
        """The windows its row was read from (all before ``classify`` picks them, or for a rub in part
        the rub's own): what the report's evidence and weights read, as the row did."""
        return self.windows if self.windows is None or self.read_at is None else self.windows[self.read_at]
