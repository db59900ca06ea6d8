"""One exception root: the CLI turns a `BopaskError` into one stderr line and exit status 2."""

from __future__ import annotations

from pathlib import Path


class BopaskError(Exception):
    """Bad input: names the offending file (when there is one) and what is wrong with it."""

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = None if path is None else str(path)
        self.message = message
        super().__init__(self.line())

    def line(self) -> str:
        """The one-line form printed on stderr: `<file>: <problem>`."""
        return f"{self.path}: {self.message}" if self.path else self.message


class InputError(BopaskError):
    """A file is missing, unreadable, malformed or inconsistent."""


class FrameSkipped(BopaskError):
    """A frame cannot be used (no depth, no visible object, ...); generation counts it and goes on.
    `scene_id`, `im_id`: the frame, when the raiser knows it (the path is for people to read)."""

    def __init__(self, message: str, path: str | Path | None = None, scene_id: int | None = None,
                 im_id: int | None = None) -> None:
        super().__init__(message, path)
        self.scene_id, self.im_id = scene_id, im_id


class WorkerDied(Exception):
    """A worker process ended abruptly (killed, out of memory, crashed): not bad input, so exit status 1;
    the units stored so far are kept and a rerun resumes after them."""
