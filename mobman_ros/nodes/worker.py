"""One planning thread that always works on the latest request ("latest wins").

A request submitted while another is waiting replaces it; one submitted while another runs
makes that one's ``should_stop`` true, so the GA stops at its next generation. ``lock`` is
held by :meth:`submit` and :meth:`cancel`; a handler holds it around its publish after
checking :meth:`is_current`, so a superseded plan is never published.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Request:
    """A numbered piece of work; ``payload`` is the handler's business."""

    id: int
    source: str
    payload: Any


Handler = Callable[[Request, Callable[[], bool]], None]
ErrorHandler = Callable[[Request, BaseException], None]


class LatestRequestWorker:
    """Runs ``handler(request, should_stop)`` in a daemon thread for the latest request."""

    def __init__(
        self,
        handler: Handler,
        on_error: ErrorHandler | None = None,
        name: str = "planning",
        warm_up: Callable[[], None] | None = None,
    ) -> None:
        """``on_error(request, exc)`` gets any exception the handler raises (default: none
        is expected; the traceback is printed); the thread keeps serving. ``warm_up`` runs
        first in the thread (requests submitted meanwhile wait)."""
        self._warm_up = warm_up
        self.lock = threading.RLock()
        self._handler = handler
        self._on_error = on_error or (lambda _r, _e: traceback.print_exc())
        self._wake = threading.Event()
        self._pending: Request | None = None
        self._running: Request | None = None
        self._current: int | None = None  # the one request allowed to publish
        self._reasons: dict[int, str] = {}
        self._next_id = 1
        self._stopping = False
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, source: str, payload: Any) -> tuple[Request, Request | None]:
        """Queue a request; returns it and the waiting request it replaced (never started)."""
        with self.lock:
            request = Request(self._next_id, source, payload)
            self._next_id += 1
            dropped = self._pending
            for old in (dropped, self._running):
                if old is not None:
                    self._reasons[old.id] = f"superseded by request {request.id}"
            self._pending = request
            self._current = request.id
            self._wake.set()
            return request, dropped

    def cancel(self) -> list[int]:
        """Cancel the waiting and the running request; returns their ids."""
        with self.lock:
            ids = [r.id for r in (self._running, self._pending) if r is not None]
            ids = [i for i in ids if i == self._current or i not in self._reasons]
            for i in ids:
                self._reasons[i] = "cancelled by ~/cancel"
            self._pending = None
            self._current = None
            return ids

    def is_current(self, request_id: int) -> bool:
        """Whether ``request_id`` is still the latest, uncancelled request."""
        with self.lock:
            return self._current == request_id and not self._stopping

    def stop_reason(self, request_id: int) -> str:
        """Why a request stopped being current ("superseded by request 4", "cancelled...")."""
        with self.lock:
            return self._reasons.get(request_id, "stopped")

    @property
    def running(self) -> Request | None:
        with self.lock:
            return self._running

    @property
    def alive(self) -> bool:
        """Whether the thread still runs (after :meth:`stop`: it did not stop in time)."""
        return self._thread.is_alive()

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the thread (the running handler sees should_stop) and join it."""
        with self.lock:
            self._stopping = True
            self._current = None
            self._wake.set()
        self._thread.join(timeout)

    def _loop(self) -> None:
        if self._warm_up is not None:
            try:
                self._warm_up()
            except Exception:  # noqa: BLE001 - a failed warm-up only costs time later
                traceback.print_exc()
        while True:
            self._wake.wait()
            with self.lock:
                if self._stopping:
                    return
                request, self._pending = self._pending, None
                self._wake.clear()
                self._running = request
            if request is None:
                continue
            try:
                self._handler(request, lambda r=request.id: not self.is_current(r))
            except Exception as exc:  # noqa: BLE001 - the thread must survive a handler bug
                self._on_error(request, exc)
            finally:
                with self.lock:
                    self._running = None
                    self._reasons = {k: v for k, v in self._reasons.items() if k >= request.id}
