"""The workbench in a real headless Chromium: exports downloaded from the viewer,
boards made from the "New board" panel, the example boards, two plans compared,
and a board edited and saved as a new one."""

from __future__ import annotations

import io
import math
from typing import Any

import pytest
from PIL import Image

from viewer_support import close_notices, domino_doc, wait_for

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.filterwarnings("ignore:Queued a .* on a closed connection:UserWarning"),
]


def open_folder(page: Any, title: str) -> None:
    """Expand a collapsed GUI folder by its title."""
    page.get_by_text(title, exact=True).first.click()


def button(page: Any, name: str) -> Any:
    return page.get_by_role("button", name=name, exact=True).last


def control(page: Any, label: str) -> Any:
    """The input of the GUI row labelled ``label``."""
    return page.get_by_text(label, exact=True).locator("xpath=ancestor::div[2]//input").first


def pick(page: Any, label: str, option: str) -> None:
    """Choose ``option`` in the dropdown labelled ``label``."""
    control(page, label).click()
    page.get_by_role("option", name=option, exact=True).click()


def floor_pixel(session: Any, x: int, y: int) -> tuple[int, int]:
    """Where the centre of floor cell (x, y) appears on screen, for the top-down camera."""
    cam = session.client.camera
    px, py, pz = (float(c) for c in cam.position)
    world_per_px = 2 * pz * math.tan(cam.fov / 2) / cam.image_height
    col = cam.image_width / 2 + (x + 0.5 - px) / world_per_px
    row = cam.image_height / 2 - (-(y + 0.5) - py) / world_per_px
    return int(round(col)), int(round(row))


def test_add_example_boards_on_an_empty_service(service, tabs):
    for b in service.http.get("/boards", params={"limit": 500}).json()["items"]:  # other modules' boards
        assert service.http.delete(f"/boards/{b['id']}").status_code == 204
    page, s = tabs.open_ok(f"{service.url}/viewer")
    add = button(page, "Add example boards")
    wait_for(add.is_visible, 15, "the Add example boards button")
    add.click()
    wait_for(lambda: s.board_id is not None, 60, "an example board opened")
    boards = service.http.get("/boards", params={"limit": 50}).json()["items"]
    assert len(boards) == 6 and {b["source"] for b in boards} == {"upload"}
    sizes = sorted(b["width"] for b in boards)
    assert sizes[0] == 20 and sizes[-1] == 120  # small and large
    assert s.board_id == str(boards[0]["id"])
    wait_for(lambda: not add.is_visible(), 10, "the button to go once boards exist")


def type_number(page, label: str, value: int, read) -> None:
    """Type ``value`` into a number field and wait until Python holds it.

    Typing into a field the page has only just drawn can be lost before its
    handler is bound, so the value is typed again (at most three times).
    """
    for _ in range(3):
        control(page, label).fill(str(value))
        control(page, label).press("Enter")
        try:
            wait_for(lambda: read() == value, 10, f"{label} = {value}")
            return
        except AssertionError:
            continue
    raise AssertionError(f"{label}: the value {value} never reached the session")


def test_new_board_from_the_panel_appears_in_the_api(service, tabs):
    page, s = tabs.open_ok(f"{service.url}/viewer")
    before = {b["id"] for b in service.http.get("/boards", params={"limit": 500}).json()["items"]}
    pick(page, "Board type", "maze")
    type_number(page, "Size", 24, lambda: s.workbench.new_board.parameters()["size"])
    type_number(page, "Random seed", 11, lambda: s.workbench.new_board.parameters()["seed"])
    button(page, "New board").click()
    wait_for(lambda: s.board_id is not None and int(s.board_id) not in before, 60, "the new board opened")
    boards = {b["id"]: b for b in service.http.get("/boards", params={"limit": 500}).json()["items"]}
    made = boards[int(s.board_id)]
    assert made["source"] == "generated" and made["width"] == 24
    assert made["generator"]["board"] == "maze" and made["generator"]["seed"] == 11
    assert s.instance.board.width == 24

    pick(page, "Preset", "InstanceSet2")  # a member of the paper's second set fills the fields

    panel = s.workbench.new_board  # the preset fills its fields one by one, then says its name
    params = wait_for(lambda: "InstanceSet2" in panel.preset_html.content and panel.parameters(), 10,
                      "the preset's parameters")
    assert params["size"] in (40, 80, 120)
    assert params["target_size"] in (5, 10, 13, 15) and params["glues"] in (1, 3, 5)


def test_export_gif_of_a_solved_job_has_a_frame_per_step_plus_one(service, tabs, tmp_path):
    board = service.board(domino_doc())
    job = service.solved_job(board["id"])
    page, s = tabs.open_ok(job["viewer_url"])
    plan = wait_for(lambda: s.plan, 30, "the job's plan")
    close_notices(page)
    open_folder(page, "Export")
    with page.expect_download(timeout=60_000) as info:
        button(page, "Export GIF").click()
    path = tmp_path / info.value.suggested_filename
    info.value.save_as(path)
    assert path.name == f"job-{job['id']}.gif"
    with Image.open(path) as gif:
        assert gif.format == "GIF" and gif.n_frames == plan.last + 1 == len(plan.moves) + 1

    page.get_by_role("button", name="End", exact=True).click()  # the board as shown: after the plan
    wait_for(lambda: plan.index == plan.last, 10, "the plan's end")
    with page.expect_download(timeout=60_000) as info:
        button(page, "Export PNG").click()
    data = info.value.path().read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    shown = service.http.get(f"/boards/{board['id']}/image", params={"format": "png", "moves": plan.moves})
    assert Image.open(io.BytesIO(data)).tobytes() == Image.open(io.BytesIO(shown.content)).tobytes()


def test_steps_tilted_by_hand_are_saved_as_a_plan_and_counted_against_the_record(service, tabs):
    board = service.board(domino_doc("kept by hand"))
    page, s = tabs.open_ok(board["viewer_url"])
    button(page, "N").click()
    control(page, "Full tilt").check()
    wait_for(lambda: s.full_tilt, 5, "full tilt switched on")
    button(page, "E").click()
    wait_for(lambda: s.hand.current.path == "NEEEE" and s.hand.current.frame.assembled, 10, "the target by hand")
    control(page, "Plan name").fill("up and over")
    control(page, "Plan name").press("Enter")
    wait_for(lambda: s.plan_name.value == "up and over", 5, "the name typed")
    button(page, "Save my steps as a plan").click()
    wait_for(lambda: "saved as plan" in s.hand_status.content, 15, "the plan saved")
    plans = service.http.get(f"/boards/{board['id']}/plans").json()["items"]
    assert [(p["length"], p["source"], p["name"]) for p in plans] == [(5, "viewer", "up and over")]
    assert "5 steps · best known 5" in s.hand_status.content
    wait_for(lambda: page.get_by_text("best known 5", exact=False).first.is_visible(), 10, "the record shown")

    job = service.solved_job(board["id"])  # bfs: the optimum, kept as a plan, and proved no plan is shorter
    page, s = tabs.open_ok(board["viewer_url"])
    wait_for(lambda: page.get_by_text("0 steps · best known 4 · optimal", exact=False).first.is_visible(), 15,
             "the best known length and its bound beside the step counter")
    cmp = s.workbench.compare
    open_folder(page, "Compare plans")
    refresh = button(page, "Refresh plans")
    wait_for(refresh.is_visible, 15, "the folder open")
    refresh.click()
    wait_for(lambda: len(cmp._choices) == 2, 30, "the board's plans listed")
    assert [c["who"] for c in cmp._choices.values()] == ["bfs", "up and over"]
    assert list(cmp._choices.values())[0]["job_id"] == job["id"]


def test_compare_plans_plays_two_jobs_on_one_timeline(service, tabs):
    board = service.board(domino_doc())
    a = service.solved_job(board["id"], "bfs")
    # The second job starts with the domino already formed one cell further east: a shorter plan.
    r = service.http.post("/jobs", json={"board_id": board["id"], "planner": "ggd", "timeout_s": 60,
                                         "tiles": [[2, 1], [3, 1], [1, 3]]})
    assert r.status_code == 202, r.text
    b = wait_for(lambda: (j := service.http.get(f"/jobs/{r.json()['id']}").json())["status"] == "solved" and j,
                 90, "the second job")
    page, s = tabs.open_ok(board["viewer_url"])
    open_folder(page, "Compare plans")
    button(page, "Refresh plans").click()
    cmp = s.workbench.compare
    wait_for(lambda: len(cmp._choices) == 2, 15, "the board's plan and the job from elsewhere listed")
    button(page, "Compare plans").click()
    wait_for(lambda: cmp.active and len(cmp.scenes) == 2, 30, "the two plans side by side")
    assert sorted(c["job_id"] for c in cmp.picked) == sorted([a["id"], b["id"]])
    lengths = [t.last for t in cmp.tracks]
    assert cmp.scenes[1].offset >= cmp.scenes[0].instance.board.width  # the second board stands east of the first
    button(page, "Play both").click()
    wait_for(lambda: cmp.index == max(lengths) and not cmp.playing, 60, "both plans played to the end")
    assert all(t.index == t.last and t.frame.assembled for t in cmp.tracks)
    counters = cmp.counters()
    for k, choice in enumerate(cmp.picked):
        assert choice["who"] in counters[k] and f"of {lengths[k]}" in counters[k] and "ended" in counters[k]
    text = page.get_by_text("step", exact=False)
    assert text.count() > 0
    assert lengths[0] != lengths[1], lengths
    short = "AB"[lengths.index(min(lengths))]
    assert f"{short}</b> is shorter" in cmp.status.content
    wait_for(lambda: page.get_by_text(f"{short} ends").first.is_visible(), 10, "the shorter plan's end marked")
    button(page, "Stop comparing").click()
    wait_for(lambda: not cmp.active and s.scene is not None, 15, "the board back")


def open_editor(service, tabs, name: str):
    """A new domino board opened in a tab, in edit mode, the camera settled: (board, page, session, editor)."""
    board = service.board(domino_doc(name))
    page, s = tabs.open_ok(board["viewer_url"])
    open_folder(page, "Edit board")
    button(page, "Edit board").click()
    ed = s.workbench.editor
    wait_for(lambda: ed.active, 10, "the editor")
    close_notices(page)
    page.wait_for_timeout(800)  # the camera settles on the draft
    return board, page, s, ed


def test_edit_a_board_and_save_it_as_a_new_one(service, tabs):
    board, page, s, ed = open_editor(service, tabs, "to edit")
    assert not ed.draft.is_wall(4, 2)
    page.mouse.click(*floor_pixel(s, 4, 2))  # the Wall tool paints (4, 2)
    wait_for(lambda: ed.draft.is_wall(4, 2), 15, "the wall painted")
    pick(page, "Tool", "Tile")
    wait_for(lambda: ed.tool.value == "Tile", 5, "the Tile tool")
    control(page, "Glue N").fill("B")
    control(page, "Glue N").press("Enter")
    wait_for(lambda: ed.glues() == ("B", None, None, None), 5, "the glue typed")
    page.mouse.click(*floor_pixel(s, 6, 3))
    wait_for(lambda: ed.draft.tile_at(6, 3) is not None, 15, "the tile placed")
    save = button(page, "Save as new board")
    save.click()
    new_id = wait_for(lambda: ed.saved, 30, "the new board saved")
    wait_for(lambda: s.board_id == new_id, 15, "the new board opened")

    old = service.http.get(f"/boards/{board['id']}").json()
    new = service.http.get(f"/boards/{new_id}").json()
    assert new["source"] == "editor" and new["origin"] == board["id"]
    o, n = old["instance"], new["instance"]
    changed = [(x, y) for y, (ro, rn) in enumerate(zip(o["board"]["rows"], n["board"]["rows"]))
               for x, (a, b) in enumerate(zip(ro, rn)) if a != b]
    assert changed == [(4, 2)] and n["board"]["rows"][2][4] == "#"
    assert n["tiles"][: len(o["tiles"])] == o["tiles"]
    assert n["tiles"][len(o["tiles"]):] == [{"x": 6, "y": 3, "glues": ["B", None, None, None]}]
    assert n["target"] == o["target"] and n["glue_rules"] == o["glue_rules"]


def test_a_shift_drag_paints_a_rectangle_problems_block_saving_and_undo_takes_it_back(service, tabs):
    board, page, s, ed = open_editor(service, tabs, "drag")
    # Walls over (1, 3)..(3, 3): the third tile stands on (1, 3), so it ends up on a wall.
    page.keyboard.down("Shift")
    page.mouse.move(*floor_pixel(s, 1, 3))
    page.mouse.down()
    page.mouse.move(*floor_pixel(s, 2, 3), steps=4)
    page.mouse.move(*floor_pixel(s, 3, 3), steps=4)
    page.mouse.up()
    page.keyboard.up("Shift")
    wait_for(lambda: all(ed.draft.is_wall(x, 3) for x in (1, 2, 3)), 15, "the rectangle painted")
    assert not ed.draft.is_wall(4, 3) and not ed.draft.is_wall(1, 2)
    wait_for(lambda: page.get_by_text("1 tile on a wall").first.is_visible(), 10, "the problem shown")
    assert ed.save_button.disabled
    assert ed.save() is None and ed.saved is None  # refused while the problem stands
    button(page, "Undo edit").click()  # the whole rectangle was one edit
    wait_for(lambda: not any(ed.draft.is_wall(x, 3) for x in (1, 2, 3)), 10, "the rectangle undone")
    wait_for(lambda: not ed.save_button.disabled, 10, "saving allowed again")
    button(page, "Redo edit").click()
    wait_for(lambda: ed.draft.is_wall(2, 3), 10, "the rectangle redone")
    button(page, "Leave editor").click()
    wait_for(lambda: not ed.active and s.scene is not None, 15, "the board back")
