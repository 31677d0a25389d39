"""The REST API under ``/api``: one router per resource."""

from __future__ import annotations

from fastapi import APIRouter

from . import boards, exports, health, jobs, planners, plans

api = APIRouter(prefix="/api")
api.include_router(boards.router)
api.include_router(plans.router)
api.include_router(jobs.router)
api.include_router(planners.router)
api.include_router(health.router)
api.include_router(exports.router)
