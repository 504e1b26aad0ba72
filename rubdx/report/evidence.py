"""The evidence behind a label, in full: the paper's signatures on this recording, each against
its threshold (issue 15).

The items are ``rubdx.models.signatures.signatures`` of the features the model read (the median over
the recording's windows, as ``rubdx predict``'s ``evidence`` column, whose short text is the
same items' ``short`` parts), plus the blade slots ringing in the envelope of the whole recording
(``rubdx.report.blades``). ``evidence_html`` renders them as the report's Evidence section.
"""
from __future__ import annotations

import html

from rubdx.models.explain import window_frame
from rubdx.models.loading import LoadedModel
from rubdx.models.prepared import Prepared
from rubdx.models.signatures import Signature

VERDICT = {True: "yes", False: "no", None: "(no threshold)"}


def recording_features(model: LoadedModel, prep: Prepared) -> dict[str, float] | None:
    """The features ``model`` reads on the windows ``prep``'s row was read from (at the model's rate;
    ``Prepared.windows_read``), median over them as ``rubdx.models.predict.classify`` takes them for
    the ``evidence`` column; None for a model without named features (a CNN logged before its
    severity regressors)."""
    frame = window_frame(prep.windows_read, model.domain.fs_hz, prep.speed_hz, prep.n_blades)
    features = model.predict_explained(frame)[1]
    return None if features is None else features.median().to_dict()


def evidence_html(short: str, items: list[Signature]) -> str:
    """The short evidence text and a table of the signatures: measured, threshold, whether it
    stands beyond it, and what it indicates; all escaped."""
    rows = "\n".join(
        f'<tr class="{"present" if s.present else "absent"}"><th>{html.escape(s.name)}</th>'
        f"<td>{html.escape(s.measured)}</td><td>{html.escape(s.threshold)}</td>"
        f"<td>{VERDICT[None if s.present is None else bool(s.present)]}</td><td>{html.escape(s.meaning)}</td></tr>"
        for s in items)
    head = "<tr><th>signature</th><th>measured</th><th>threshold</th><th>beyond it</th><th>what it indicates</th></tr>"
    return (f'<p>Short form (the <code>evidence</code> column of rubdx predict): <code>{html.escape(short)}</code></p>'
            f'<table class="evidence">\n{head}\n{rows}\n</table>')
