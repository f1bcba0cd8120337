# SPDX-License-Identifier: GPL-3.0-or-later
"""Long work without a silent freeze: a timer-driven modal operator runs a job one step per
timer tick, shows its stage in the status bar (and the sidebar), keeps the UI drawing, and
cancels cleanly with Esc.

A job is a generator that yields the name of the stage it is about to do, and a ``cancel``
callable that undoes whatever the finished steps left (so nothing half-built stays).  Headless
(``blender -b``, the bpy module) there is no window to keep alive: ``start`` runs the job to
the end at once, printing one progress line per stage.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import bpy
from bpy.app.handlers import persistent

TICK_S = 0.02  # timer interval: short enough not to add noticeable time between steps


@dataclass
class Job:
    title: str
    steps: object  # generator of stage names
    cancel: object = None  # callable: undo what the finished steps made
    done: object = None  # callable(result): when the generator returned
    stage: str = "starting"
    started: float = field(default_factory=time.perf_counter)
    finished: bool = False

    def step(self) -> bool:
        """Run one step; False when the job has finished."""
        try:
            self.stage = next(self.steps)
            return True
        except StopIteration as stop:
            self.finished = True
            if self.done is not None:
                self.done(stop.value)
            return False

    def abort(self) -> None:
        self.steps.close()
        if self.cancel is not None:
            self.cancel()

    def status(self) -> str:
        return f"{self.title}: {self.stage} ({time.perf_counter() - self.started:.0f} s) — Esc to cancel"


_current: Job | None = None


@persistent
def on_load_post(*_args) -> None:
    """A file load ends the job's modal operator (Blender frees it) and closes the data its steps
    work on: the job is forgotten, not aborted (its ``cancel`` would reach into the closed file),
    so that the next job can start."""
    global _current
    _current = None


def register() -> None:
    if on_load_post not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(on_load_post)


def unregister() -> None:
    if on_load_post in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.remove(on_load_post)
    on_load_post()


def current() -> Job | None:
    return _current


def interactive() -> bool:
    wm = getattr(bpy.context, "window_manager", None)
    return not bpy.app.background and wm is not None and len(wm.windows) > 0


def run_now(job: Job, log=print):
    """Run ``job`` to its end in this call (headless), one line per stage; Ctrl-C cancels."""
    try:
        while job.step():
            log(f"[{job.title}] {job.stage}")
    except BaseException:
        job.abort()
        raise


def start(job: Job, log=print) -> bool:
    """Run ``job``: modal with a window (returns True at once), else to the end now (False)."""
    global _current
    if not interactive() or _current is not None:
        run_now(job, log)
        return False
    _current = job
    bpy.app.timers.register(_launch, first_interval=0.0)
    return True


def _launch():
    global _current
    wm = bpy.context.window_manager
    window = wm.windows[0] if wm.windows else None
    if window is None:  # the window went away: finish here
        job, _current = _current, None
        if job is not None:
            run_now(job)
        return None
    try:
        with bpy.context.temp_override(window=window, screen=window.screen):
            bpy.ops.analytic_bump.run_job("INVOKE_DEFAULT")
    except RuntimeError:  # no modal possible here after all: do the work now, as headless
        job, _current = _current, None
        if job is not None:
            run_now(job)
    return None


class AB_OT_run_job(bpy.types.Operator):
    """Run the add-on's current long job step by step (Esc cancels it cleanly)"""

    bl_idname = "analytic_bump.run_job"
    bl_label = "Analytic Bump Job"
    bl_options = {"INTERNAL"}

    _timer = None

    def invoke(self, context, event):
        if _current is None:
            return {"CANCELLED"}
        wm = context.window_manager
        self._timer = wm.event_timer_add(TICK_S, window=context.window)
        wm.modal_handler_add(self)
        wm.progress_begin(0, 1)
        self._status(context)
        return {"RUNNING_MODAL"}

    def _status(self, context, text=None):
        workspace = getattr(context, "workspace", None)
        if workspace is not None:
            workspace.status_text_set(text if text is not None or _current is None else _current.status())
        for area in context.screen.areas if context.screen else ():
            area.tag_redraw()

    def _finish(self, context):
        global _current
        _current = None
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
        wm.progress_end()
        self._status(context, None)  # None: the status bar shows Blender's own text again

    def modal(self, context, event):
        job = _current
        if job is None:
            self._finish(context)
            return {"CANCELLED"}
        if event.type == "ESC":
            try:
                job.abort()
            finally:
                self._finish(context)
            self.report({"WARNING"}, f"{job.title}: cancelled, nothing left half-built")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            running = job.step()
        except Exception as exc:  # a step's user error: report it, undo, stop
            job.abort()
            self._finish(context)
            self.report({"ERROR"}, f"{job.title} failed: {exc}")
            return {"CANCELLED"}
        if running:
            self._status(context)
            return {"RUNNING_MODAL"}
        self._finish(context)
        bpy.ops.ed.undo_push(message=job.title)  # the job's result is one undo step
        self.report({"INFO"}, f"{job.title}: done in {time.perf_counter() - job.started:.1f} s")
        return {"FINISHED"}


CLASSES = (AB_OT_run_job,)
