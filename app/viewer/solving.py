"""Jobs in a tab: submitting one from the configuration shown, following it live, loading its plan.

:class:`Solving` adds the job's status (the top of the "Plan" folder) and the
"Solve from here" folder to a tab. A job is watched by a thread of its own
that polls the service; once the job is solved its plan is loaded for
playback.
"""

from __future__ import annotations

import html
import threading
import time

import viser

from tiltcore.model import Instance
from tiltcore.sim import MoveError, verify

from .api import TERMINAL, ServiceError
from .playback import Playback
from .tracks import PlanTrack


class Solving(Playback):
    """A tab's jobs on top of its plan playback."""

    def _build_job_status(self) -> None:
        """The job's status widgets, in the open "Plan" folder."""
        gui = self.client.gui
        self.job_html = gui.add_html("<i>No plan yet: open a job's link, or solve from here.</i>")
        self.job_progress = gui.add_progress_bar(0.0, visible=False)
        self.cancel_button = gui.add_button("Cancel job", visible=False, color="red")
        self.cancel_button.on_click(lambda e: self.cancel_job())

    def _build_solve_controls(self) -> None:
        """The planner, time limit and Solve button, in the open "Solve from here" folder."""
        gui = self.client.gui
        try:
            names, default = self.api.planners()
        except ServiceError:
            names, default = [], None
        names = names or ["auto"]
        default = default if default in names else names[0]
        self.planner_dropdown = gui.add_dropdown("Planner", tuple(names), initial_value=default)
        self.timeout_number = gui.add_number("Time limit (s)", 30.0, min=1.0, max=3600.0, step=1.0)
        self.solve_button = gui.add_button("Solve from here", icon=viser.Icon.ROUTE)
        self.solve_status = gui.add_html("<div style='font-size:0.85em'><i>Submits a job for the configuration shown; "
                                         "its plan then plays from there.</i></div>")
        self.solve_button.on_click(lambda e: self.solve_from_here())

    def watch_job(self, job_id: str, base: Instance | None, prefix: str) -> None:
        """Follow a job's status live; when it is solved, load its plan."""
        with self.cond:
            self.job_id = str(job_id)
        threading.Thread(target=self._poll_job, args=(str(job_id), base, prefix), daemon=True,
                         name=f"tilt-viewer-job-{job_id}").start()

    def _poll_job(self, job_id: str, base: Instance | None, prefix: str) -> None:
        job: dict = {}
        while not self.closed and self.job_id == job_id:
            try:
                job = self.api.job(job_id)
            except ServiceError as e:
                self.job_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
                time.sleep(2.0)
                continue
            self.job = job
            self._show_job(job_id, job)
            if str(job.get("status")) in TERMINAL:
                if job.get("status") != "solved":
                    self.client.add_notification(f"Job {job_id}: {job.get('status')}", str(job.get("reason") or "no plan"),
                                                 color="orange", auto_close_seconds=10.0)
                break
            time.sleep(0.5)
        if self.closed or self.job_id != job_id or job.get("status") != "solved" or base is None:
            return
        try:
            sol = self.api.solution(job_id)
            if self.board_id is not None and not job.get("tiles"):  # the plan is one of the board's now
                self.record = self.api.record(self.board_id)
            start = sol.get("tiles") or job.get("tiles")
            if start and not prefix:  # the job was given its own start positions
                base = base.with_positions([tuple(c) for c in start])
            plan = PlanTrack.of(base, str(sol.get("moves", "")), prefix, job_id)
        except (ServiceError, MoveError) as e:
            self.job_html.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return
        plan.verified = bool(sol.get("verified", verify(base, plan.moves)))
        self._load_plan(plan)

    def _show_job(self, job_id: str, job: dict) -> None:
        """The job's live status: state, time, nodes, best heuristic value, best plan so far, progress bar;
        a solved job's length with what its lower bound says of it."""
        status = str(job.get("status", "?"))
        prog = job.get("progress") or {}
        result = job.get("result") or {}
        colour = {"solved": "#1b7f3a", "running": "#1565c0"}.get(status, "#b00020" if status in TERMINAL else "#555")
        bits = [f"<b>Job {html.escape(job_id)}</b>", html.escape(str(job.get("planner", ""))),
                f"<b style='color:{colour}'>{html.escape(status)}</b>"]
        if status == "queued" and job.get("queue_position"):
            bits[-1] += f" (#{job['queue_position']})"
        if prog.get("phase"):
            bits.append(html.escape(str(prog["phase"])))
        elapsed = prog.get("elapsed", result.get("seconds"))
        if isinstance(elapsed, (int, float)):
            bits.append(f"{elapsed:.1f} s")
        nodes = prog.get("nodes", result.get("nodes"))
        if isinstance(nodes, (int, float)):
            bits.append(f"{int(nodes):,} nodes")
        if prog.get("best_h") is not None and status not in TERMINAL:
            bits.append(f"best h {html.escape(str(prog['best_h']))}")
        if prog.get("length") is not None and status not in TERMINAL:
            bits.append(f"best plan {int(prog['length'])} steps")
        if status == "solved" and result.get("length") is not None:
            bound = result.get("lower_bound")
            bits.append(f"{result['length']} steps" + (" (shortest)" if bound == result["length"] else
                                                         f" (none under {bound})" if bound is not None else ""))
        reason = job.get("reason") or result.get("reason")
        if reason and status != "solved" and str(reason) != status:
            bits.append(html.escape(str(reason)))
        self.job_html.content = "<div style='font-size:0.85em'>" + " · ".join(b for b in bits if b) + "</div>"
        running = status not in TERMINAL
        self.cancel_button.visible = running
        self.job_progress.visible = running
        timeout = job.get("timeout_s")
        if running:
            frac = elapsed / timeout if isinstance(elapsed, (int, float)) and isinstance(timeout, (int, float)) and timeout > 0 else 0.0
            self.job_progress.value = float(max(0.0, min(100.0, 100.0 * frac)))

    def _load_plan(self, plan: PlanTrack) -> None:
        with self.cond:
            self.plan = plan
            start = plan.frames[0].xy
            if self.active == "hand" and self.hand is not None and self.hand.current.frame.xy == start and not self._queue:
                self.active = "plan"  # the board shows the plan's start already
            self._refresh_plan()
        note = f"{plan.last} step{'s' * (plan.last != 1)}" + (", verified" if plan.verified else "")
        if not plan.assembles:
            note += " (does not assemble the target here!)"
        self.client.add_notification("Plan ready", note + ". Press Play.", color="blue", auto_close_seconds=6.0)

    def cancel_job(self) -> None:
        """Ask the service to cancel the job being watched."""
        job_id = self.job_id
        if job_id is None:
            return
        try:
            self.api.cancel(job_id)
        except ServiceError as e:
            self.client.add_notification("Cancel failed", str(e), color="red", auto_close_seconds=8.0)

    def solve_from_here(self) -> str | None:
        """Submit a job for the configuration shown; returns its id."""
        with self.cond:
            if self.instance is None or self.hand is None:
                return None
            if self.active == "plan" and self.plan is not None:
                frame, path = self.plan.frame, self.plan.path
            else:
                frame, path = self.hand.current.frame, self.hand.current.path
            base = self.instance.with_positions(frame.xy)
            planner = str(self.planner_dropdown.value)
            timeout = float(self.timeout_number.value)
        self.solve_status.content = "<div style='font-size:0.85em'><i>Submitting…</i></div>"
        try:
            job_id = self.viewer.submit_from(self.board_id, base, planner, timeout, moved=bool(path), api=self.api)
        except ServiceError as e:
            self.solve_status.content = f"<span style='color:#b00020'>{html.escape(str(e))}</span>"
            return None
        self.solve_status.content = (f"<div style='font-size:0.85em'>Job {html.escape(job_id)} submitted "
                                     f"(<a href='{html.escape(self.viewer.job_url(job_id))}' target='_blank'>its own page</a>); "
                                     "its status shows under Plan.</div>")
        self.watch_job(job_id, base, path)
        return job_id
