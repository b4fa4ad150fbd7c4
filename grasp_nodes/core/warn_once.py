"""Warnings once per cause: a controller re-sends its command every tick, so a warning about a
command would otherwise print hundreds of identical lines per skill run (issue 18: "no warning
is printed more than once per skill run for the same cause").

A cause is the message template (the format string before its arguments): "arm target %s beyond
workspace" is one cause whatever the target. The owner (an arm, a hand) lives for one scene, so
the warning prints at most once per scene, which is at most once per skill run; repeats go to
DEBUG with their count. `WarningTally` counts what a run printed, so a trial can show it.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["WarnOnce", "WarningTally", "tally_warnings"]


class WarnOnce:
    """`warning(msg, *args)`: logged at WARNING the first time `msg` is used, at DEBUG after."""

    def __init__(self, logger: logging.Logger) -> None:
        self.log = logger
        self.counts: Counter[str] = Counter()

    def warning(self, msg: str, *args: object) -> None:
        self.counts[msg] += 1
        n = self.counts[msg]
        if n == 1:
            self.log.warning(msg, *args)
        elif self.log.isEnabledFor(logging.DEBUG):
            self.log.debug(msg + " (repeat %d, warned once)", *args, n)


class WarningTally(logging.Handler):
    """Counts WARNING-and-above records by cause: (logger name, message template)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.counts: Counter[tuple[str, str]] = Counter()

    def emit(self, record: logging.LogRecord) -> None:
        self.counts[(record.name, str(record.msg))] += 1

    def repeated(self) -> list[dict]:
        """Causes printed more than once, most repeated first."""
        return [{"logger": name, "message": msg, "count": n}
                for (name, msg), n in self.counts.most_common() if n > 1]

    def total(self) -> int:
        return sum(self.counts.values())


@contextmanager
def tally_warnings(logger: logging.Logger | None = None) -> Iterator[WarningTally]:
    """Count the warnings `logger` (default: the root, i.e. everything that propagates) gets
    while the block runs."""
    target = logging.getLogger() if logger is None else logger
    tally = WarningTally()
    target.addHandler(tally)
    try:
        yield tally
    finally:
        target.removeHandler(tally)
