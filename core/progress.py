"""Progress of long work as a fraction from 0 to 1 (pure Python, no bpy): a callback
``progress(fraction)`` that the work calls as it goes, and the part of it one stage fills
(``span``), so that stages nest without knowing where they sit in the whole."""

from __future__ import annotations


def span(progress, start: float, end: float):
    """A callback for one stage that reports its own 0..1 as ``start``..``end`` of
    ``progress`` (None when ``progress`` is None: nothing to report to)."""
    if progress is None:
        return None
    start, end = float(start), float(end)

    def report(fraction: float) -> None:
        progress(start + (end - start) * min(max(float(fraction), 0.0), 1.0))

    return report


def stages(progress, ends):
    """Callbacks, one per stage, for stages that fill ``progress`` up to each of ``ends`` in
    turn (increasing fractions, the last 1.0): stage i spans ends[i - 1]..ends[i]."""
    starts = (0.0, *ends[:-1])
    return [span(progress, a, b) for a, b in zip(starts, ends)]
