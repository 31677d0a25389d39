"""Move scripts: move strings with repeat counts and full tilts.

A script is a sequence of items; spaces and commas between them are ignored
and letters may be in either case:

- ``N``, ``E``, ``S``, ``W``: one step in that direction;
- ``N*`` (a letter followed by ``*``): a full tilt, steps in that direction
  until nothing moves;
- ``(...)``: a group of items; groups nest;
- ``x3`` after a letter, a tilt or a group: the item repeated 3 times
  (``Nx3`` is ``NNN``, ``(NE*)x2`` is ``NE*NE*``).

A plain move string over ``NESW`` is a script that expands to itself, so
every place that takes a move string takes a script. Errors name the
position in the script (0-based, counting every character as given) and the
problem.
"""

from __future__ import annotations

from dataclasses import dataclass

from .model import DIRECTIONS, Instance
from .sim import Frame, MoveError, Simulator

#: A step (``full_tilt`` False) or a full tilt in ``direction`` (one of N, E, S, W).
Move = tuple[str, bool]

#: Most moves a script may expand to unless the caller says otherwise.
DEFAULT_LIMIT = 1_000_000

_SKIP = " ,\t\n\r"
TILT_MARK = "*"
REPEAT_MARK = "x"
#: Deepest nesting of groups.
MAX_DEPTH = 64


class MoveScriptError(MoveError):
    """A move script that cannot be read; ``index`` is where, ``problem`` what."""

    def __init__(self, script: str, index: int, problem: str):
        ValueError.__init__(self, f"moves[{index}]: {problem}")
        self.field = "moves"
        self.index = index
        self.problem = problem
        self.script = script


class TooLong(MoveScriptError):
    """A script that expands to more than ``limit`` moves."""

    def __init__(self, script: str, index: int, problem: str, limit: int):
        super().__init__(script, index, problem)
        self.limit = limit


@dataclass
class _Group:
    items: list  # of (_Group | Move, count)
    length: int = 0


class _Parser:
    def __init__(self, script: str, limit: int):
        self.s = script
        self.i = 0
        self.limit = limit
        self.depth = 0

    def fail(self, problem: str, at: int | None = None) -> MoveScriptError:
        return MoveScriptError(self.s, self.i if at is None else at, problem)

    def skip(self) -> None:
        while self.i < len(self.s) and self.s[self.i] in _SKIP:
            self.i += 1

    def peek(self) -> str:
        self.skip()
        return self.s[self.i] if self.i < len(self.s) else ""

    def group(self, opened_at: int | None) -> _Group:
        out = _Group([])
        while True:
            ch = self.peek()
            at = self.i
            if ch == "":
                if opened_at is not None:
                    raise self.fail("'(' is never closed", opened_at)
                return out
            if ch == ")":
                if opened_at is None:
                    raise self.fail("')' closes no group")
                self.i += 1
                return out
            if ch == "(":
                if self.depth >= MAX_DEPTH:
                    raise self.fail(f"groups nest at most {MAX_DEPTH} deep")
                self.i += 1
                self.depth += 1
                item: _Group | Move = self.group(at)
                self.depth -= 1
                size = item.length
                if self.peek() == TILT_MARK:
                    raise self.fail("'*' marks a full tilt and follows a direction letter, not a group")
            elif ch.upper() in DIRECTIONS:
                self.i += 1
                tilt = self.peek() == TILT_MARK
                if tilt:
                    self.i += 1
                item, size = (ch.upper(), tilt), 1
            elif ch == TILT_MARK:
                raise self.fail("'*' marks a full tilt and follows a direction letter (N*, E*, S*, W*)")
            elif ch.isdigit():
                raise self.fail(f"a repeat count is written with an x before it, right after the move or group (Nx{ch}, (NE)x{ch})")
            elif ch.lower() == REPEAT_MARK:
                raise self.fail(f"{ch!r} is not one of N, E, S, W; x<count> after a move or a group repeats it (Nx3)")
            else:
                raise self.fail(f"{ch!r} is not one of N, E, S, W, '*', '(', ')' or x<count>")
            count = self.count()
            out.items.append((item, count))
            out.length += size * count
            if out.length > self.limit:
                raise TooLong(self.s, at, f"the script expands to more than {self.limit} moves", self.limit)

    def count(self) -> int:
        if self.peek().lower() != REPEAT_MARK:
            return 1
        at = self.i
        self.i += 1
        start = self.i
        while self.i < len(self.s) and self.s[self.i].isdigit():
            self.i += 1
        if self.i == start:
            raise self.fail(f"{self.s[at]!r} is not one of N, E, S, W; x<count> after a move or a group repeats it (Nx3)", at)
        n = int(self.s[start:self.i])
        if n < 1:
            raise self.fail("a repeat count is at least 1", start)
        return n


def _flatten(g: _Group, out: list[Move]) -> None:
    for item, count in g.items:
        if isinstance(item, _Group):
            part: list[Move] = []
            _flatten(item, part)
            out.extend(part * count)
        else:
            out.extend([item] * count)


def expand(script: str, limit: int = DEFAULT_LIMIT) -> list[Move]:
    """The moves a script stands for, in order.

    Parameters
    ----------
    script
        Letters N, E, S, W (steps), ``N*`` style full tilts, ``(...)`` groups
        and ``x<count>`` repeats; spaces and commas are ignored.
    limit
        Most moves the script may expand to; longer ones are refused before
        anything is expanded.

    Returns
    -------
    list of (direction, full_tilt)
        One entry per move.

    Raises
    ------
    MoveScriptError
        With the position and the problem, for anything else.
    """
    if not isinstance(script, str):
        raise MoveScriptError(str(script), 0, "a move script is a string")
    parser = _Parser(script, limit)
    tree = parser.group(None)
    out: list[Move] = []
    _flatten(tree, out)
    return out


def to_string(moves: list[Move]) -> str:
    """The expanded moves written out: a letter per step, ``N*`` for a full tilt."""
    return "".join(d + (TILT_MARK if t else "") for d, t in moves)


def plain(moves: list[Move]) -> str | None:
    """The moves as a plain ``NESW`` string if none is a full tilt, else None."""
    if any(t for _, t in moves):
        return None
    return "".join(d for d, _ in moves)


def play(sim: Simulator, moves: list[Move], full_tilt: bool = False) -> list[bool]:
    """Play moves on ``sim`` (``full_tilt``: every move is a tilt); whether each moved anything."""
    return [sim.tilt(d) if (t or full_tilt) else sim.step(d) for d, t in moves]


def replay(instance: Instance, moves: list[Move], full_tilt: bool = False, first: int = 0) -> list[Frame]:
    """Frames after loading and after each move (``frames[k]`` after ``moves[k-1]``), from frame ``first`` on.

    ``full_tilt`` makes every move a tilt (the ``--tilt`` flag, the API's
    ``mode: tilt``); otherwise moves marked as tilts tilt and the rest step.
    The rules are the simulator's. Moves before frame ``first`` are played
    without keeping their frames, so a page late in a long plan costs its
    own frames, not all those before it.
    """
    sim = Simulator(instance)
    moved = play(sim, moves[:first], full_tilt)
    frames = [sim.frame(moved[-1] if moved else True)]
    for d, t in moves[first:]:
        moved = sim.tilt(d) if (t or full_tilt) else sim.step(d)
        frames.append(sim.frame(moved))
    return frames


class TooManySteps(ValueError):
    """A plan whose moves, full tilts written out, take more than ``limit`` steps."""

    def __init__(self, limit: int, move: int):
        super().__init__(f"more than {limit} steps by move {move}")
        self.limit = limit
        self.move = move


@dataclass(frozen=True)
class Played:
    """A plan as the simulator played it, in the form plans are kept and compared.

    ``steps`` holds every step that moved something (a full tilt written out
    as its steps, a step that moves nothing left out), so its length is the
    plan's length as the planners count it; ``frame`` is the configuration
    it leaves, and ``first_assembled`` the number of steps after which the
    target first stood (None if it never did).
    """

    steps: str
    frame: Frame
    first_assembled: int | None


def play_plan(instance: Instance, moves: list[Move], limit: int = DEFAULT_LIMIT) -> Played:
    """Play ``moves`` from the instance's start, step by step; TooManySteps past ``limit`` steps."""
    sim = Simulator(instance)
    steps: list[str] = []
    first = 0 if sim.assembled() else None
    for k, (d, full) in enumerate(moves):
        while sim.step(d):
            steps.append(d)
            if len(steps) > limit:
                raise TooManySteps(limit, k)
            if first is None and sim.assembled():
                first = len(steps)
            if not full:
                break
    return Played("".join(steps), sim.frame(), first)
