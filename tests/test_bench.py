"""tilt bench: instance files and their parameters, the results file, sweeps locally and on
a Dask LocalCluster, and sweeps killed midway and resumed (no duplicate, no gap)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from procs import owned
from tiltcore import bench, cli, formats, generate, report
from tiltcore.planners import base as planner_base

REPO = Path(__file__).resolve().parents[1]


def write_instances(folder: Path, specs: list[dict]) -> list[Path]:
    """Generated instances saved under the paper's file names (reference format)."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for i, spec in enumerate(specs, 1):
        p = dict(board="cave", extra=0, glues=1, fixed=False, seed=i) | spec
        stem = f"{p['board']}_{p['target_size']}_{p['size']}_{p['extra']}_{p['glues']}_{'fixed' if p['fixed'] else 'notfixed'}_{i}"
        inst = generate.generate(**p, name=stem)
        path = folder / f"{stem}.json"
        formats.save(inst, path, to="reference")
        paths.append(path)
    return paths


#: Small enough that every planner here solves them at once.
TINY = [dict(size=8, target_size=2), dict(size=8, target_size=2, fixed=True), dict(size=9, target_size=3, glues=2)]
#: Large enough that bfs and gd run into a short timeout (so a sweep can be caught midway).
SLOW = [dict(size=30, target_size=5, extra=3, glues=2, seed=s) for s in (11, 12, 13)]


@pytest.fixture(scope="module")
def tiny_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("tiny")
    write_instances(d, TINY)
    (d / "manifest.json").write_text('{"set": "tiny"}')  # sets ship one; it is not an instance
    return d


@pytest.fixture(scope="module")
def slow_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("slow")
    write_instances(d, SLOW)
    return d


def rows_of(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def keys_of(rows: list[dict]) -> list[tuple]:
    return [(r["name"], r["planner"]) for r in rows]


def expected_keys(folder: Path, planners: list[str]) -> set[tuple]:
    return {(p.stem, pl) for p in folder.glob("*.json") if p.name != "manifest.json" for pl in planners}


# -- instances and parameters -------------------------------------------------------------


def test_parameters_come_from_the_file_name_and_the_instance(tmp_path):
    path = write_instances(tmp_path, [dict(size=12, target_size=3, extra=1, glues=2, fixed=True)])[0]
    inst = formats.load(path)
    assert bench.instance_params(path, inst) == {
        "board": "cave", "size": 12, "width": 12, "height": 12, "target_size": 3, "extra": 1, "tiles": 4,
        "glues": 2, "fixed": True, "index": "1", "seed": 1, "set": tmp_path.name,
    }


def test_parameters_of_a_file_with_another_name_come_from_its_meta(tmp_path):
    inst = generate.generate(board="maze", size=15, target_size=3, extra=2, glues=3, seed=5)
    path = tmp_path / "anything.json"
    formats.save(inst, path, to="native")
    p = bench.instance_params(path, formats.load(path))
    assert (p["board"], p["size"], p["glues"], p["extra"], p["tiles"], p["seed"], p["index"]) == ("maze", 15, 3, 2, 5, 5, None)


def test_folders_are_searched_and_manifests_and_other_json_skipped(tiny_dir, tmp_path):
    (tmp_path / "notes.json").write_text('{"hello": 1}')
    entries, notes = bench.load_entries([str(tiny_dir), str(tmp_path)])
    assert len(entries) == len(TINY)
    assert any("notes.json" in n for n in notes)
    with pytest.raises(bench.BenchError, match="notes.json"):
        bench.load_entries([str(tmp_path / "notes.json")])
    with pytest.raises(bench.BenchError, match="no such file"):
        bench.load_entries([str(tmp_path / "missing")])


def test_planners_that_need_a_seed_are_left_out_of_instances_without_one(tiny_dir, monkeypatch):
    spec = planner_base.PlannerSpec("seed-only", lambda i, lim, o: planner_base.Result("infeasible"), "", needs_seed=True)
    monkeypatch.setitem(planner_base.REGISTRY, "seed-only", spec)
    entries, _ = bench.load_entries([str(tiny_dir)])
    runs, notes = bench.plan_runs(entries, ["ggd", "seed-only"], 5)
    seeded = sum(e.instance.has_seed for e in entries)
    assert Counter(r.planner for r in runs) == {"ggd": len(entries), "seed-only": seeded}
    assert notes == [f"{len(entries) - seeded} seed-only runs left out: seed-only needs a fixed seed tile"]
    with pytest.raises(bench.BenchError, match="unknown planner"):
        bench.plan_runs(entries, ["no-such-planner"], 5)


def test_default_workers_leave_one_core_free(monkeypatch):
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: set(range(8)))
    assert bench.default_workers() == 7
    monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
    assert bench.default_workers() == 1


# -- the results file ------------------------------------------------------------------------


def test_a_half_written_last_line_is_dropped_and_whole_rows_kept(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_bytes(b'{"name": "a", "planner": "ggd"}\n{"name": "b", "planner": "ggd"}\n{"name": "c", "pla')
    f = bench.ResultsFile(path)
    rows = f.open()
    try:
        assert [r["name"] for r in rows] == ["a", "b"]
        assert path.read_bytes().endswith(b'"b", "planner": "ggd"}\n')
        f.append({"name": "d"})
    finally:
        f.close()
    assert [r["name"] for r in rows_of(path)] == ["a", "b", "d"]


def test_a_whole_row_that_lost_only_its_newline_is_kept(tmp_path):
    path = tmp_path / "r.jsonl"
    path.write_bytes(b'{"name": "a"}\n{"name": "b"}')
    f = bench.ResultsFile(path)
    assert [r["name"] for r in f.open()] == ["a", "b"]
    f.append({"name": "c"})
    f.close()
    assert [r["name"] for r in rows_of(path)] == ["a", "b", "c"]


def test_two_sweeps_cannot_write_one_file(tmp_path):
    first = bench.ResultsFile(tmp_path / "r.jsonl")
    first.open()
    try:
        with pytest.raises(bench.BenchError, match="another tilt bench"):
            bench.ResultsFile(tmp_path / "r.jsonl").open()
    finally:
        first.close()
    bench.ResultsFile(tmp_path / "r.jsonl").open()  # free again once the first is closed


# -- sweeps ------------------------------------------------------------------------------------


def test_a_local_sweep_writes_one_row_per_run_and_a_rerun_adds_none(tiny_dir, tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    argv = ["bench", str(tiny_dir), "--planner", "bfs", "ggd", "--timeout", "10", "--workers", "2", "--out", str(out)]
    assert cli.main(argv) == 0
    rows = rows_of(out)
    assert sorted(keys_of(rows)) == sorted(expected_keys(tiny_dir, ["bfs", "ggd"]))
    for r in rows:
        assert r["status"] == "solved" and r["verified"] is True and r["length"] == len(r["moves"]) > 0
        for k in ("instance", "digest", "board", "size", "target_size", "extra", "glues", "fixed", "tiles", "timeout",
                  "seconds", "nodes", "peak_mb", "reason", "wall_s", "load"):
            assert k in r, k
        assert Path(r["instance"]).exists() and r["timeout"] == 10.0
    err = capsys.readouterr().err
    assert "bfs 3/3" in err and "ggd 3/3" in err
    assert cli.main(argv) == 0
    assert rows_of(out) == rows
    assert f"{len(rows)} already in" in capsys.readouterr().err


def test_a_new_timeout_is_a_new_experiment_beside_the_old(tiny_dir, tmp_path):
    out = tmp_path / "r.jsonl"
    for timeout in ("5", "6"):
        assert cli.main(["bench", str(tiny_dir / "cave_2_8_0_1_notfixed_1.json"), "--planner", "ggd",
                         "--timeout", timeout, "--workers", "1", "-q", "--out", str(out)]) == 0
    assert [r["timeout"] for r in rows_of(out)] == [5.0, 6.0]


def test_a_sweep_at_a_node_budget_repeats_its_rows_and_is_a_new_experiment(tiny_dir, tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    one = tiny_dir / "cave_2_8_0_1_notfixed_1.json"
    for nodes in ("50", "50", "5000"):
        assert cli.main(["bench", str(one), "--planner", "bfs", "--nodes", nodes, "--timeout", "60", "--workers", "1",
                         "-q", "--out", str(out)]) == 0
    assert "runs at 50 nodes (a cap of 60 s)" in capsys.readouterr().err
    rows = rows_of(out)
    assert [(r["max_nodes"], r["capped"]) for r in rows] == [(50, False), (5000, False)]  # the second 50 was skipped
    assert rows[0]["status"] == "budget" and rows[0]["nodes"] == 50 and rows[1]["status"] == "solved"
    summary = report.write_report([out], tmp_path / "report")
    assert summary["series"] == ["bfs@50n", "bfs@5,000n"]
    md = (tmp_path / "report" / "summary.md").read_text()
    assert "50 nodes, 5,000 nodes (a node budget repeats on any machine" in md and "median nodes" in md


def test_a_sweep_on_a_dask_cluster_gives_the_same_rows(tiny_dir, tmp_path, cluster):
    out = tmp_path / "r.jsonl"
    assert cli.main(["bench", str(tiny_dir), "--planner", "gd", "ggd", "--timeout", "10", "--dask", cluster,
                     "-q", "--out", str(out)]) == 0
    rows = rows_of(out)
    assert sorted(keys_of(rows)) == sorted(expected_keys(tiny_dir, ["gd", "ggd"]))
    assert all(r["status"] == "solved" and r["verified"] for r in rows)
    assert all(r["worker"].startswith("tcp://127.0.0.1:") for r in rows)


def start_bench(args: list[str], log: Path) -> subprocess.Popen:
    with open(log, "wb") as f:
        return subprocess.Popen([sys.executable, "-m", "tiltcore.cli", "bench", *args], stdout=f, stderr=subprocess.STDOUT,
                                stdin=subprocess.DEVNULL, cwd=REPO, preexec_fn=owned)


def wait_rows(out: Path, proc: subprocess.Popen, at_least: int, timeout: float = 120.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if out.exists() and out.read_bytes().count(b"\n") >= at_least:
            return
        if proc.poll() is not None:
            raise AssertionError(f"the sweep ended early with {proc.returncode}")
        time.sleep(0.05)
    raise AssertionError(f"fewer than {at_least} rows after {timeout} s")


def check_complete(out: Path, folder: Path, planners: list[str]) -> None:
    keys = keys_of(rows_of(out))
    assert len(keys) == len(set(keys)), f"doubled rows: {[k for k, n in Counter(keys).items() if n > 1]}"
    assert set(keys) == expected_keys(folder, planners)


@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_a_sweep_killed_midway_resumes_without_duplicate_or_gap(slow_dir, tmp_path, how):
    out = tmp_path / "r.jsonl"
    planners = ["bfs", "gd"]
    args = [str(slow_dir), "--planner", *planners, "--timeout", "0.3", "--grace", "1", "--workers", "1", "--out", str(out)]
    proc = start_bench(args, tmp_path / "first.log")
    wait_rows(out, proc, 2)
    proc.send_signal(how)
    code = proc.wait(30)
    before = rows_of(out)
    assert 2 <= len(before) < len(expected_keys(slow_dir, planners))
    if how == signal.SIGINT:
        assert code == 130 and "run the same command again" in (tmp_path / "first.log").read_text()
    else:
        with open(out, "ab") as f:  # as if the kill had come in the middle of a write
            f.write(b'{"instance": "cut sho')
    second = start_bench(args, tmp_path / "second.log")
    assert second.wait(180) == 0, (tmp_path / "second.log").read_text()
    check_complete(out, slow_dir, planners)
    assert rows_of(out)[: len(before)] == before  # what was there stays as it was
    assert f"{len(before)} already in" in (tmp_path / "second.log").read_text()


def test_a_dask_sweep_interrupted_and_resumed_is_complete(slow_dir, tmp_path, cluster):
    out = tmp_path / "r.jsonl"
    planners = ["bfs", "gd"]
    args = [str(slow_dir), "--planner", *planners, "--timeout", "0.3", "--grace", "1", "--dask", cluster, "--out", str(out)]
    proc = start_bench(args, tmp_path / "first.log")
    wait_rows(out, proc, 2)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(60) == 130, (tmp_path / "first.log").read_text()
    second = start_bench(args, tmp_path / "second.log")
    assert second.wait(180) == 0, (tmp_path / "second.log").read_text()
    check_complete(out, slow_dir, planners)


def test_dask_local_starts_its_own_cluster_and_closes_it(tiny_dir, tmp_path, capsys):
    out = tmp_path / "r.jsonl"
    argv = ["bench", str(tiny_dir / "cave_2_8_0_1_notfixed_1.json"), "--planner", "ggd", "--timeout", "10",
            "--dask", "local", "--workers", "1", "-q", "--out", str(out)]
    assert cli.main(argv) == 0
    assert [r["status"] for r in rows_of(out)] == ["solved"]
    assert "a local Dask cluster of 1 worker" in capsys.readouterr().err


def test_repeated_planner_flags_run_every_planner_once(tiny_dir, tmp_path):
    out = tmp_path / "r.jsonl"
    one = str(tiny_dir / "cave_2_8_0_1_fixed_2.json")
    assert cli.main(["bench", one, "--planner", "ggd", "--planner", "dfp", "gd", "--planner", "ggd",
                     "--timeout", "10", "--workers", "1", "-q", "--out", str(out)]) == 0
    assert sorted(r["planner"] for r in rows_of(out)) == ["dfp", "gd", "ggd"]
