"""The ``tilt`` command: generate, show, replay, render, convert, solve, bench, report, serve.

Bad input ends with one line on stderr naming the file, the field and the
problem, and exit status 2.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Sequence

from . import formats
from .formats import FormatError
from .model import Instance, InstanceError
from .sim import MoveError, Simulator, parse_moves

EXIT_BAD_INPUT = 2


class CliError(Exception):
    """A user error to print as one line and exit with status 2."""


def _load(path: str) -> Instance:
    return formats.load(path)


# -- show ---------------------------------------------------------------------------


def render(instance: Instance, sim: Simulator | None = None) -> str:
    """The configuration as text: walls, tiles by kind, seed, target, bonds.

    Cells stand two columns apart; ``-`` and ``|`` between tiles mark bonds.
    ``#`` wall, ``.`` open, ``+`` empty target cell, ``@`` seed, letters tiles
    by kind (upper case on a target cell).
    """
    sim = sim or Simulator(instance)
    b = instance.board
    xy = sim.xy()
    target = instance.target_set
    kinds: dict[tuple, str] = {}
    for t in instance.tiles:
        if not t.fixed and t.glues not in kinds:
            kinds[t.glues] = chr(ord("a") + len(kinds) % 26)
    grid = [[" "] * (2 * b.width - 1) for _ in range(2 * b.height - 1)]
    for y in range(b.height):
        for x in range(b.width):
            grid[2 * y][2 * x] = "#" if b.blocked[y, x] else ("+" if (x, y) in target else ".")
    where = {}
    for i, (t, (x, y)) in enumerate(zip(instance.tiles, xy)):
        ch = "@" if t.fixed else kinds[t.glues]
        grid[2 * y][2 * x] = ch.upper() if (x, y) in target else ch
        where[(x, y)] = i
    for group in sim.polyominoes():
        cells = {xy[i] for i in group}
        for x, y in cells:
            if (x + 1, y) in cells:
                grid[2 * y][2 * x + 1] = "-"
            if (x, y + 1) in cells:
                grid[2 * y + 1][2 * x] = "|"
    lines = ["".join(row).rstrip() for row in grid]
    legend = [f"{ch}: glues N,E,S,W = {','.join(g or '-' for g in glues)}" for glues, ch in kinds.items()]
    if instance.has_seed:
        seed = instance.seed
        legend.insert(0, f"@: seed, glues {','.join(g or '-' for g in seed.glues)}")
    rules = instance.glue_rules
    legend.append(
        "rules: " + (" ".join(f"{a}-{b}" for a, b in rules.sorted_pairs()) or "none")
        + (" (equal glues stick)" if rules.reflexive else "")
    )
    status = "assembled" if sim.assembled() else "not assembled"
    head = f"{instance.name or 'instance'}: {b.width}x{b.height}, {len(instance.tiles)} tiles, target {len(target)} cells, {status}"
    return "\n".join([head, *lines, *legend])


def cmd_show(args: argparse.Namespace) -> int:
    inst = _load(args.file)
    sim = Simulator(inst)
    for m in parse_moves(args.moves or ""):
        (sim.tilt if args.tilt else sim.step)(m)
    print(render(inst, sim))
    return 0


# -- replay -------------------------------------------------------------------------


def replay_summary(instance: Instance, moves: str | list, full_tilt: bool = False) -> dict:
    """The configuration after ``moves`` (a move script, or expanded moves) in the replay --json contract.

    ``moved`` has one entry per expanded move.
    """
    from .moves import expand, replay as replay_moves

    frames = replay_moves(instance, expand(moves) if isinstance(moves, str) else moves, full_tilt)
    last = frames[-1]
    return {
        "tiles": [
            {"x": x, "y": y, "glues": list(t.glues), "fixed": t.fixed}
            for t, (x, y) in zip(instance.tiles, last.xy)
        ],
        "polyominoes": [list(p) for p in last.polyominoes],
        "assembled": last.assembled,
        "moved": [f.moved for f in frames[1:]],
    }


def cmd_replay(args: argparse.Namespace) -> int:
    from .moves import expand, play

    inst = _load(args.file)
    moves = expand(args.moves or "")
    summary = replay_summary(inst, moves, args.tilt)
    if args.json:
        print(json.dumps(summary))
    else:
        sim = Simulator(inst)
        play(sim, moves, args.tilt)
        print(render(inst, sim))
        idle = sum(1 for m in summary["moved"] if not m)
        print(f"{len(moves)} moves, {idle} moved nothing; {'assembled' if summary['assembled'] else 'not assembled'}")
    return 0


# -- render (pictures and animations) ------------------------------------------------------


def _job_solution(url: str, token: str | None) -> tuple[dict, str]:
    """A job's solution from the service: the reply and the URL it came from.

    ``url`` is the job (``.../api/jobs/7``), its solution route, or its viewer page (``.../viewer/job/7``).
    """
    import re

    import httpx

    url = url.rstrip("/")
    m = re.match(r"^(https?://[^/]+)(?:/.*)?/viewer/job/(\d+)$", url)
    if m:
        url = f"{m.group(1)}/api/jobs/{m.group(2)}"
    if not re.match(r"^https?://", url):
        raise CliError(f"--job: {url!r} is not an http(s) URL of a job (http://HOST:PORT/api/jobs/ID)")
    sol_url = url if url.endswith("/solution") else f"{url}/solution"
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    try:
        r = httpx.get(sol_url, headers=headers, timeout=30)
    except httpx.HTTPError as e:
        raise CliError(f"--job: {sol_url}: {e}") from None
    if r.status_code != 200:
        try:
            detail = r.json().get("detail", r.text)
        except ValueError:
            detail = r.text.strip()[:200]
        raise CliError(f"--job: {sol_url}: {r.status_code} {detail}")
    body = r.json()
    if not isinstance(body, dict) or not isinstance(body.get("moves"), str):
        raise CliError(f"--job: {sol_url}: the reply has no moves")
    return body, sol_url


def _job_board(sol_url: str, board_id: int, token: str | None) -> Instance:
    import httpx

    base = sol_url.split("/api/", 1)[0]
    url = f"{base}/api/boards/{board_id}/instance"
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    try:
        r = httpx.get(url, headers=headers, timeout=60)
    except httpx.HTTPError as e:
        raise CliError(f"--job: {url}: {e}") from None
    if r.status_code != 200:
        raise CliError(f"--job: {url}: {r.status_code} {r.text.strip()[:200]}")
    return formats.from_data(r.json())


def cmd_render(args: argparse.Namespace) -> int:
    import os

    from . import render as R

    suffix = Path(args.output).suffix.lower()
    if suffix not in (".png", ".svg", ".gif", ".mp4"):
        raise CliError(f"-o: {args.output!r}: the name must end in .png, .svg, .gif or .mp4")
    if args.moves is not None and args.job:
        raise CliError("--moves, --job: give one of them, not both")
    moves = args.moves or ""
    inst = _load(args.file) if args.file else None
    if args.job:
        token = args.token or os.environ.get("TILT_TOKEN")
        sol, sol_url = _job_solution(args.job, token)
        moves = sol["moves"]
        if inst is None:
            inst = _job_board(sol_url, int(sol["board_id"]), token)
        if sol.get("tiles"):
            inst = inst.with_positions([tuple(c) for c in sol["tiles"]])
    if inst is None:
        raise CliError("FILE: an instance file is needed (or --job URL, whose board is then fetched)")
    bar = None
    progress = None
    if suffix in (".gif", ".mp4") and not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=0, unit="frame", desc=Path(args.output).name, file=sys.stderr, leave=False,
                   disable=not sys.stderr.isatty())

        def progress(done: int, total: int) -> None:
            if bar.total != total:
                bar.total = total
            bar.update(done - bar.n)
    try:
        info = R.render_file(inst, args.output, moves, full_tilt=args.tilt, width=args.width, fps=args.fps,
                             smooth=args.smooth, start=args.start, end=args.end, progress=progress)
    except R.RenderError as e:
        raise CliError(f"--{e.field}: {e.problem}" if e.field != "output" else f"-o: {e.problem}") from None
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        what = f"{info['frames']} frames" if info["frames"] > 1 else "1 picture"
        print(f"wrote {args.output} ({what}, steps {info['steps'][0]}-{info['steps'][1]})", file=sys.stderr)
    return 0


# -- convert -------------------------------------------------------------------------


def cmd_convert(args: argparse.Namespace) -> int:
    inst = _load(args.file)
    formats.save(inst, args.output, to=args.to)
    return 0


# -- generate ------------------------------------------------------------------------


def cmd_generate(args: argparse.Namespace) -> int:
    from . import generate

    try:
        if args.set:
            if args.output in (None, "-"):
                raise CliError("--set: needs -o DIR, the folder to write the instances into")
            count = generate.write_set(args.set, args.output, per_cell=args.per_cell, to=args.to)
            print(f"wrote {count} instances to {args.output}", file=sys.stderr)
            return 0
        missing = [f"--{n.replace('_', '-')}" for n in ("board", "size", "target_size") if getattr(args, n) is None]
        if missing:
            raise CliError(f"generate: {', '.join(missing)} required (or --set NAME)")
        inst = generate.generate(
            board=args.board, size=args.size, target_size=args.target_size, extra=args.extra,
            glues=args.glues, fixed=args.fixed, seed=args.seed,
        )
    except generate.ParameterError as e:
        raise CliError(f"--{e.field.replace('_', '-')}: {e.problem}") from None
    if args.output in (None, "-"):
        print(formats.dumps(inst, args.to))
    else:
        formats.save(inst, args.output, to=args.to)
    return 0


# -- solve ---------------------------------------------------------------------------


def solve_timeout(timeout: float | None, nodes: int | None) -> float | None:
    """The cap of ``tilt solve``: as given, else 10 s, else none when a node budget alone bounds the work."""
    if timeout is not None:
        return timeout
    return None if nodes is not None else 10.0


def cmd_solve(args: argparse.Namespace) -> int:
    from . import planners
    from .progress import ProgressLine

    inst = _load(args.file)
    options = json.loads(args.options) if args.options else {}
    if not isinstance(options, dict):
        raise CliError("--options: expected a JSON object")
    if args.shorten is not None:
        options["shorten"] = args.shorten
    if args.improve:
        options["improve"] = True
    if args.workers is not None:
        if args.workers < 1:
            raise CliError("--workers: must be at least 1")
        options["workers"] = args.workers
    if args.dask and args.planner != "auto":
        raise CliError("--dask: only the planner auto runs members on a cluster")
    if args.planner in planners.names() and planners.get(args.planner).parallel:
        options.setdefault("workers", len(os.sched_getaffinity(0)))
    if args.planner == "auto":
        if args.dask:
            from . import runs  # noqa: F401 -- the run layer gives the planners their way to the cluster

            options["dask"] = args.dask
    if args.planner in planners.names():
        # compile or load the kernels before the planner's clock starts
        from .warm import warm

        def say(line: str) -> None:
            if not args.quiet:
                print(f"tilt: {line}", file=sys.stderr, flush=True)

        took = warm([args.planner], say=say)
        if took > 2:
            say(f"kernels compiled in {took:.0f} s (once per install)")
    line = ProgressLine(sys.stderr) if sys.stderr.isatty() and not args.quiet else None
    try:
        result = planners.solve(
            inst, args.planner, timeout=solve_timeout(args.timeout, args.max_nodes), max_nodes=args.max_nodes,
            max_mb=args.max_mb,
            progress=line, options=options,
        )
    except planners.PlannerError as e:
        raise CliError(f"--planner: {e}") from None
    finally:
        if line:
            line.close()
    out = result.to_dict()
    out.pop("extra", None)
    out.update({k: v for k, v in result.extra.items() if k != "traceback"})
    out["instance"] = inst.name or Path(args.file).name
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{result.status}: {result.length} moves in {result.seconds:.2f} s, {result.nodes} nodes, peak {result.peak_mb:.1f} MB"
              + (f", none shorter than {result.lower_bound}" if result.lower_bound is not None else "")
              + (f" ({result.reason})" if result.reason else ""))
        if result.moves:
            print(result.moves)
    return 0


# -- bench / report / serve ----------------------------------------------------------------


def cmd_bench(args: argparse.Namespace) -> int:
    from . import bench

    return bench.main(args)


def cmd_report(args: argparse.Namespace) -> int:
    from . import report

    return report.main(args)


def cmd_serve(args: argparse.Namespace) -> int:
    from app.main import serve

    return serve(host=args.host, port=args.port) or 0


def _keep_plan(tilt, board_id: int, args: argparse.Namespace) -> int:
    """``tilt submit --plan``: keep a plan of the new board and say how it stands against the board's record."""
    script = Path(args.plan[1:]).read_text() if args.plan.startswith("@") else args.plan
    plan = tilt.upload_plan(board_id, script, name=args.name)
    board = tilt.board(board_id)
    if args.json:
        print(json.dumps({**plan.raw, "board": {k: board.raw.get(k) for k in
                                                ("id", "best_length", "best_plan_id", "lower_bound", "closed")}}))
        return 0
    bound = f", none shorter than {board.lower_bound}" if board.lower_bound is not None else ""
    print(f"plan {plan.id} of board {board_id}: {plan.length} step{'s' * (plan.length != 1)} (best known {board.best_length}{bound})")
    return 0


def cmd_submit(args: argparse.Namespace) -> int:
    """Send an instance to a running service, submit a job, and (with --wait) print its plan like ``solve``."""
    import os

    from app.client import Client, ServiceError

    token = args.token or os.environ.get("TILT_TOKEN") or None
    path = Path(args.file)
    if not path.is_file():
        raise CliError(f"{args.file}: no such file")
    try:
        with Client(args.url, token=token or "") as tilt:
            board = tilt.create_board(path)
            if args.plan is not None:
                return _keep_plan(tilt, board.id, args)
            job = tilt.submit(board.id, planner=args.planner, timeout_s=args.timeout,
                              options={"improve": True} if args.improve else None)
            if not args.wait:
                if args.json:
                    print(json.dumps(job.raw))
                else:
                    print(f"job {job.id} {job.status} (board {board.id}): {tilt.url}/api/jobs/{job.id}")
                return 0
            job = tilt.wait(job.id)
            moves = tilt.solution(job.id).moves if job.status == "solved" else ""
    except ServiceError as e:
        raise CliError(f"{args.url}: {e}") from None
    result = job.result or {}
    out = {
        "status": result.get("status") or job.status, "moves": moves, "length": result.get("length", len(moves)),
        "seconds": result.get("seconds", 0.0), "nodes": result.get("nodes", 0), "peak_mb": result.get("peak_mb", 0.0),
        "verified": bool(result.get("verified", False)), "planner": job.planner, "lower_bound": result.get("lower_bound"),
        "reason": result.get("reason") or job.reason, "instance": board.name or path.name,
        "job_id": job.id, "board_id": board.id,
    }
    if args.json:
        print(json.dumps(out))
    else:
        print(f"{out['status']}: {out['length']} moves in {out['seconds']:.2f} s, {out['nodes']} nodes, "
              f"peak {out['peak_mb']:.1f} MB" + (f" ({out['reason']})" if out["reason"] else ""))
        if moves:
            print(moves)
    return 0


# -- parser --------------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    from .planners import DEFAULT_PLANNER, names

    p = argparse.ArgumentParser(prog="tilt", description="Motion plans for assembling polyominoes in the tilt model.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    g = sub.add_parser("generate", help="make a random instance (paper, Sec. IV-A) or a whole instance set")
    g.add_argument("--board", choices=["cave", "maze"], help="board type")
    g.add_argument("--size", type=int, help="board edge length")
    g.add_argument("--target-size", type=int, help="tiles in the target shape")
    g.add_argument("--extra", type=int, default=0, help="tiles beyond the target's (default 0)")
    g.add_argument("--glues", type=int, default=1, help="number of glue labels (default 1)")
    g.add_argument("--fixed", action="store_true", help="place a fixed seed tile inside the target")
    g.add_argument("--seed", type=int, default=0, help="random seed (same parameters and seed, same file)")
    g.add_argument("--set", choices=["instanceset1", "instanceset2"], help="write the paper's whole grid into -o DIR")
    g.add_argument("--per-cell", type=int, default=5, help="instances per parameter combination with --set")
    g.add_argument("--to", choices=["reference", "native"], default="reference",
                   help="file format (default reference: readable by the 2023 code too)")
    g.add_argument("-o", "--output", help="output file (directory with --set); '-' or none for stdout")
    g.set_defaults(fn=cmd_generate)

    s = sub.add_parser("solve", help="plan moves that assemble the target")
    s.add_argument("file")
    s.add_argument("--planner", default=DEFAULT_PLANNER, help=f"one of {', '.join(names())} (default {DEFAULT_PLANNER})")
    s.add_argument("--timeout", type=float, help="seconds at most, a cap (default 10; none with --nodes alone)")
    s.add_argument("--nodes", "--max-nodes", dest="max_nodes", type=int,
                   help="work in stored nodes: below the timeout the same plan on any machine (status budget past it)")
    s.add_argument("--max-mb", type=float, help="stop with status budget before the search uses this much memory")
    s.add_argument("--options", help="planner options as a JSON object")
    s.add_argument("--shorten", action=argparse.BooleanOptionalAction, default=None, help="shorten the plan afterwards")
    s.add_argument("--workers", type=int, metavar="N",
                   help="auto, mmp, mmpt, dfp: work on N processes (default: every core); same plan, sooner")
    s.add_argument("--dask", metavar="ADDRESS",
                   help="auto: run the portfolio's members on the Dask scheduler at ADDRESS ('local': a LocalCluster "
                        "of --workers workers); same plan")
    s.add_argument("--improve", action="store_true",
                   help="auto: keep shortening the plan until the time limit, reporting each shorter plan")
    s.add_argument("--json", action="store_true", help="print the result as one JSON object")
    s.add_argument("-q", "--quiet", action="store_true", help="no progress line")
    s.set_defaults(fn=cmd_solve)

    r = sub.add_parser("replay", help="play a move string and print the configuration it leads to",
                       description="Play moves from the instance's start and print the configuration they lead to."
                       " --moves takes a move script: letters N, E, S, W are steps, a letter followed by * is a"
                       " full tilt (N* steps north until nothing moves), (...) groups moves, and x<count> after a"
                       " letter, a tilt or a group repeats it: 'Nx3' is NNN, '(NE)x5 S*' is NENENENENE then a"
                       " full tilt south. Spaces and commas are ignored; case does not matter.")
    r.add_argument("file")
    r.add_argument("--moves", default="", help="a move script, e.g. NNEW or '(NESW)x5 S* Wx2'")
    r.add_argument("--tilt", action="store_true", help="each move is a full tilt instead of one step")
    r.add_argument("--json", action="store_true", help="print tiles, polyominoes, assembled, moved as JSON")
    r.set_defaults(fn=cmd_replay)

    sh = sub.add_parser("show", help="draw the configuration as text")
    sh.add_argument("file")
    sh.add_argument("--moves", default="", help="play these moves first")
    sh.add_argument("--tilt", action="store_true", help="each move is a full tilt")
    sh.set_defaults(fn=cmd_show)

    rd = sub.add_parser("render", help="draw a board or a plan as PNG, SVG, GIF or MP4",
                        description="Draw the board as the viewer shows it. .png and .svg show the configuration"
                        " after the moves (or at step --end); .gif and .mp4 play the plan, one frame per step with"
                        " the step counter drawn in. Moves come from --moves (a move script, as in tilt replay) or"
                        " from a solved job of the service (--job URL; FILE may then be left out and the job's"
                        " board is fetched).")
    rd.add_argument("file", nargs="?", help="instance file (optional with --job)")
    rd.add_argument("--moves", help="a move script, e.g. NNEW or '(NESW)x5 S*'")
    rd.add_argument("--job", metavar="URL", help="a job of the service: http://HOST:PORT/api/jobs/ID (or its viewer page)")
    rd.add_argument("--token", help="access token for --job (default: $TILT_TOKEN)")
    rd.add_argument("-o", "--output", required=True, help="OUT.png, OUT.svg, OUT.gif or OUT.mp4")
    rd.add_argument("--tilt", action="store_true", help="each move is a full tilt")
    rd.add_argument("--fps", type=float, default=4.0, help="frames per second of an animation (1-60, default 4)")
    rd.add_argument("--width", type=int, help="picture width in pixels, about (default 800 for pictures, 640 for animations)")
    rd.add_argument("--smooth", type=int, default=0, metavar="N", help="N in-between frames per step: tiles slide (default 0)")
    rd.add_argument("--start", type=int, help="first step shown in an animation (default 0, the start)")
    rd.add_argument("--end", type=int, help="last step shown (default: the last move)")
    rd.add_argument("-q", "--quiet", action="store_true", help="no progress bar and no summary line")
    rd.set_defaults(fn=cmd_render)

    c = sub.add_parser("convert", help="convert between the native and the 2023 reference format")
    c.add_argument("file")
    c.add_argument("-o", "--output", required=True)
    c.add_argument("--to", choices=["native", "reference"], required=True)
    c.set_defaults(fn=cmd_convert)

    b = sub.add_parser("bench", help="run planners over instance sets; one JSONL row per run (resumes)",
                       description="Run every planner on every instance, each run in its own capped process, and"
                       " append one JSONL row per run to --out. Stop it at any time (Ctrl-C, kill) and run the same"
                       " command again: rows already in the file are kept and not redone.")
    b.add_argument("instances", nargs="+", help="instance files or folders (searched for *.json)")
    b.add_argument("--planner", nargs="+", action="extend", metavar="NAME",
                   help=f"planners to run; give several names, repeat the flag, or both (default {DEFAULT_PLANNER})")
    b.add_argument("--timeout", type=float, default=10.0, help="seconds per run (default 10; a cap with --nodes)")
    b.add_argument("--nodes", "--max-nodes", dest="max_nodes", type=int,
                   help="work per run in stored nodes: the same runs on any machine while the timeout is not reached")
    b.add_argument("--workers", type=int,
                   help="local worker processes, or LocalCluster workers with --dask local (default: cores - 1, at least 1)")
    b.add_argument("--dask", metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS, or 'local' for a LocalCluster")
    b.add_argument("--dask-security", metavar="DIR", default=os.environ.get("TILT_DASK_SECURITY") or None,
                   help="speak TLS to the cluster with the certificates in DIR (ca.pem, node.pem, node.key;"
                   " default $TILT_DASK_SECURITY)")
    b.add_argument("--max-mb", type=float, help="memory cap per run in MB (default: 3/4 of RAM shared by the workers)")
    b.add_argument("--grace", type=float, default=3.0, help="seconds past the timeout before a run is killed (default 3)")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    b.add_argument("--out", required=True, help="JSONL file; rows already there are skipped")
    b.set_defaults(fn=cmd_bench)

    rp = sub.add_parser("report", help="Markdown summary and PNG plots from bench results",
                        description="Write summary.md, summary.json and PNG plots of tilt bench rows, with the"
                        " paper's reported figures beside ours where it gives them.")
    rp.add_argument("results", nargs="+", help="JSONL files written by tilt bench")
    rp.add_argument("-o", "--output", required=True, help="output directory")
    rp.add_argument("--title", help="heading of the summary (default: the result files' names)")
    rp.set_defaults(fn=cmd_report)

    sv = sub.add_parser("serve", help="start the API and the viewer (settings from TILT_* variables)")
    sv.add_argument("--host", default=None)
    sv.add_argument("--port", type=int, default=None)
    sv.set_defaults(fn=cmd_serve)
    su = sub.add_parser("submit", help="send an instance to a running service and submit a solve job",
                        description="Create a board on the service at --url from FILE and submit a job for it; with"
                        " --wait, follow the job to its end and print the result like `tilt solve` (same --json"
                        " shape, plus job_id and board_id).")
    su.add_argument("file")
    su.add_argument("--url", default="http://127.0.0.1:8000", help="the service (default http://127.0.0.1:8000)")
    su.add_argument("--planner", help="planner name (default: the service's default)")
    su.add_argument("--timeout", type=float, help="seconds the planner may run (default: the service's)")
    su.add_argument("--wait", action="store_true", help="wait for the job to end and print its plan")
    su.add_argument("--improve", action="store_true", help="auto: keep shortening the plan until the time limit")
    su.add_argument("--token", help="access token (default: the TILT_TOKEN environment variable)")
    su.add_argument("--json", action="store_true", help="print the result (or, without --wait, the job) as JSON")
    su.add_argument("--plan", metavar="MOVES", help="instead of a job, keep this plan of the board (a move script,"
                    " or @FILE holding one); the service replays it and refuses one that does not assemble")
    su.add_argument("--name", help="with --plan: what to call the plan")
    su.set_defaults(fn=cmd_submit)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.fn(args)
    except (FormatError, InstanceError, MoveError, CliError) as e:
        print(f"tilt {args.command}: {e}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except json.JSONDecodeError as e:
        print(f"tilt {args.command}: --options: not valid JSON ({e.msg})", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print(f"tilt {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except OSError as e:
        print(f"tilt {args.command}: {e.filename or '(file)'}: {e.strerror or e}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
