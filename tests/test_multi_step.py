"""Steps without a seed that may add any of the next cells (option step_multi)."""

from __future__ import annotations

import pytest
from naive import brute_force
from test_planners import TINY, line_instance

from tiltcore import planners
from tiltcore.sim import verify

LOOSE = [i for i in TINY if len(i.target) > 1 and not i.has_seed]


@pytest.mark.parametrize("inst", LOOSE, ids=[i.name for i in LOOSE])
@pytest.mark.parametrize("name", ["mmp", "mmpt"])
def test_any_cell_steps_give_verified_plans_and_sound_answers(inst, name) -> None:
    r = planners.solve(inst, name, timeout=20, options={"step_multi": True})
    best = brute_force(inst)
    if r.status == "solved":
        assert best is not None and r.verified and verify(inst, r.moves) and r.length >= best
    elif r.status == "infeasible":
        assert best is None and "no tiling" in r.reason
    else:
        assert r.status == "failed", r


def test_two_sticky_tiles_meet_with_any_cell_steps() -> None:
    r = planners.solve(line_instance(extra=True), "mmpt", timeout=20, options={"step_multi": True})
    assert r.status == "solved" and r.verified


def test_any_cell_steps_build_a_p1_target(instances_dir, monkeypatch) -> None:
    from tiltcore import formats
    from tiltcore.planners import incremental

    used = []
    real = incremental.Builder.multi_goal

    def counting(self, *args, **kwargs):
        used.append(1)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(incremental.Builder, "multi_goal", counting)
    inst = formats.load(instances_dir / "p1" / "cave_6_30_3_1_notfixed_1.json")
    r = planners.solve(inst, "mmpt", timeout=30, options={"step_multi": True})
    assert r.status == "solved" and r.verified and verify(inst, r.moves)
    assert used  # the steps did grow S at one of several cells
