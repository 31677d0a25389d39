"""The SQLite store: schema versions, the queue, and recovery after a restart."""

from __future__ import annotations

import sqlite3

import pytest

from app.store import MAX_ATTEMPTS, SCHEMA_VERSION, QueueFull, Store, StoreError
from tiltcore import formats
from service_support import tiny_doc


@pytest.fixture
def store(tmp_path):
    s = Store(tmp_path / "sub" / "tilt.db").open()
    yield s
    s.close()


@pytest.fixture
def board(store) -> int:
    return store.add_board(formats.from_data(tiny_doc()), "upload")["id"]


def _add(store: Store, board: int, max_queue: int = 100) -> int:
    return store.add_job(board, "bfs", 5.0, {}, None, None, max_queue)["id"]


def test_open_creates_the_file_in_wal_mode_at_the_current_version(store):
    assert store.path.exists()
    c = sqlite3.connect(store.path)
    assert c.execute("PRAGMA user_version").fetchone()[0] == SCHEMA_VERSION
    assert c.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_a_database_from_a_newer_version_is_refused(tmp_path):
    path = tmp_path / "new.db"
    c = sqlite3.connect(path)
    c.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    c.close()
    with pytest.raises(StoreError, match="newer"):
        Store(path).open()


def test_reopening_keeps_everything(tmp_path, board, store):
    job = _add(store, board)
    store.close()
    again = Store(store.path).open()
    assert again.get_board(board)["tiles"] == 2
    assert again.board_instance(board) == formats.from_data(tiny_doc())
    assert again.get_job(job)["status"] == "queued"


def test_the_queue_is_first_in_first_out(store, board):
    ids = [_add(store, board) for _ in range(3)]
    claimed = [store.claim_next()["id"] for _ in range(3)]
    assert claimed == ids and store.claim_next() is None
    assert all(store.get_job(i)["attempts"] == 1 for i in ids)


def test_a_full_queue_refuses_more_jobs(store, board):
    _add(store, board, max_queue=2)
    _add(store, board, max_queue=2)
    with pytest.raises(QueueFull):
        _add(store, board, max_queue=2)
    store.claim_next()  # running jobs do not count
    _add(store, board, max_queue=2)


def test_finish_records_one_end_state_only(store, board):
    job = _add(store, board)
    store.claim_next()
    assert store.finish_job(job, "solved", None, {"moves": "W"})
    assert not store.finish_job(job, "failed", "late", None)
    assert store.get_job(job)["status"] == "solved"


def test_cancel_of_queued_running_and_finished_jobs(store, board):
    queued, running, done = (_add(store, board) for _ in range(3))
    store.claim_next()
    store.claim_next()
    store.claim_next()
    store.finish_job(done, "solved", None, {})
    store.requeue(queued, count_attempt=False)
    assert store.request_cancel(queued) == "cancelled"
    assert store.request_cancel(running) == "requested" and store.get_job(running)["cancel_requested"]
    assert store.request_cancel(done) == "solved"
    assert store.request_cancel(12345) is None


def test_recover_runs_interrupted_jobs_once_more_then_fails_them(store, board):
    once, twice, cancelled = (_add(store, board) for _ in range(3))
    for _ in range(3):
        store.claim_next()
    store._write("UPDATE jobs SET attempts = ? WHERE id = ?", (MAX_ATTEMPTS, twice))
    store.request_cancel(cancelled)
    again, failed = store.recover()
    assert again == [once] and failed == [twice]
    assert store.get_job(once)["status"] == "queued"
    assert store.get_job(twice)["status"] == "failed" and store.get_job(twice)["reason"] == "interrupted"
    assert store.get_job(cancelled)["status"] == "cancelled"
    assert store.claim_next()["attempts"] == 2


def test_progress_keeps_the_latest_and_a_history(store, board):
    job = _add(store, board)
    store.claim_next()
    for n in (10, 20):
        store.record_progress(job, {"nodes": n, "frontier": 1, "best_h": 3.0, "elapsed": n / 10, "phase": ""})
    assert store.get_job(job)["progress"]["nodes"] == 20
    assert [s["nodes"] for s in store.progress_history(job)] == [10, 20]


def test_progress_history_keeps_the_length_of_an_improving_run(store, board):
    job = _add(store, board)
    store.claim_next()
    for n, length in ((1, 40), (2, 31)):
        store.record_progress(job, {"nodes": n, "frontier": 0, "best_h": None, "elapsed": n, "phase": "improve",
                                    "length": length})
    store.record_progress(job, {"nodes": 3, "frontier": 0, "best_h": 1.0, "elapsed": 3, "phase": ""})
    assert store.get_job(job)["progress"].get("length") is None
    assert [s["length"] for s in store.progress_history(job)] == [40, 31, None]


def test_deleting_a_board_deletes_its_jobs(store, board):
    job = _add(store, board)
    assert store.delete_board(board)
    assert store.get_job(job) is None and store.get_board(board) is None
