"""Plans of a board as records: kept after a replay, listed shortest first, best length, bound and closed per board."""

from __future__ import annotations

import sqlite3
from pathlib import Path

from fastapi.testclient import TestClient

from app.migrations import MIGRATIONS
from app.store import Store
from service_support import tiny_doc, wait_job
from test_auth import ADMIN, READ, WRITE, bearer as as_, guarded as api  # noqa: F401 -- api: the guarded app


def upload(api: TestClient, board: int, moves: str, token: str = WRITE, **body) -> tuple[int, dict]:
    r = api.post(f"/api/boards/{board}/plans", json={"moves": moves, **body}, headers=as_(token))
    return r.status_code, r.json()


def board(api: TestClient) -> int:
    r = api.post("/api/boards", json=tiny_doc(), headers=as_(WRITE))
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_a_plan_is_kept_as_the_steps_that_move_and_listed_shortest_first(api: TestClient) -> None:
    b = board(api)
    code, long = upload(api, b, "S W N", name="the long way")
    assert code == 201, long
    assert (long["moves"], long["length"], long["source"], long["token_name"], long["name"]) == (
        "SWN", 3, "upload", "bob", "the long way")
    code, short = upload(api, b, "N W*", source="viewer")  # N moves nothing; the full tilt is one step here
    assert code == 201 and (short["moves"], short["length"], short["source"]) == ("W", 1, "viewer"), short
    r = api.post(f"/api/boards/{b}/plans", json={"moves": "(W)"}, headers=as_(WRITE))
    assert r.status_code == 200 and r.json()["id"] == short["id"], r.text  # the same steps: the plan kept already
    assert r.headers["location"] == f"/api/boards/{b}/plans/{short['id']}"
    page = api.get(f"/api/boards/{b}/plans", headers=as_(READ)).json()
    assert [p["id"] for p in page["items"]] == [short["id"], long["id"]] and page["total"] == 2
    assert "moves" not in page["items"][0]
    one = api.get(f"/api/boards/{b}/plans/{long['id']}", headers=as_(READ)).json()
    assert one["moves"] == "SWN" and one["links"]["board"] == f"/api/boards/{b}"
    rec = api.get(f"/api/boards/{b}", headers=as_(READ)).json()
    assert (rec["best_length"], rec["best_plan_id"], rec["lower_bound"], rec["closed"]) == (1, short["id"], None, False)


def test_a_plan_that_does_not_assemble_the_target_is_refused_saying_why(api: TestClient) -> None:
    b = board(api)
    code, body = upload(api, b, "E")
    assert code == 422 and body["field"] == "moves", body
    assert "after its 1 step" in body["problem"] and "covers 1 of its 2 cells" in body["problem"], body
    code, body = upload(api, b, "WS")  # assembled after W, then the pair leaves the target's place
    assert code == 422 and "assembled after step 1 of 2" in body["problem"] and "cut the plan after step 1" in body["problem"]
    code, body = upload(api, b, "WQ")
    assert code == 422 and body["field"] == "moves[1]", body
    code, body = upload(api, b, "Wx400000")
    assert code == 422 and body["field"] == "moves" and "at most" in body["problem"], body
    code, body = upload(api, b, "(E*W*)x100000")  # few moves, but more steps than a plan may take
    assert code == 422 and body["field"] == "moves" and "steps" in body["problem"], body
    assert api.get(f"/api/boards/{b}/plans", headers=as_(READ)).json()["total"] == 0


def test_who_may_keep_and_forget_plans(api: TestClient) -> None:
    b = board(api)
    assert upload(api, b, "W", token=READ)[0] == 403
    code, plan = upload(api, b, "W")
    assert code == 201
    url = f"/api/boards/{b}/plans/{plan['id']}"
    assert api.delete(url, headers=as_(WRITE)).status_code == 403
    assert api.delete(url, headers=as_(ADMIN)).status_code == 204
    assert api.get(url, headers=as_(READ)).status_code == 404
    assert api.get(f"/api/boards/{b + 1000}/plans", headers=as_(READ)).status_code == 404
    assert upload(api, b + 1000, "W")[0] == 404


def test_a_solved_job_keeps_its_plan_and_bound_and_an_optimal_one_closes_the_board(api: TestClient) -> None:
    b = board(api)
    upload(api, b, "SWN")
    from_elsewhere = api.post("/api/jobs", json={"board_id": b, "planner": "bfs", "tiles": [[0, 0], [3, 0]]},
                              headers=as_(WRITE)).json()
    job = api.post("/api/jobs", json={"board_id": b, "planner": "bfs"}, headers=as_(WRITE)).json()
    wait_job(_Authed(api), from_elsewhere["id"])
    assert wait_job(_Authed(api), job["id"])["status"] == "solved"
    items = api.get(f"/api/boards/{b}/plans", headers=as_(READ)).json()["items"]
    assert [(p["length"], p["source"]) for p in items] == [(1, "job"), (3, "upload")]  # nothing from the other start
    assert (items[0]["planner"], items[0]["job_id"], items[0]["token_name"]) == ("bfs", job["id"], "bob")
    rec = api.get(f"/api/boards/{b}", headers=as_(READ)).json()
    assert (rec["best_length"], rec["lower_bound"], rec["closed"]) == (1, 1, True)
    closed = api.get("/api/records?closed=true&limit=500", headers=as_(READ)).json()
    assert b in [r["id"] for r in closed["items"]]
    open_ = api.get("/api/records?closed=false&limit=500", headers=as_(READ)).json()
    assert b not in [r["id"] for r in open_["items"]] and open_["total"] + closed["total"] == \
        api.get("/api/records", headers=as_(READ)).json()["total"]
    assert api.delete(f"/api/boards/{b}", headers=as_(ADMIN)).status_code == 204
    assert api.get(f"/api/boards/{b}/plans", headers=as_(READ)).status_code == 404


class _Authed:
    """A client that polls with the read token (for wait_job)."""

    def __init__(self, api: TestClient):
        self.api = api

    def get(self, url: str):
        return self.api.get(url, headers=as_(READ))


def test_an_older_database_gets_the_plans_and_bounds_of_its_solved_jobs(tmp_path: Path) -> None:
    db = tmp_path / "old.db"
    c = sqlite3.connect(db)
    for v, step in enumerate(MIGRATIONS[:4]):
        c.executescript(f"BEGIN; {step}; PRAGMA user_version = {v + 1}; COMMIT;")
    c.execute("INSERT INTO boards (created, width, height, tiles, target_size, has_seed, source, instance)"
              " VALUES (0, 4, 3, 2, 2, 0, 'upload', '{}')")
    for start, moves, bound in ((None, "W", 1), ("[[0,0],[3,0]]", "WW", 2)):
        c.execute("INSERT INTO jobs (board_id, planner, timeout_s, options, start, status, created, result, token_name)"
                  " VALUES (1, 'bfs', 5, '{}', ?, 'solved', 0, ?, 'bob')",
                  (start, f'{{"moves": "{moves}", "verified": true, "lower_bound": {bound}}}'))
    c.commit()
    c.close()
    store = Store(db).open()
    try:
        plans, total = store.list_plans(1, 0, 10)
        assert total == 1 and (plans[0]["length"], plans[0]["source"], plans[0]["job_id"]) == (1, "job", 1)
        row = store.get_board(1)
        assert (row["best_length"], row["lower_bound"], row["closed"]) == (1, 1, True)
    finally:
        store.close()
