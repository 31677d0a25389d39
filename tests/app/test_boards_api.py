"""Boards through the API: create from either format or the generator, list, fetch, delete, simulate."""

from __future__ import annotations

import json

import pytest

from service_support import INSTANCES, create_board, tiny_doc
from tiltcore import formats
from tiltcore.sim import replay

EXAMPLE = INSTANCES / "example.json"


def test_create_native_board_answers_201_with_location(shared_client):
    r = shared_client.post("/api/boards", json=tiny_doc())
    assert r.status_code == 201
    body = r.json()
    assert r.headers["location"] == f"/api/boards/{body['id']}"
    assert (body["width"], body["height"], body["tiles"], body["target_size"]) == (4, 3, 2, 2)
    assert body["source"] == "upload" and body["has_seed"] is False
    assert body["viewer_url"].startswith("http") and str(body["id"]) in body["viewer_url"]
    assert shared_client.get(r.headers["location"]).status_code == 200


def test_reference_board_round_trips_in_both_formats(shared_client):
    original = formats.load(EXAMPLE)
    r = shared_client.post("/api/boards", content=EXAMPLE.read_bytes(), headers={"content-type": "application/json"})
    assert r.status_code == 201, r.text
    bid = r.json()["id"]
    for fmt in ("native", "reference"):
        got = shared_client.get(f"/api/boards/{bid}", params={"format": fmt}).json()
        assert got["format"] == fmt
        assert formats.from_data(got["instance"]) == original
        raw = shared_client.get(f"/api/boards/{bid}/instance", params={"format": fmt}).json()
        assert formats.detect(raw) == fmt and formats.from_data(raw) == original


def test_generated_board_is_deterministic_in_its_seed(shared_client):
    params = {"board": "cave", "size": 20, "target_size": 3, "extra": 1, "glues": 2, "fixed": False, "seed": 11}
    a = shared_client.post("/api/boards", json={"generate": params})
    b = shared_client.post("/api/boards", json={"generate": params})
    assert a.status_code == b.status_code == 201, a.text
    assert a.json()["source"] == "generated" and a.json()["generator"] == params
    docs = [shared_client.get(f"/api/boards/{r.json()['id']}").json()["instance"] for r in (a, b)]
    assert docs[0] == docs[1]
    assert docs[0]["board"]["width"] == 20 and len(docs[0]["tiles"]) == 4


def test_list_boards_is_paged_oldest_first(shared_client):
    ids = [create_board(shared_client, tiny_doc(f"page {i}")) for i in range(3)]
    total = shared_client.get("/api/boards", params={"limit": 1}).json()["total"]
    seen = []
    url, params = "/api/boards", {"limit": 2}
    while url:
        page = shared_client.get(url, params=params).json()
        assert page["total"] == total and len(page["items"]) <= 2
        seen += [b["id"] for b in page["items"]]
        url, params = page["next"], None
    assert seen == sorted(seen) and len(seen) == total
    assert set(ids) <= set(seen)


def test_delete_board_removes_it_and_its_jobs(shared_client):
    bid = create_board(shared_client, tiny_doc())
    job = shared_client.post("/api/jobs", json={"board_id": bid, "planner": "bfs", "timeout_s": 5}).json()
    assert shared_client.delete(f"/api/boards/{bid}").status_code == 204
    assert shared_client.get(f"/api/boards/{bid}").status_code == 404
    assert shared_client.get(f"/api/jobs/{job['id']}").status_code == 404
    assert shared_client.delete(f"/api/boards/{bid}").status_code == 404


@pytest.mark.parametrize("mode", ["step", "tilt"])
def test_simulate_gives_the_simulators_frames(shared_client, mode):
    bid = create_board(shared_client, tiny_doc())
    r = shared_client.post(f"/api/boards/{bid}/simulate", json={"moves": "s, e n", "mode": mode})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["moves"] == "SEN" and body["mode"] == mode
    expected = replay(formats.from_data(tiny_doc()), "SEN", full_tilt=mode == "tilt")
    assert len(body["frames"]) == len(expected) == 4
    for got, want in zip(body["frames"], expected):
        assert [tuple(c) for c in got["tiles"]] == list(want.xy)
        assert got["moved"] == want.moved and got["assembled"] == want.assembled
    assert [f["move"] for f in body["frames"]] == [None, "S", "E", "N"]


def test_simulate_from_given_positions(shared_client):
    bid = create_board(shared_client, tiny_doc())
    body = shared_client.post(f"/api/boards/{bid}/simulate", json={"moves": "WW", "tiles": [[1, 2], [3, 2]]}).json()
    assert body["frames"][0]["tiles"] == [[1, 2], [3, 2]]
    assert body["frames"][1]["tiles"] == [[0, 2], [2, 2]]
    assert body["frames"][2]["tiles"] == [[0, 2], [1, 2]]
    assert body["frames"][2]["polyominoes"] == [[0, 1]]
    assert body["assembled"] is False  # bonded, but not on the target cells


def test_boards_carry_links_to_their_parts(shared_client):
    bid = create_board(shared_client, tiny_doc())
    links = shared_client.get(f"/api/boards/{bid}").json()["links"]
    assert shared_client.get(links["instance"]).status_code == 200
    assert shared_client.get(links["jobs"]).json()["total"] == 0
    doc = json.loads(shared_client.get(links["instance"]).content)
    assert doc["format"] == "tilt"


def test_heavy_generation_ends_within_its_work_budget_naming_what_to_lower(tmp_path):
    from fastapi.testclient import TestClient

    from service_support import app_for, make_settings

    # once 10.7 s of drawing 100 mazes of 168 cells a side before a 422
    heavy = {"board": "maze", "size": 168, "target_size": 197, "extra": 0, "glues": 1, "seed": 68923}
    with TestClient(app_for(make_settings(tmp_path / "t.db", max_side=168, max_tiles=200))) as c:
        r = c.post("/api/boards", json={"generate": heavy})
    # the budget (800,000 cells, about 2 s here) ends it after 28 boards
    assert r.status_code == 422 and r.json()["field"] == "generate.target_size", r.text
    assert "cells of work" in r.json()["problem"] and "28 boards drawn" in r.json()["problem"]


def test_generations_beyond_those_running_answer_429(shared_client, monkeypatch):
    from app.api import boards
    from app.api.slots import Slots

    slots = Slots(1, 0.0, "generate", "1 board is being generated")
    monkeypatch.setattr(boards, "GENERATIONS", slots)
    params = {"board": "cave", "size": 20, "target_size": 3, "extra": 1, "glues": 2, "fixed": False, "seed": 11}
    with slots.held():  # another request is generating
        r = shared_client.post("/api/boards", json={"generate": params})
        assert r.status_code == 429 and r.json()["field"] == "generate" and r.headers["retry-after"] == "5"
    assert shared_client.post("/api/boards", json={"generate": params}).status_code == 201
