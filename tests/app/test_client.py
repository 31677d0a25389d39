"""The Python client (sync and async) and ``tilt submit``, against a real ``tilt serve`` on loopback."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Iterator

import httpx
import pytest

from app.client import AsyncClient, Board, Client, Frames, Job, Plan, ServiceError, Solution
from service_support import LiveServer, tiny_doc
from tiltcore.cli import main

#: Each module run starts a real service (a few seconds).
pytestmark = pytest.mark.slow

READ = "client-read-0123456789"
WRITE = "client-write-0123456789"


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    d = tmp_path_factory.mktemp("client")
    (d / "tokens").write_text(f"reader read {READ}\nwriter write {WRITE}\n")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TILT_API_TOKENS", str(d / "tokens"))
        server = LiveServer(d / "tilt.db", d / "serve.log").start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture(scope="module")
def tiny_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("inst") / "tiny.json"
    path.write_text(json.dumps(tiny_doc()))
    return path


def test_boards_jobs_and_plans(service: LiveServer, tiny_file: Path) -> None:
    with Client(service.url + "/api", token=WRITE) as tilt:
        board = tilt.create_board(tiny_file)
        assert isinstance(board, Board) and board.tiles == 2 and board.source == "upload"
        assert tilt.create_board(tiny_doc("from a dict")).name == "from a dict"
        gen = tilt.create_board(generate={"board": "cave", "size": 8, "target_size": 2, "seed": 3}, name="g")
        assert gen.source == "generated" and gen.name == "g"
        got = tilt.board(board.id)
        assert got.instance and got.instance["tiles"][0]["x"] == 0
        page = tilt.boards(limit=2)
        assert page.total >= 3 and len(page.items) == 2 and page.next
        sim = tilt.simulate(board.id, "W")
        assert isinstance(sim, Frames) and sim.assembled and len(sim.frames) == 2
        job = tilt.submit(board.id, planner="bfs", timeout_s=20)
        assert isinstance(job, Job) and job.token_name == "writer"
        seen: list[dict] = []
        done = tilt.wait(job.id, timeout=120, on_progress=seen.append)
        assert done.status == "solved" and done.done
        sol = tilt.solution(job.id)
        assert isinstance(sol, Solution) and sol.moves == "W" and sol.verified
        frames = tilt.frames(job.id)
        assert frames.total == 2 and [f.assembled for f in frames.frames] == [False, True]
        assert [f.move for f in tilt.frames(job.id, offset=1).frames] == ["W"]
        listed = tilt.jobs(board_id=board.id, status=["solved"])
        assert [j.id for j in listed.items] == [job.id]
        with pytest.raises(ServiceError) as e:
            tilt.cancel(job.id)
        assert e.value.status == 409 and e.value.field == "status"


def test_plans_and_records(service: LiveServer, tiny_file: Path, capsys: pytest.CaptureFixture) -> None:
    with Client(service.url, token=WRITE) as tilt:
        board = tilt.create_board(tiny_file)
        kept = tilt.upload_plan(board.id, "S W N", name="round about")
        assert isinstance(kept, Plan) and (kept.moves, kept.length, kept.name, kept.token_name) == ("SWN", 3, "round about", "writer")
        assert tilt.upload_plan(board.id, "SWN").id == kept.id
        with pytest.raises(ServiceError) as e:
            tilt.upload_plan(board.id, "E")
        assert (e.value.status, e.value.field) == (422, "moves") and "not assembled" in e.value.problem
        tilt.wait(tilt.submit(board.id, planner="bfs", timeout_s=20).id, timeout=120)
        page = tilt.plans(board.id)
        assert [(p.length, p.source, p.planner) for p in page.items] == [(1, "job", "bfs"), (3, "upload", None)]
        assert tilt.plan(board.id, page.items[0].id).moves == "W"
        got = tilt.board(board.id)
        assert (got.best_length, got.best_plan_id, got.lower_bound, got.closed) == (1, page.items[0].id, 1, True)
        assert board.id in [b.id for b in tilt.records(closed=True, limit=500).items]
        assert board.id not in [b.id for b in tilt.records(closed=False, limit=500).items]
    assert main(["submit", str(tiny_file), "--url", service.url, "--token", WRITE, "--plan", "NW", "--name", "mine"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("plan ") and line.endswith(": 1 step (best known 1)"), line
    assert main(["submit", str(tiny_file), "--url", service.url, "--token", WRITE, "--plan", "E", "--json"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tilt submit: ") and "moves" in err and err.count("\n") == 1


def test_errors_carry_status_field_and_problem(service: LiveServer) -> None:
    with Client(service.url, token=WRITE) as tilt:
        with pytest.raises(ServiceError) as e:
            tilt.board(10**6)
        assert (e.value.status, e.value.field) == (404, "board_id") and "no board" in e.value.problem
        bid = tilt.create_board(tiny_doc()).id
        with pytest.raises(ServiceError) as e:
            tilt.submit(bid, planner="magic")
        assert (e.value.status, e.value.field) == (422, "planner") and "unknown planner" in e.value.problem
        with pytest.raises(ServiceError) as e:
            tilt.delete_board(bid)
        assert e.value.status == 403
    with Client(service.url, token=READ) as reader:
        assert reader.board(bid).id == bid
        with pytest.raises(ServiceError) as e:
            reader.create_board(tiny_doc())
        assert e.value.status == 403 and e.value.field == "authorization"
    with Client(service.url, token="") as nobody, pytest.raises(ServiceError) as e:
        nobody.boards()
    assert e.value.status == 401
    with Client("http://127.0.0.1:9", timeout=2) as nowhere, pytest.raises(ServiceError) as e:
        nowhere.health()
    assert e.value.status == 0 and e.value.field == "connection"


def test_async_client(service: LiveServer) -> None:
    async def flow() -> tuple[Job, Solution, Frames]:
        async with AsyncClient(service.url, token=WRITE) as tilt:
            board = await tilt.create_board(tiny_doc())
            job = await tilt.submit(board.id, planner="bfs", timeout_s=20)
            done = await tilt.wait(job.id, timeout=120)
            return done, await tilt.solution(job.id), await tilt.frames(job.id)

    done, sol, frames = asyncio.run(flow())
    assert done.status == "solved" and sol.moves == "W" and frames.frames[-1].assembled


def test_wait_polls_when_the_service_has_no_events() -> None:
    polls = []

    def answer(request: httpx.Request) -> httpx.Response:
        if request.url.path.endswith("/events"):
            return httpx.Response(404, json={"detail": "x", "field": "path", "problem": "no such resource", "errors": []})
        polls.append(request.url.path)
        status = "running" if len(polls) < 3 else "solved"
        return httpx.Response(200, json={"id": 7, "board_id": 1, "status": status})

    with Client("http://service", transport=httpx.MockTransport(answer)) as tilt:
        job = tilt.wait(7, poll=0.01)
    assert job.status == "solved" and polls == ["/api/jobs/7"] * 3


def test_frames_are_fetched_page_by_page() -> None:
    calls = []

    def answer(request: httpx.Request) -> httpx.Response:
        params = dict(request.url.params)
        calls.append(params)
        if "limit" not in params:
            return httpx.Response(422, json={"detail": "", "field": "limit", "errors": [],
                                             "problem": "the plan has 5 frames; fetch at most 2 at a time with offset and limit"})
        offset, limit = int(params["offset"]), int(params["limit"])
        frames = [{"move": None if i == 0 else "N", "tiles": [], "polyominoes": [], "moved": True,
                   "assembled": i == 4} for i in range(offset, min(5, offset + limit))]
        return httpx.Response(200, json={"job_id": 1, "board_id": 1, "moves": "NNNN", "offset": offset, "total": 5,
                                         "frames": frames})

    with Client("http://service", transport=httpx.MockTransport(answer)) as tilt:
        out = tilt.frames(1)
    assert len(out.frames) == 5 and out.frames[-1].assembled and out.total == 5
    assert [c.get("offset") for c in calls] == ["0", "0", "2", "4"]


def test_tilt_submit(service: LiveServer, tiny_file: Path, capsys: pytest.CaptureFixture,
                     monkeypatch: pytest.MonkeyPatch) -> None:
    code = main(["submit", str(tiny_file), "--url", service.url, "--planner", "bfs", "--timeout", "20", "--wait",
                 "--json", "--token", WRITE])
    out = capsys.readouterr().out
    assert code == 0, out
    row = json.loads(out)
    assert row["status"] == "solved" and row["moves"] == "W" and row["verified"] and row["planner"] == "bfs"
    assert {"length", "seconds", "nodes", "peak_mb", "reason", "instance"} <= set(row)
    monkeypatch.setenv("TILT_TOKEN", WRITE)
    assert main(["submit", str(tiny_file), "--url", service.url, "--planner", "bfs", "--wait"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith("solved: 1 moves") and text[1] == "W"
    assert main(["submit", str(tiny_file), "--url", service.url]) == 0
    assert capsys.readouterr().out.startswith("job ")
    monkeypatch.setenv("TILT_TOKEN", READ)
    assert main(["submit", str(tiny_file), "--url", service.url]) == 2
    err = capsys.readouterr().err
    assert err.startswith("tilt submit: ") and "403" in err and err.count("\n") == 1
