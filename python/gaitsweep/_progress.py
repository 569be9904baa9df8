"""Progress of a run as a notebook shows it: a tqdm bar (``tqdm.auto``:
a widget in Jupyter, a line in a terminal), the caller's own
``progress(done, total)``, or nothing.

The compiled module calls the function it is given from the thread that
called ``gaitsweep.run``, with the interpreter attached, whenever the
count of finished jobs has changed (at most ten times a second) and once
at the end; ``done`` counts the jobs a resumed run found done already.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any, Callable, Union

if TYPE_CHECKING:
    from typing_extensions import TypeAlias

__all__ = ["Progress", "ProgressCallback", "reporter"]

ProgressCallback: TypeAlias = Callable[[int, int], object]
"""Called as ``progress(done, total)``, in jobs."""

Progress: TypeAlias = Union[bool, ProgressCallback, None]
"""``None``: a tqdm bar if tqdm is installed, else nothing; ``True``: a tqdm
bar (tqdm must be installed); ``False``: nothing; a callable: it is called."""


@contextlib.contextmanager
def reporter(progress: Progress) -> Iterator[ProgressCallback | None]:
    """The function the compiled module calls for `progress`, if any; a bar
    it opens is closed when the block ends (also on an error)."""
    if progress is False:
        yield None
        return
    if progress is not None and progress is not True:
        if not callable(progress):
            raise TypeError(
                f"progress: None, True, False or a callable progress(done, total), not {type(progress).__name__}"
            )
        yield progress
        return
    try:
        from tqdm.auto import tqdm
    except ImportError:
        if progress is True:
            raise ImportError("progress=True draws a tqdm bar: pip install 'gaitsweep[progress]'") from None
        yield None
        return
    bars: list[Any] = []  # the bar, once the run has started

    def update(done: int, total: int) -> None:
        if not bars:
            bars.append(tqdm(total=total, initial=done, unit="job"))
        else:
            bars[0].update(done - bars[0].n)

    try:
        yield update
    finally:
        for bar in bars:
            bar.close()
