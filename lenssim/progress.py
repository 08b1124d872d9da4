"""Progress reporting for long commands: a tqdm bar with an ETA on a terminal, plain lines otherwise.

The command line creates one :class:`Progress` per long step (the checks of ``lenssim validate``,
the passes of a render); library code only ever sees a plain callback ``progress(done, total)``,
so the API stays free of any terminal handling. tqdm is imported only when a bar is drawn.
"""

from __future__ import annotations

import sys
import time


def _fmt_s(seconds: float) -> str:
    """``75.3`` → ``'1:15'``; ``4.2`` → ``'4.2 s'``.

    Examples
    --------
    >>> _fmt_s(4.2), _fmt_s(75.3), _fmt_s(3725)
    ('4.2 s', '1:15', '1:02:05')
    """
    if seconds < 60:
        return f"{seconds:.1f} s"
    m, s = divmod(int(round(seconds)), 60)
    h, m = divmod(m, 60)
    return f"{h}:{m:02d}:{s:02d}" if h else f"{m}:{s:02d}"


class Progress:
    """``total`` steps of ``desc``: a bar on a terminal, one line per step elsewhere.

    Parameters
    ----------
    total
        Number of steps.
    desc
        What is counted (``"checks"``, ``"passes"``).
    enabled
        False for ``-q``: nothing is shown.
    stream
        Where to write (default: standard output, as the issue asks: plain lines when it is not a
        terminal).
    bar
        Force a bar (True) or plain lines (False); default: a bar when ``stream`` is a terminal.

    Examples
    --------
    >>> import io
    >>> out = io.StringIO()
    >>> p = Progress(2, "checks", stream=out)
    >>> p.update("a"); p.update("b"); p.close()
    >>> print(out.getvalue().splitlines()[0].split(",")[0])
    checks 1/2: a
    """

    def __init__(self, total: int, desc: str, *, enabled: bool = True, stream=None, bar: bool | None = None):
        self.total, self.desc, self.enabled = int(total), desc, enabled
        self.stream = sys.stdout if stream is None else stream
        self.done = 0
        self.t0 = time.perf_counter()
        self._bar = None
        if enabled and (bar if bar is not None else _isatty(self.stream)):
            from tqdm import tqdm

            self._bar = tqdm(total=self.total, desc=desc, file=self.stream, unit=desc.rstrip("s") or "step")

    def update(self, what: str = "", n: int = 1) -> None:
        """One step (``n`` steps) done; ``what`` names it."""
        self.done += n
        if not self.enabled:
            return
        if self._bar is not None:
            if what:
                self._bar.set_postfix_str(what, refresh=False)
            self._bar.update(n)
            return
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / self.done * (self.total - self.done) if self.done else float("nan")
        label = f": {what}" if what else ""
        print(
            f"{self.desc} {self.done}/{self.total}{label}, {_fmt_s(elapsed)} elapsed, ETA {_fmt_s(eta)}",
            file=self.stream,
            flush=True,
        )

    def write(self, line: str) -> None:
        """Print a line without breaking the bar."""
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.write(line, file=self.stream)
        else:
            print(line, file=self.stream, flush=True)

    def callback(self, done: int, total: int) -> None:
        """``progress(done, total)`` as the renderer calls it after each pass."""
        if total != self.total:
            self.total = total
            if self._bar is not None:
                self._bar.total = total
        self.update(n=done - self.done)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False
