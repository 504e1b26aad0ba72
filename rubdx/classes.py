"""The four classes of docs/contract.md and the rule that reads a label off a simulated outcome."""
from __future__ import annotations

import math

CLASSES: tuple[str, ...] = ("normal", "unbalance", "light_rub", "severe_rub")
CLASS_ID: dict[str, int] = {name: i for i, name in enumerate(CLASSES)}
RUB_CLASSES: tuple[str, ...] = ("light_rub", "severe_rub")  # the classes with blade-casing contact

# ISO 1940-1 balance quality grades, e * Omega in mm/s (docs/contract.md)
NORMAL_MAX_GRADE_MM_S = 2.5  # G2.5
UNBALANCE_MIN_GRADE_MM_S = 6.3  # G6.3
UNBALANCE_MAX_GRADE_MM_S = 40.0  # G40
SEVERE_MIN_CONTACT_FRACTION = 0.5  # severe: contact in more than half of the blade passes


def label_of(contact_fraction: float, unbalance_grade_mm_s: float) -> str | None:
    """The class a record's realized outcome belongs to, or None when it belongs to none
    (grades between G2.5 and G6.3 without contact, or above G40)."""
    if not (math.isfinite(contact_fraction) and math.isfinite(unbalance_grade_mm_s)):
        return None
    if unbalance_grade_mm_s > UNBALANCE_MAX_GRADE_MM_S or unbalance_grade_mm_s < 0:
        return None
    if contact_fraction > SEVERE_MIN_CONTACT_FRACTION:
        return "severe_rub"
    if contact_fraction > 0:
        return "light_rub"
    if unbalance_grade_mm_s <= NORMAL_MAX_GRADE_MM_S:
        return "normal"
    if unbalance_grade_mm_s >= UNBALANCE_MIN_GRADE_MM_S:
        return "unbalance"
    return None
