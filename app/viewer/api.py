"""The viewer's view of the service: the calls it makes, through :mod:`app.client`.

The viewer knows the service only through ``/api``, so it runs the same next
to the service or against a remote one. Sessions work with the service's
JSON records (dicts), so this adapter hands on each reply's ``raw`` body.
"""

from __future__ import annotations

from typing import Any

from tiltcore import formats
from tiltcore.model import Instance

from tiltcore.result import RUN_ENDS

from ..client import FINAL, Client, ServiceError, error_of

__all__ = ["ServiceClient", "ServiceError", "TERMINAL", "base_url", "job_board_id"]

#: Job (and planner) states that never change again.
TERMINAL = FINAL | {str(s) for s in RUN_ENDS}


def base_url(api_url: str) -> str:
    """The service origin: ``api_url`` without a trailing ``/`` or ``/api``."""
    url = api_url.rstrip("/")
    return url[: -len("/api")] if url.endswith("/api") else url


def _instance_doc(body: Any) -> Any:
    """The instance document inside a reply (bare, or under a usual key)."""
    candidates = [body] + ([body.get(k) for k in ("instance", "data", "board", "document", "content")]
                           if isinstance(body, dict) else [])
    for doc in candidates:
        if isinstance(doc, dict):
            try:
                formats.detect(doc)
                return doc
            except formats.FormatError:
                continue
    raise ServiceError(502, "instance", "the service sent a board that is neither native nor reference JSON")


def _id(value: Any) -> int:
    try:
        return int(value)
    except (TypeError, ValueError):
        raise ServiceError(404, "id", f"{value!r} is not an id") from None


class ServiceClient:
    """Synchronous calls to the tilt service (safe to share between threads).

    ``token`` is the viewer's own token when the service has tokens.
    """

    def __init__(self, api_url: str, timeout: float = 15.0, token: str | None = None):
        self.base = base_url(api_url)
        self.client = Client(self.base, token=token or "", timeout=timeout)

    def close(self) -> None:
        """Close the HTTP connections."""
        self.client.close()

    # -- boards -----------------------------------------------------------------
    def board(self, board_id: str) -> tuple[Instance, dict]:
        """The board's instance and the service's record of it."""
        b = self.client.board(_id(board_id), format="native")
        try:
            inst = formats.from_data(_instance_doc(b.raw))
        except formats.FormatError as e:
            raise ServiceError(502, f"board {board_id}", str(e)) from None
        return inst, b.raw

    def boards(self, most: int = 500) -> list[dict]:
        """The newest ``most`` boards the service holds, oldest first."""
        page = self.client.boards(limit=most)
        if page.total > most:  # the list is paged oldest first
            page = self.client.boards(offset=page.total - most, limit=most)
        return [b.raw for b in page.items]

    def create_board(self, instance: Instance, origin: str | None = None, editor: bool = False) -> str:
        """Store an instance as a new board; its id.

        ``editor``: the service records the board as made in the editor, with
        ``origin`` (the board it was edited from, if any).
        """
        if not editor:
            return str(self.client.create_board(instance).id)
        params: dict = {"source": "editor", **({"origin": _id(origin)} if origin is not None else {})}
        return str(self._post("/api/boards", formats.to_native(instance), params=params, ok=201)["id"])

    def generate_board(self, params: dict) -> str:
        """A new board drawn by the service's generator from ``params``; its id."""
        return str(self.client.create_board(generate=params).id)

    def image(self, board_id: str, fmt: str, moves: str | None = None) -> bytes:
        """The board drawn by the service as ``png`` or ``svg`` (after ``moves`` if given)."""
        params = {"format": fmt, **({"moves": moves} if moves else {})}
        return self._get(f"/api/boards/{_id(board_id)}/image", params)

    def animation(self, job_id: str, fmt: str, fps: float = 4.0) -> bytes:
        """A solved job's plan drawn by the service as ``gif`` or ``mp4``."""
        return self._get(f"/api/jobs/{_id(job_id)}/animation", {"format": fmt, "fps": fps})

    def record(self, board_id: str) -> dict:
        """The service's record of a board (best plan, lower bound, ...), its instance left unread."""
        return self.client.board(_id(board_id)).raw

    def upload_plan(self, board_id: str, moves: str, name: str | None = None) -> dict:
        """Keep the steps tilted by hand as a plan of the board; the service replays them first."""
        return self.client.upload_plan(_id(board_id), moves, name=name, source="viewer").raw

    def plans(self, board_id: str, most: int = 200) -> list[dict]:
        """The board's shortest ``most`` plans, shortest first (without their moves)."""
        return [p.raw for p in self.client.plans(_id(board_id), limit=most).items]

    def plan(self, board_id: str, plan_id: str) -> dict:
        """One plan of the board, with its moves."""
        return self.client.plan(_id(board_id), _id(plan_id)).raw

    def solved_jobs(self, board_id: str, most: int = 200) -> list[dict]:
        """The solved jobs of a board, newest first."""
        page = self.client.jobs(board_id=_id(board_id), status="solved", limit=most)
        if page.total > most:
            page = self.client.jobs(board_id=_id(board_id), status="solved", offset=page.total - most, limit=most)
        return [j.raw for j in reversed(page.items)]

    def _get(self, path: str, params: dict) -> bytes:
        try:
            r = self.client.http.get(path, params=params, timeout=120.0)
        except Exception as e:  # httpx errors: the service is unreachable or too slow
            raise ServiceError(0, "connection", f"{type(e).__name__}: {e}") from None
        if r.status_code != 200:
            raise error_of(r, f"GET {path}")
        return r.content

    def _post(self, path: str, body: dict, params: dict | None = None, ok: int = 200) -> dict:
        try:
            r = self.client.http.post(path, json=body, params=params)
        except Exception as e:
            raise ServiceError(0, "connection", f"{type(e).__name__}: {e}") from None
        if r.status_code != ok:
            raise error_of(r, f"POST {path}")
        return r.json()

    # -- jobs ----------------------------------------------------------------------
    def job(self, job_id: str) -> dict:
        """The service's record of a job."""
        return self.client.job(_id(job_id)).raw

    def submit(self, board_id: str, planner: str, timeout_s: float, options: dict | None = None,
               extra: dict | None = None) -> str:
        """Submit a solve job; its id."""
        extra = extra or {}
        job = self.client.submit(_id(board_id), planner=planner, timeout_s=timeout_s, options=options,
                                 tiles=extra.get("tiles"), max_nodes=extra.get("max_nodes"))
        return str(job.id)

    def cancel(self, job_id: str) -> None:
        """Ask the service to stop a job."""
        self.client.cancel(_id(job_id))

    def solution(self, job_id: str) -> dict:
        """``moves``, ``length`` and ``verified`` of a solved job."""
        return self.client.solution(_id(job_id)).raw

    def planners(self) -> tuple[list[str], str | None]:
        """Planner names the service offers, and its default one."""
        body = self.client.planners()
        names = [str(p["name"]) for p in body.get("planners", []) if isinstance(p, dict) and p.get("name")]
        default = body.get("default")
        return names, (str(default) if default else None)


def job_board_id(job: dict) -> str:
    """The board a job record refers to."""
    v = job.get("board_id")
    if v is None:
        raise ServiceError(502, "board_id", "the job does not name its board")
    return str(v)
