"""What a viewer tab shows, as plain state: a plan's frames and a hand history.

No viser here, so the rules of playback and of tilting by hand can be tested
without a browser. Every configuration carries its *path*: the steps (over
``NESW``) that lead to it from the board's initial configuration, so the
moves shown to a person always replay with ``tilt replay``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from tiltcore.model import Cell, Instance
from tiltcore.moves import expand
from tiltcore.sim import Frame, Simulator, parse_moves, replay

XY = tuple[Cell, ...]

#: Most moves a script typed into the viewer may expand to.
MAX_SCRIPT_MOVES = 20_000


@dataclass(frozen=True)
class Transition:
    """Configurations to animate through, first to last (one per step)."""

    path: tuple[XY, ...]
    final: Frame


@dataclass
class Entry:
    """One configuration of the hand history and how it was reached."""

    frame: Frame
    path: str  # steps from the board's initial configuration
    steps: tuple[XY, ...] = ()  # configurations after each step of the move that led here
    label: str = ""  # the move as the person gave it ("E" or "tilt E")


class HandTrack:
    """Tilting by hand: steps or full tilts, with undo and redo (DESIGN: viewer)."""

    def __init__(self, instance: Instance):
        self.instance = instance
        self.sim = Simulator(instance)
        self.entries: list[Entry] = [Entry(self.sim.frame(True), "")]
        self.index = 0

    @property
    def current(self) -> Entry:
        return self.entries[self.index]

    def rebase(self, frame: Frame, path: str) -> None:
        """Start a fresh history at ``frame`` (for example a plan's current step)."""
        self.entries = [Entry(frame, path)]
        self.index = 0

    def reset(self) -> Transition:
        """Back to the board's initial configuration; the history starts again."""
        before = self.current.frame.xy
        self.sim.reset()
        self.rebase(self.sim.frame(True), "")
        return Transition((before, self.current.frame.xy), self.current.frame)

    def move(self, direction: str, full_tilt: bool) -> Transition | None:
        """One step (or a full tilt) in ``direction``; None if nothing moves."""
        direction = parse_moves(direction)
        if len(direction) != 1:
            raise ValueError(f"a move is one of N, E, S, W, got {direction!r}")
        sim = self.sim
        sim.set_xy(list(self.current.frame.xy))
        steps: list[XY] = []
        while sim.step(direction):
            steps.append(sim.xy())
            if not full_tilt:
                break
        if not steps:
            return None
        start = self.current.frame.xy
        entry = Entry(
            sim.frame(True),
            self.current.path + direction * len(steps),
            tuple(steps),
            f"tilt {direction}" if full_tilt else direction,
        )
        del self.entries[self.index + 1 :]
        self.entries.append(entry)
        self.index += 1
        return Transition((start, *steps), entry.frame)

    def undo(self) -> Transition | None:
        """Take back the last move; None if there is none."""
        if self.index == 0:
            return None
        entry = self.current
        self.index -= 1
        back = (self.current.frame.xy, *entry.steps[:-1])
        return Transition(tuple(reversed((*back, entry.frame.xy))), self.current.frame)

    def redo(self) -> Transition | None:
        """Play again a move that was taken back; None if there is none."""
        if self.index + 1 >= len(self.entries):
            return None
        start = self.current.frame.xy
        self.index += 1
        return Transition((start, *self.current.steps), self.current.frame)

    def apply_path(self, script: str, limit: int = MAX_SCRIPT_MOVES) -> Transition:
        """Replace the history by a move script played from the initial configuration.

        The script may hold repeat counts and full tilts (:mod:`tiltcore.moves`):
        ``(NESW)x5 S*`` is twenty steps and a full tilt south. Each move is one
        history entry; the path records the steps taken, so it stays a plain
        ``NESW`` string that replays anywhere.
        """
        items = expand(script, limit=limit)
        before = self.current.frame.xy
        self.sim.reset()
        self.rebase(self.sim.frame(True), "")
        path = ""
        for d, full in items:
            steps: list[XY] = []
            if full:
                while self.sim.step(d):
                    steps.append(self.sim.xy())
                path += d * len(steps)
            else:
                self.sim.step(d)
                steps.append(self.sim.xy())
                path += d
            self.entries.append(Entry(self.sim.frame(True), path, tuple(steps), f"tilt {d}" if full else d))
        self.index = len(self.entries) - 1
        return Transition((before, self.current.frame.xy), self.current.frame)

    @property
    def can_undo(self) -> bool:
        return self.index > 0

    @property
    def can_redo(self) -> bool:
        return self.index + 1 < len(self.entries)


@dataclass
class PlanTrack:
    """A plan's step sequence replayed into frames, and where playback stands."""

    moves: str
    frames: list[Frame]
    prefix: str = ""  # steps from the board's initial configuration to frames[0]
    job_id: str | None = None
    index: int = 0
    verified: bool | None = None
    meta: dict = field(default_factory=dict)

    @classmethod
    def of(cls, instance: Instance, moves: str, prefix: str = "", job_id: str | None = None) -> "PlanTrack":
        """Replay ``moves`` step by step from the instance's configuration."""
        moves = parse_moves(moves)
        return cls(moves, replay(instance, moves), prefix, job_id)

    @property
    def last(self) -> int:
        return len(self.moves)

    @property
    def frame(self) -> Frame:
        return self.frames[self.index]

    @property
    def path(self) -> str:
        """Steps from the board's initial configuration to the current frame."""
        return self.prefix + self.moves[: self.index]

    @property
    def assembles(self) -> bool:
        """True if the last frame has the target assembled."""
        return self.frames[-1].assembled

    def go(self, index: int) -> Transition | None:
        """Move the playhead to ``index`` (clamped); None if it does not change."""
        index = max(0, min(self.last, int(index)))
        if index == self.index:
            return None
        start = self.frame.xy
        lo, hi = sorted((self.index, index))
        through = [f.xy for f in self.frames[lo : hi + 1]]
        if index < self.index:
            through.reverse()
        self.index = index
        if len(through) > 2:  # a jump: go straight there
            through = [start, self.frame.xy]
        return Transition(tuple(through), self.frame)
