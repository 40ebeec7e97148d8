"""Serving zenoh channel handlers from daemon threads, and closing them before exit.

Python-callback subscribers and queryables keep a process from exiting until their session
is closed (zenoh-python #434), so telemetry declares channel handlers and drains them on
daemon threads instead. A daemon thread still blocked in zenoh while the interpreter
finalizes can abort the process ("FATAL: exception not rethrown"), so every telemetry
entity that owns such a thread is also closed by an ``atexit`` hook if the user did not.
"""

from __future__ import annotations

import atexit
import threading
import weakref
from collections.abc import Callable, Iterable
from typing import Any, Protocol, TypeVar

T = TypeVar("T")


class Closeable(Protocol):
    def close(self) -> None: ...


_open: weakref.WeakSet[Closeable] = weakref.WeakSet()


def drain(channel: Iterable[T], handle: Callable[[T], None], name: str) -> threading.Thread:
    """Start a daemon thread calling ``handle(item)`` for every item of ``channel``."""

    def run() -> None:
        try:
            for item in channel:
                handle(item)
        except Exception:  # the channel closed under us while the session shut down
            return

    thread = threading.Thread(target=run, name=name, daemon=True)
    thread.start()
    return thread


def close_at_exit(entity: Closeable) -> None:
    """Close ``entity`` at interpreter exit unless it was closed (and forgotten) before."""
    _open.add(entity)


def forget(entity: Closeable) -> None:
    """``entity`` was closed: nothing to do for it at exit."""
    _open.discard(entity)


def release(owner: Closeable, entities: Iterable[Any], threads: Iterable[threading.Thread] = (),
            session: Any = None, join_timeout: float = 2.0) -> None:
    """Close ``owner``'s zenoh side: undeclare ``entities`` (some may be gone with their
    session already), join its drain ``threads`` (unless called from one), close ``session``
    if given (the one it owns) and :func:`forget` it."""
    for entity in entities:
        try:
            entity.undeclare()
        except Exception:  # already gone with its session
            pass
    for thread in threads:
        if thread is not threading.current_thread():
            thread.join(timeout=join_timeout)
    if session is not None:
        session.close()
    forget(owner)


@atexit.register
def _close_all() -> None:
    for entity in list(_open):
        try:
            entity.close()
        except Exception:  # best effort while the interpreter shuts down
            pass
