"""Goals other than "X assembled" for the compiled search, and their heuristics.

One search loop serves every planner; what a search looks for is a
:data:`Goal` (a namedtuple of arrays and integers, so numba compiles one
specialisation for all of them):

- ``GD``: the target assembled; h_GD with its pruning (heuristics.py).
- ``STEP``: one step of incremental construction (paper, Sec. III-B): the
  subassembly S gains one tile of a given kind at a given cell, h_MMP,
  h_MMPT or h_DFP guides it, and a second subassembly, a wrong bond or an S
  that can no longer slide into X is pruned; with ``fit``, S grows by
  whatever keeps it part of X. ``SLIDE`` steps move the finished polyomino
  onto X.
- ``CONFIG``: the target assembled, guided towards a given configuration R by
  the Hausdorff cost-to-go of the RRT (paper, Sec. III-C).
- ``EXACT``: exactly the configuration R (plan shortening), with the same
  consistent Hausdorff bound, so A* finds the fewest steps.

Each family has its module (goal.py: the record, modes and constants;
distances.py: distance maps; steps.py: STEP and SLIDE; fits.py: what is
part of X; configs.py: CONFIG and EXACT); their names are all importable
from here.
"""

from __future__ import annotations

from .goal import (  # noqa: F401
    CONFIG, DFP, EXACT, GD, H_SOFT_CAP, INF, KEY_KNEE, MMP, MMPT, NO_FCAP, SLIDE, STEP, config_goal, empty_goal,
    Goal, goal_bytes, GoalGD, is_gd_goal, step_params, StepParams,
)
from .distances import (  # noqa: F401
    distance_row, distance_with_walls, fill_distances, fill_within,
)
from .steps import (  # noqa: F401
    NEEDS_ROW, alt_value, catching_cells, enough_singles, first_value, fit_value, grow_value, h_mmp,
    is_prefix_shape, key_h, kind_at, matching_alternative, needs_row, pair_half_value, rowless_h, singles_h,
    spare_value, step_value, tile_bound, tile_h,
)
from .fits import ANY_PLACE, FIT, FIT_BONDS, SLIDES_IN, cells_key, fits_x, grows_into_x  # noqa: F401
from .configs import (  # noqa: F401
    config_tables, config_value, hausdorff, load_config, nearest_state, polyominoes_fit,
    random_state, same_state,
)
