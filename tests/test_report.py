"""tilt report: PNG files made by matplotlib, and a summary whose numbers are the rows' numbers."""

from __future__ import annotations

import json
import statistics
import struct
from pathlib import Path

import pytest

from tiltcore import cli, report

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def row(name: str, planner: str, status: str, *, size: int = 20, tiles: int = 3, target: int = 3, fixed: bool = False,
        length: int = 0, seconds: float = 0.5, peak_mb: float = 4.0, timeout: float = 10.0) -> dict:
    return {
        "instance": f"set/{name}.json", "name": name, "digest": f"sha256:{name}", "board": "cave", "size": size,
        "width": size, "height": size, "target_size": target, "extra": tiles - target, "tiles": tiles, "glues": 1,
        "fixed": fixed, "index": "1", "seed": 1, "set": "set", "planner": planner, "timeout": timeout, "status": status,
        "moves": "N" * length, "length": length, "seconds": seconds, "nodes": 10, "peak_mb": peak_mb,
        "verified": status == "solved", "reason": None, "wall_s": seconds, "worker": "here", "load": 1.0,
    }


def sample_rows() -> list[dict]:
    """gd and ggd on six instances over two board sizes, dfp on the seed ones, with known ratios."""
    rows = []
    lengths = {  # name: (size, gd length, ggd length or None for a timeout)
        "a": (20, 10, 40), "b": (20, 5, 10), "c": (20, 8, None), "d": (30, 10, 30), "e": (30, 4, 20), "f": (40, 6, 6),
    }
    for i, (name, (size, gd, ggd)) in enumerate(lengths.items()):
        fixed = i % 2 == 0
        tiles = 3 + i % 3
        rows.append(row(name, "gd", "solved", size=size, tiles=tiles, fixed=fixed, length=gd, seconds=1.0 + i))
        if ggd is None:
            rows.append(row(name, "ggd", "timeout", size=size, tiles=tiles, fixed=fixed, seconds=10.0))
        else:
            rows.append(row(name, "ggd", "solved", size=size, tiles=tiles, fixed=fixed, length=ggd, seconds=0.1 * (i + 1)))
        if fixed:
            rows.append(row(name, "dfp", "solved" if name != "e" else "failed", size=size, tiles=tiles, fixed=True, length=3))
    rows.append(row("g", "ggd", "infeasible", size=40, tiles=5))
    return rows


def write_jsonl(path: Path, rows: list[dict]) -> Path:
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return path


def png_chunks(data: bytes) -> dict[bytes, list[bytes]]:
    """The chunks of a PNG file by type (raises on a broken structure)."""
    assert data[:8] == PNG_SIGNATURE
    chunks: dict[bytes, list[bytes]] = {}
    pos = 8
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        chunks.setdefault(kind, []).append(data[pos + 8:pos + 8 + length])
        pos += 12 + length
    assert pos == len(data) and b"IHDR" in chunks and b"IEND" in chunks
    return chunks


def table_rows(md: str, heading: str) -> list[list[str]]:
    """The body rows (cells stripped) of the first table after ``heading``."""
    lines = md.split(heading, 1)[1].splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("|"))
    out = []
    for ln in lines[start + 2:]:
        if not ln.startswith("|"):
            break
        out.append([c.strip() for c in ln.strip().strip("|").split("|")])
    return out


@pytest.fixture(scope="module")
def made(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict]]:
    """One report of the sample rows, shared by the tests that only read it."""
    tmp_path = tmp_path_factory.mktemp("report")
    rows = sample_rows()
    src = write_jsonl(tmp_path / "r.jsonl", rows)
    out = tmp_path / "report"
    assert cli.main(["report", str(src), "-o", str(out)]) == 0
    return out, rows


def test_every_figure_is_a_png_written_by_matplotlib(made):
    out, _ = made
    for name in report.FIGURES:
        chunks = png_chunks((out / name).read_bytes())
        width, height = struct.unpack(">II", chunks[b"IHDR"][0][:8])
        assert width > 300 and height > 200
        software = [t for t in chunks.get(b"tEXt", []) if t.startswith(b"Software\x00")]
        assert software and b"Matplotlib" in software[0], name
        assert f"]({name})" in (out / "summary.md").read_text()


def test_per_planner_counts_in_the_summary_are_those_of_the_rows(made):
    out, rows = made
    md = (out / "summary.md").read_text()
    body = {cells[0]: cells for cells in table_rows(md, "## Solved per planner")}
    assert list(body) == ["gd", "ggd", "dfp"]  # the paper's order
    for planner, cells in body.items():
        mine = [r for r in rows if r["planner"] == planner]
        solved = sum(r["status"] == "solved" for r in mine)
        assert cells[1:4] == [str(len(mine)), str(solved), f"{100 * solved / len(mine):.1f} %"]
        for col, status in zip(cells[4:8], ("infeasible", "timeout", "budget", "failed")):
            assert col == str(sum(r["status"] == status for r in mine))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["rows"] == len(rows) and summary["instances"] == 7


def test_the_reference_figures_stand_beside_ours(made):
    out, _ = made
    md = (out / "summary.md").read_text()
    body = {cells[0]: cells for cells in table_rows(md, "## Solved per planner")}
    assert body["ggd"][8] == "45.0 %" and body["dfp"][8] == "93.0 %" and body["dfp"][9] == "90.0 %"
    assert body["gd"][8] == "–"


def test_table_i_ratio_is_the_mean_and_sd_of_ggd_over_gd_lengths(made):
    out, _ = made
    md = (out / "summary.md").read_text()
    body = {cells[0]: cells for cells in table_rows(md, "(the paper's Table I)")}
    r20, r30 = [40 / 10, 10 / 5], [30 / 10, 20 / 4]
    assert body["20 × 20"][1:] == [f"{statistics.fmean(r20):.2f} ± {statistics.stdev(r20):.2f}", "2", "3.92 ± 3.97"]
    assert body["30 × 30"][1:] == [f"{statistics.fmean(r30):.2f} ± {statistics.stdev(r30):.2f}", "2", "3.67 ± 3.57"]
    assert body["40 × 40"][1:] == ["1.00 ± 0.00", "1", "3.46 ± 2.82"]
    everything = r20 + r30 + [1.0]
    assert body["all"][1:] == [f"{statistics.fmean(everything):.2f} ± {statistics.stdev(everything):.2f}", "5", "3.76"]


def test_shares_by_tiles_and_by_seed_count_the_rows(made):
    out, rows = made
    md = (out / "summary.md").read_text()
    by_tiles = {cells[0]: cells for cells in table_rows(md, "## Share solved by number of tiles")}
    ggd5 = [r for r in rows if r["planner"] == "ggd" and r["tiles"] == 5]
    solved5 = sum(r["status"] == "solved" for r in ggd5)
    assert by_tiles["5"][2] == f"{100 * solved5 / len(ggd5):.1f} % ({solved5}/{len(ggd5)})"
    seed = {cells[0]: cells for cells in table_rows(md, "## Seed versus no seed")}
    gd_seed = [r for r in rows if r["planner"] == "gd" and r["fixed"]]
    assert seed["gd"][1] == f"100.0 % ({len(gd_seed)}/{len(gd_seed)})"
    assert seed["dfp"][2] == "–"  # dfp never ran without a seed


def test_a_run_in_two_files_counts_once_and_several_timeouts_are_told_apart(tmp_path):
    rows = sample_rows()
    a = write_jsonl(tmp_path / "a.jsonl", rows)
    b = write_jsonl(tmp_path / "b.jsonl", rows[:3] + [row("a", "ggd", "solved", length=12, timeout=20.0)])
    summary = report.write_report([a, b], tmp_path / "out")
    assert summary["rows"] == len(rows) + 1
    assert "ggd@20s" in summary["series"] and "ggd@10s" in summary["series"]


def test_an_empty_results_file_still_gives_a_report(tmp_path):
    src = tmp_path / "empty.jsonl"
    src.write_text("")
    assert cli.main(["report", str(src), "-o", str(tmp_path / "out")]) == 0
    for name in report.FIGURES:
        png_chunks((tmp_path / "out" / name).read_bytes())
    assert "0 runs" in (tmp_path / "out" / "summary.md").read_text()


def test_a_missing_results_file_is_bad_input(tmp_path, capsys):
    assert cli.main(["report", str(tmp_path / "nope.jsonl"), "-o", str(tmp_path / "out")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_a_sweep_of_p2_stands_beside_the_papers_instanceset2_not_p1(tmp_path):
    rows = [r | {"set": "p2"} for r in sample_rows()]
    out = tmp_path / "out"
    summary = report.write_report([write_jsonl(tmp_path / "p2.jsonl", rows)], out)
    assert summary["compare_with"] == "instanceset2"
    md = (out / "summary.md").read_text()
    body = {cells[0]: cells for cells in table_rows(md, "## Solved per planner")}
    assert body["dfp"][8:] == ["60.0 %"] and body["ggd"][8:] == ["–"]
    assert "p1-like" not in md.split("## Share solved by number of tiles")[0]
