"""handopt in Python: hands, grasps and their quality measures (PCR, PGR,
Q_eps and the others ``handopt metrics`` lists), step 2's pre-loads, closing
simulations in rapier or MuJoCo, and study scripts, with the same answers
as the ``handopt`` command line.

    import handopt
    hand = handopt.Hand.load("hands/anthropomorphic16.toml")
    r = handopt.evaluate(hand, "pgr", grasp="power", design="hands/designs/article_table3.toml")
    r.value, r.status, r.details

Errors raise :class:`HandoptError` (a ``ValueError``) with the message the
command line prints: the file, key or line, and what was expected.
"""

from ._handopt import (
    Grasp,
    Hand,
    HandoptError,
    MetricResult,
    __version__,
    evaluate,
    load_plugin,
    metrics,
    preload,
    run,
    simulate,
)

__all__ = [
    "Grasp",
    "Hand",
    "HandoptError",
    "MetricResult",
    "__version__",
    "evaluate",
    "load_plugin",
    "metrics",
    "preload",
    "run",
    "simulate",
]
