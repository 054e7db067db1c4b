"""What the models' documentation sections share (``documentation/index.html``)."""
from __future__ import annotations

import html
import inspect


def pre(text: str) -> str:
    return f"<pre>{html.escape(inspect.cleandoc(text))}</pre>"


def timing():
    return ("Timing", "<p>Sampled at the start of each communication step and held over it "
            "(<code>dependencies=\"\"</code>): after doStep(t, h) the Controller outputs the commands "
            "computed from its inputs at t, for the Helicopter's step from t to t + h; the References "
            "output the values at t + h.</p>")
