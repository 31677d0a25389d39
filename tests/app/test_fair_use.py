"""Fair use: a rate limit on creating boards and jobs, and at most so many active jobs per submitter."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient
from hypothesis import given, settings as hsettings, strategies as st

from app.api.deps import RateLimit
from service_support import app_for, create_board, make_settings, tiny_doc

W1 = "writer-one-0123456789"
W2 = "writer-two-0123456789"


def test_token_bucket_allows_a_burst_then_the_rate() -> None:
    bucket = RateLimit(rate=2.0, burst=3)
    assert [bucket.take("a", now=10.0) for _ in range(3)] == [0.0, 0.0, 0.0]
    assert bucket.take("a", now=10.0) == 0.5  # one request comes back every half second
    assert bucket.take("b", now=10.0) == 0.0  # others have buckets of their own
    assert bucket.take("a", now=10.5) == 0.0
    assert bucket.take("a", now=10.5) > 0
    assert RateLimit(rate=0, burst=1).take("a") == 0.0  # rate 0: no limit


@given(st.lists(st.floats(min_value=0, max_value=5), min_size=1, max_size=60), st.integers(1, 5),
       st.floats(min_value=0.1, max_value=10))
@hsettings(max_examples=200, deadline=None)
def test_token_bucket_never_allows_more_than_burst_plus_rate_times_time(gaps: list[float], burst: int,
                                                                       rate: float) -> None:
    bucket = RateLimit(rate=rate, burst=burst)
    now, allowed = 0.0, 0
    for gap in gaps:
        now += gap
        wait = bucket.take("k", now=now)
        assert wait >= 0
        allowed += wait == 0
    assert allowed <= burst + rate * now + 1e-6


def test_creating_beyond_the_rate_is_429_with_retry_after(tmp_path: Path) -> None:
    # open beyond loopback without tokens: the limits count per client address
    settings = make_settings(tmp_path / "tilt.db", create_burst=3, create_rate=0.01, host="0.0.0.0", allow_open=True)
    with TestClient(app_for(settings)) as c:
        bid = create_board(c, tiny_doc())
        assert c.post("/api/jobs", json={"board_id": bid, "planner": "bfs", "timeout_s": 5}).status_code == 202
        assert c.post("/api/boards", json=tiny_doc()).status_code == 201
        r = c.post("/api/boards", json=tiny_doc())
        assert r.status_code == 429, r.text
        assert int(r.headers["retry-after"]) >= 1
        body = r.json()
        assert body["field"] == "rate" and "retry in" in body["problem"]
        assert c.post("/api/jobs", json={"board_id": bid}).status_code == 429
        # reading is not limited
        assert c.get(f"/api/boards/{bid}").status_code == 200
        assert c.post(f"/api/boards/{bid}/simulate", json={"moves": "W"}).status_code == 200


def test_each_token_has_its_own_bucket(tmp_path: Path) -> None:
    (tmp_path / "tokens").write_text(f"one write {W1}\ntwo write {W2}\n")
    settings = make_settings(tmp_path / "tilt.db", create_burst=1, create_rate=0.01, api_tokens=tmp_path / "tokens")
    with TestClient(app_for(settings)) as c:
        one, two = {"Authorization": f"Bearer {W1}"}, {"Authorization": f"Bearer {W2}"}
        assert c.post("/api/boards", json=tiny_doc(), headers=one).status_code == 201
        assert c.post("/api/boards", json=tiny_doc(), headers=one).status_code == 429
        assert c.post("/api/boards", json=tiny_doc(), headers=two).status_code == 201


def test_active_jobs_per_submitter(tmp_path: Path) -> None:
    (tmp_path / "tokens").write_text(f"one write {W1}\ntwo write {W2}\n")
    settings = make_settings(tmp_path / "tilt.db", max_active_jobs=1, api_tokens=tmp_path / "tokens", workers=1)
    with TestClient(app_for(settings)) as c:
        one, two = {"Authorization": f"Bearer {W1}"}, {"Authorization": f"Bearer {W2}"}
        bid = c.post("/api/boards", json=tiny_doc(), headers=one).json()["id"]
        slow = {"board_id": bid, "planner": "test-sleep", "timeout_s": 30}
        first = c.post("/api/jobs", json=slow, headers=one)
        assert first.status_code == 202, first.text
        r = c.post("/api/jobs", json=slow, headers=one)
        assert r.status_code == 429, r.text
        assert r.json()["field"] == "jobs" and "queued or running" in r.json()["problem"]
        assert int(r.headers["retry-after"]) >= 1
        # another token is not held back by the first one's job
        assert c.post("/api/jobs", json=slow, headers=two).status_code == 202
        # once the job has ended, its submitter may submit again
        c.post(f"/api/jobs/{first.json()['id']}/cancel", headers=one)
        from service_support import wait_job

        class Authed:
            def get(self, path: str):  # noqa: ANN201 - the shape wait_job expects
                return c.get(path, headers=one)

        wait_job(Authed(), first.json()["id"], timeout=60)
        assert c.post("/api/jobs", json=slow, headers=one).status_code == 202


def test_on_loopback_without_tokens_there_are_no_limits(tmp_path: Path) -> None:
    """One trusted local user: everything works as it did before fair use."""
    settings = make_settings(tmp_path / "tilt.db", create_burst=1, create_rate=0.01, max_active_jobs=1)
    assert not settings.fair_use
    with TestClient(app_for(settings)) as c:
        bid = create_board(c, tiny_doc())
        assert c.post("/api/boards", json=tiny_doc()).status_code == 201
        slow = {"board_id": bid, "planner": "test-sleep", "timeout_s": 30}
        assert c.post("/api/jobs", json=slow).status_code == 202
        assert c.post("/api/jobs", json=slow).status_code == 202
