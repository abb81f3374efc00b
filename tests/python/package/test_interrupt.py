"""Ctrl-C during a long evaluate or run raises KeyboardInterrupt promptly.

A timer thread sends SIGINT to the process while the main thread is inside the extension;
Python's default handler turns it into KeyboardInterrupt at the next signal check (every 50 ms),
and the runner stops at its next chunk of 256 points.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

import dhis


def sigint_after(seconds: float) -> dict[str, float]:
    sent: dict[str, float] = {}

    def send() -> None:
        sent["at"] = time.monotonic()
        os.kill(os.getpid(), signal.SIGINT)

    threading.Timer(seconds, send).start()
    return sent


@pytest.fixture(autouse=True)
def default_sigint():
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def test_keyboard_interrupt_during_evaluate():
    model = dhis.Model("S-III", names=["hydraulics.p0_mpa"])
    X = np.linspace(0.5, 3.5, 50_000)[:, None]  # about a minute of work on two cores
    start = time.monotonic()
    sent = sigint_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        model.evaluate(X)
    raised = time.monotonic()
    assert "at" in sent
    assert raised - sent["at"] < 1.0, f"KeyboardInterrupt {raised - sent['at']:.2f} s after SIGINT"
    assert raised - start < 5.0
    # The model still works afterwards.
    assert model.evaluate([[2.0]]).shape == (1, 8)


def test_keyboard_interrupt_during_run(tmp_path):
    study = {
        "name": "long",
        "analyses": ["handling"],
        "suspensions": ["S-III"],
        "design": {"kind": "lhs", "ranges": "table3", "n": 50_000},
    }
    sent = sigint_after(0.5)
    with pytest.raises(KeyboardInterrupt):
        dhis.run(study, out=tmp_path / "out")
    assert time.monotonic() - sent["at"] < 1.0
    # Finished chunks are kept for resume=True, as after Ctrl-C of `dhis run`.
    assert (tmp_path / "out" / "parts" / "manifest.json").is_file()
