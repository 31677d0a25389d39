"""Planners: what the service can run, and what each needs of a board."""

from __future__ import annotations

from fastapi import APIRouter

from tiltcore import planners
from tiltcore.planners import PlannerError

from .. import schemas
from ..auth import need
from ..errors import ApiError
from .deps import answers

router = APIRouter(prefix="/planners", tags=["planners"])


def _out(d: dict) -> dict:
    return {**d, "default": d["name"] == planners.DEFAULT_PLANNER}


@router.get("", response_model=schemas.Planners, responses=answers(), dependencies=[need("read")],
            summary="The planners, and the default one (role read)")
async def list_planners() -> dict:
    return {"default": planners.DEFAULT_PLANNER, "planners": [_out(d) for d in planners.describe()]}


@router.get("/{name}", response_model=schemas.Planner, responses=answers(404), dependencies=[need("read")],
            summary="One planner (role read)")
async def get_planner(name: str) -> dict:
    try:
        return _out(planners.get(name).describe())
    except PlannerError as e:
        raise ApiError(404, "name", str(e)) from None
