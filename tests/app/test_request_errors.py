"""Malformed requests: each gets the right 4xx and a body naming the field and the problem.

The app under test has small limits (boards at most 64 cells a side, 50
tiles, 200,000-byte bodies) so the limits can be hit cheaply.
"""

from __future__ import annotations

import copy
import json
import re
from typing import Any

import pytest

from service_support import create_board, tiny_doc

BOARD = "<board>"  # stands for the id of a real board in paths and bodies


def walled_doc() -> dict:
    """``tiny_doc`` with a wall at (3, 0)."""
    doc = tiny_doc("walled")
    doc["board"]["rows"][0] = "...#"
    return doc


def with_board(size: int) -> dict:
    doc = tiny_doc()
    doc["board"] = {"width": size, "height": 3, "rows": ["." * size] * 3}
    return doc


def many_tiles(n: int) -> dict:
    doc = with_board(60)
    doc["tiles"] = [{"x": i, "y": 2, "glues": [None] * 4} for i in range(n)]
    return doc


def tiles_at(*cells: tuple[int, int]) -> dict:
    doc = walled_doc()
    for t, (x, y) in zip(doc["tiles"], cells):
        t["x"], t["y"] = x, y
    return doc


def native_without(key: str) -> dict:
    doc = tiny_doc()
    del doc[key]
    return doc


def native_with(path: list, value: Any) -> dict:
    doc = tiny_doc()
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return doc


def reference_on_wall() -> dict:
    concrete = [[False] * 3 for _ in range(4)]
    concrete[0][0] = True
    return {
        "board": {"width": 4, "height": 3, "concrete": concrete,
                  "tiles": [{"x": 0, "y": 0, "glues": [None, "a", None, None]}],
                  "glueRules": {"rules": [], "class": "GlueRules"}},
        "target_shape": {"tiles": [{"x": 1, "y": 0, "glues": [None] * 4}]},
    }


# (name, method, path, request kwargs, status, field, words the problem contains)
CASES: list[tuple[str, str, str, dict, int, str, str]] = [
    # boards: the body
    ("not json", "POST", "/api/boards", {"content": b"{bad", "headers": {"content-type": "application/json"}}, 400, "body", "not valid JSON"),
    ("json not an object", "POST", "/api/boards", {"json": [1, 2]}, 422, "body", "JSON object"),
    ("empty body", "POST", "/api/boards", {"content": b""}, 422, "body", "required"),
    ("unknown document", "POST", "/api/boards", {"json": {"hello": 1}}, 422, "body", "unknown format"),
    ("wrong content type", "POST", "/api/boards", {"content": b"x", "headers": {"content-type": "text/plain"}}, 415, "body", "application/json"),
    ("missing target", "POST", "/api/boards", {"json": native_without("target")}, 422, "target", "missing"),
    ("missing tiles", "POST", "/api/boards", {"json": native_without("tiles")}, 422, "tiles", "missing"),
    ("width not an integer", "POST", "/api/boards", {"json": native_with(["board", "width"], "ten")}, 422, "board.width", "integer"),
    ("glues not a list", "POST", "/api/boards", {"json": native_with(["tiles", 0, "glues"], "abcd")}, 422, "tiles[0].glues", "list"),
    ("unsupported version", "POST", "/api/boards", {"json": native_with(["version"], 99)}, 422, "version", "unsupported"),
    ("huge board", "POST", "/api/boards", {"json": with_board(5000)}, 422, "board.width", "limit of 64"),
    ("board over the limit", "POST", "/api/boards", {"json": with_board(65)}, 422, "board.width", "limit of 64"),
    ("too many tiles", "POST", "/api/boards", {"json": many_tiles(51)}, 422, "tiles", "limit of 50"),
    ("tile on a wall", "POST", "/api/boards", {"json": tiles_at((3, 0))}, 422, "tiles[0]", "blocked"),
    ("tile off the board", "POST", "/api/boards", {"json": tiles_at((9, 9))}, 422, "tiles[0]", "off the"),
    ("tiles overlap", "POST", "/api/boards", {"json": tiles_at((1, 1), (1, 1))}, 422, "tiles[1]", "overlaps"),
    ("reference tile on concrete", "POST", "/api/boards", {"json": reference_on_wall()}, 422, "board.tiles[0]", "blocked"),
    ("body over the limit", "POST", "/api/boards", {"content": b" " * 300_000, "headers": {"content-type": "application/json"}}, 413, "body", "limit"),
    # boards: the generator
    ("generated board too large", "POST", "/api/boards", {"json": {"generate": {"size": 500}}}, 422, "generate.size", "limit of 64"),
    ("unknown board type", "POST", "/api/boards", {"json": {"generate": {"board": "desert"}}}, 422, "generate.board", "cave"),
    ("unknown generator field", "POST", "/api/boards", {"json": {"generate": {"colour": "red"}}}, 422, "generate.colour", "unknown field"),
    ("size not an integer", "POST", "/api/boards", {"json": {"generate": {"size": "big"}}}, 422, "generate.size", "integer"),
    ("target larger than board", "POST", "/api/boards", {"json": {"generate": {"size": 5, "target_size": 30}}}, 422, "generate.target_size", "larger"),
    ("generator wants an object", "POST", "/api/boards", {"json": {"generate": 7}}, 422, "generate", "valid"),
    # boards: ids and queries
    ("unknown board", "GET", "/api/boards/999999", {}, 404, "board_id", "no board with id 999999"),
    ("board id not a number", "GET", "/api/boards/abc", {}, 422, "board_id", "integer"),
    ("unknown format", "GET", f"/api/boards/{BOARD}", {"params": {"format": "xml"}}, 422, "format", "native"),
    ("page size zero", "GET", "/api/boards", {"params": {"limit": 0}}, 422, "limit", "greater than"),
    ("page size huge", "GET", "/api/boards", {"params": {"limit": 100000}}, 422, "limit", "less than"),
    ("negative offset", "GET", "/api/boards", {"params": {"offset": -1}}, 422, "offset", "greater than"),
    ("delete unknown board", "DELETE", "/api/boards/999999", {}, 404, "board_id", "no board"),
    # simulate
    ("bad move", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"moves": "NXS"}}, 422, "moves[1]", "'X' is not one of"),
    ("moves missing", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"mode": "step"}}, 422, "moves", "missing"),
    ("moves not a string", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"moves": 42}}, 422, "moves", "string"),
    ("unknown mode", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"moves": "N", "mode": "roll"}}, 422, "mode", "step"),
    ("too many moves", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"moves": "N" * 20001}}, 422, "moves", "at most"),
    ("start positions miscounted", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"moves": "N", "tiles": [[0, 0]]}}, 422, "tiles", "1 positions for the board's 2 tiles"),
    ("start position on a wall", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"moves": "N", "tiles": [[3, 0], [0, 0]]}}, 422, "tiles[0]", "blocked"),
    ("start position malformed", "POST", f"/api/boards/{BOARD}/simulate", {"json": {"moves": "N", "tiles": [[1], [0, 0]]}}, 422, "tiles[0][1]", "missing"),
    ("simulate unknown board", "POST", "/api/boards/999999/simulate", {"json": {"moves": "N"}}, 404, "board_id", "no board"),
    ("simulate not json", "POST", f"/api/boards/{BOARD}/simulate", {"content": b"moves=N", "headers": {"content-type": "application/json"}}, 400, "body", "not valid JSON"),
    # jobs: the body
    ("job without board", "POST", "/api/jobs", {"json": {"planner": "bfs"}}, 422, "board_id", "missing"),
    ("job board not a number", "POST", "/api/jobs", {"json": {"board_id": "one"}}, 422, "board_id", "integer"),
    ("job on unknown board", "POST", "/api/jobs", {"json": {"board_id": 999999}}, 404, "board_id", "no board"),
    ("unknown planner", "POST", "/api/jobs", {"json": {"board_id": BOARD, "planner": "magic"}}, 422, "planner", "unknown planner 'magic'"),
    ("planner not a string", "POST", "/api/jobs", {"json": {"board_id": BOARD, "planner": 3}}, 422, "planner", "string"),
    ("negative timeout", "POST", "/api/jobs", {"json": {"board_id": BOARD, "timeout_s": -1}}, 422, "timeout_s", "greater than 0"),
    ("timeout over the limit", "POST", "/api/jobs", {"json": {"board_id": BOARD, "timeout_s": 1e9}}, 422, "timeout_s", "limit"),
    ("timeout not a number", "POST", "/api/jobs", {"json": {"board_id": BOARD, "timeout_s": "soon"}}, 422, "timeout_s", "number"),
    ("options not an object", "POST", "/api/jobs", {"json": {"board_id": BOARD, "options": [1]}}, 422, "options", "dictionary"),
    ("misspelt field", "POST", "/api/jobs", {"json": {"board_id": BOARD, "timeout": 5}}, 422, "timeout", "unknown field"),
    ("node budget zero", "POST", "/api/jobs", {"json": {"board_id": BOARD, "max_nodes": 0}}, 422, "max_nodes", "greater than 0"),
    ("more member workers than the service allows", "POST", "/api/jobs", {"json": {"board_id": BOARD, "options": {"workers": 10**6}}}, 422, "options.workers", "whole number from 1"),
    ("member workers not a number", "POST", "/api/jobs", {"json": {"board_id": BOARD, "options": {"workers": "all"}}}, 422, "options.workers", "whole number"),
    ("a cluster address in a job", "POST", "/api/jobs", {"json": {"board_id": BOARD, "options": {"dask": "tcp://127.0.0.1:8786"}}}, 422, "options.dask", "leave dask out"),
    ("a cluster's certificates in a job", "POST", "/api/jobs", {"json": {"board_id": BOARD, "options": {"dask_security": "/etc"}}}, 422, "options.dask_security", "leave dask_security out"),
    ("job start on a wall", "POST", "/api/jobs", {"json": {"board_id": BOARD, "tiles": [[0, 0], [3, 0]]}}, 422, "tiles[1]", "blocked"),
    ("job body not json", "POST", "/api/jobs", {"content": b"{", "headers": {"content-type": "application/json"}}, 400, "body", "not valid JSON"),
    ("job body missing", "POST", "/api/jobs", {}, 422, "body", "required"),
    # jobs: ids and queries
    ("unknown job", "GET", "/api/jobs/999999", {}, 404, "job_id", "no job with id 999999"),
    ("cancel unknown job", "POST", "/api/jobs/999999/cancel", {}, 404, "job_id", "no job"),
    ("solution of unknown job", "GET", "/api/jobs/999999/solution", {}, 404, "job_id", "no job"),
    ("frames of unknown job", "GET", "/api/jobs/999999/frames", {}, 404, "job_id", "no job"),
    ("events of unknown job", "GET", "/api/jobs/999999/events", {}, 404, "job_id", "no job"),
    ("job id not a number", "GET", "/api/jobs/first", {}, 422, "job_id", "integer"),
    ("unknown status filter", "GET", "/api/jobs", {"params": {"status": "sleeping"}}, 422, "status[0]", "queued"),
    ("unknown planner name", "GET", "/api/planners/magic", {}, 404, "name", "unknown planner"),
    # routes
    ("unknown route", "GET", "/api/nowhere", {}, 404, "path", "no such resource"),
    ("wrong method", "PUT", "/api/boards", {}, 405, "method", "PUT is not allowed"),
]


@pytest.fixture(scope="module")
def board(shared_client) -> int:
    return create_board(shared_client, walled_doc())


def _fill(value: Any, board: int) -> Any:
    if value == BOARD:
        return board
    if isinstance(value, dict):
        return {k: _fill(v, board) for k, v in value.items()}
    if isinstance(value, list):
        return [_fill(v, board) for v in value]
    return value


@pytest.mark.parametrize("name, method, path, kwargs, status, field, words", CASES, ids=[c[0] for c in CASES])
def test_malformed_request_gets_a_4xx_naming_field_and_problem(shared_client, board, name, method, path, kwargs, status, field, words):
    kwargs = copy.deepcopy(kwargs)
    if "json" in kwargs:
        kwargs["json"] = _fill(kwargs["json"], board)
    r = shared_client.request(method, path.replace(BOARD, str(board)), **kwargs)
    assert r.status_code == status, r.text
    body = r.json()
    assert body["field"] == field, body
    assert words in body["problem"], body
    assert body["detail"] == f"{body['field']}: {body['problem']}"
    assert body["errors"][0] == {"field": body["field"], "problem": body["problem"]}


def test_every_problem_of_a_request_is_listed(shared_client):
    r = shared_client.post("/api/jobs", json={"board_id": "x", "timeout_s": "y", "colour": 1})
    assert r.status_code == 422
    assert {e["field"] for e in r.json()["errors"]} == {"board_id", "timeout_s", "colour"}


def test_a_chunked_body_over_the_limit_is_refused(shared_client):
    def chunks():
        for _ in range(40):
            yield b" " * 10_000

    r = shared_client.post("/api/boards", content=chunks(), headers={"content-type": "application/json"})
    assert r.status_code == 413 and r.json()["field"] == "body"


def test_openapi_documents_every_route(shared_client):
    spec = shared_client.get("/openapi.json").json()
    paths = set(spec["paths"])
    for p in ("/api/boards", "/api/boards/{board_id}", "/api/boards/{board_id}/simulate", "/api/jobs",
              "/api/jobs/{job_id}", "/api/jobs/{job_id}/cancel", "/api/jobs/{job_id}/solution",
              "/api/jobs/{job_id}/frames", "/api/jobs/{job_id}/events", "/api/planners", "/api/health"):
        assert p in paths, p
    assert shared_client.get("/docs").status_code == 200
    refs = set(re.findall(r"#/components/schemas/(\w+)", json.dumps(spec)))
    assert refs <= set(spec["components"]["schemas"]), refs - set(spec["components"]["schemas"])
    assert "GenerateRequest" in refs and "Error" in refs
