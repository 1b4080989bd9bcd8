"""Batch workers for tests that die as a native crash would: spawned worker processes import them from here."""

import os

from covert_sumo.batch.execute import execute


def abort_on_road2(payload: dict) -> dict:
    """The real worker, except that a road2 run kills its process (SIGABRT, like a segfault in libsumo)."""
    if payload["labels"].get("road") == "road2":
        os.abort()
    return execute(payload)


def always_abort(payload: dict) -> dict:
    """A worker that can never run anything."""
    os.abort()
