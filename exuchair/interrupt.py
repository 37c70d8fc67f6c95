"""Ctrl-C (SIGINT) during native solvers: IPOPT through CasADi, Exudyn's time integration.

A KeyboardInterrupt raised inside a native call's Python callback is swallowed by CasADi (the
solve goes on) or turned into a solver failure. Inside ``deferred()`` a SIGINT therefore only
records the request; the native loop polls ``requested()`` (an IPOPT iteration callback, an
Exudyn pre-step function) and stops cleanly, and leaving the block raises KeyboardInterrupt in
Python, where every command turns it into "interrupted" and exit status 130 (exuchair.cli).

CasADi also swallows a KeyboardInterrupt raised while it converts its arguments (a numpy array
to a DM, an object's ``__SX__``): building a model, an NLP or a bound. Commands therefore run
inside ``watched()``: there SIGINT raises KeyboardInterrupt at once, as Python's default, and is
also remembered; one that CasADi swallowed is raised again on entering the next ``deferred()``
block (the next solve or replay) or at the command's end. Outside these blocks SIGINT behaves as
Python's default. Only the main thread can own the handler; elsewhere (and where SIGINT is
ignored, as in study workers) nothing changes.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager

_state = {"requested": False, "depth": 0, "unhandled": False}


def _record(signum, frame) -> None:
    _state["requested"] = True


def _raise_and_remember(signum, frame) -> None:
    _state["unhandled"] = True
    raise KeyboardInterrupt


def requested() -> bool:
    """True once a SIGINT arrived inside the current ``deferred()`` block."""
    return _state["requested"]


def _may_own(expected) -> bool:
    """Whether this thread may install a SIGINT handler in place of ``expected``."""
    main = threading.current_thread() is threading.main_thread()
    return main and signal.getsignal(signal.SIGINT) in expected


@contextmanager
def watched() -> Iterator[None]:
    """A command's whole run: SIGINT raises KeyboardInterrupt and is remembered, so one that
    CasADi swallowed is raised at the next ``deferred()`` block or at the end of this one (an
    error that the swallowed interrupt caused is reported as the interrupt)."""
    if not _may_own((signal.default_int_handler,)):
        yield
        return
    _state["unhandled"] = False
    previous = signal.signal(signal.SIGINT, _raise_and_remember)
    try:
        yield
    except KeyboardInterrupt:
        raise
    except BaseException:
        if _state["unhandled"]:
            raise KeyboardInterrupt from None
        raise
    finally:
        signal.signal(signal.SIGINT, previous)
        unhandled, _state["unhandled"] = _state["unhandled"], False
    if unhandled:
        raise KeyboardInterrupt


@contextmanager
def deferred() -> Iterator[None]:
    """Run a native call whose loop polls ``requested()``; raise KeyboardInterrupt after it if
    SIGINT arrived meanwhile, and before it if one arrived earlier inside ``watched()`` and was
    swallowed."""
    own = _state["depth"] == 0 and _may_own((signal.default_int_handler, _raise_and_remember))
    if own:
        if _state["unhandled"]:  # swallowed earlier inside watched(): raised before the call
            _state["unhandled"] = False
            raise KeyboardInterrupt
        _state["requested"] = False
        previous = signal.signal(signal.SIGINT, _record)
    _state["depth"] += 1
    try:
        yield
    except BaseException:
        if own and _state["requested"]:  # e.g. a compiler that the same Ctrl-C ended
            _state["requested"] = False
            raise KeyboardInterrupt from None
        raise
    finally:
        _state["depth"] -= 1
        if own:
            signal.signal(signal.SIGINT, previous)
    if own and _state["requested"]:
        _state["requested"] = False
        raise KeyboardInterrupt
