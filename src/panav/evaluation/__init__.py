"""Stage 6, evaluation: the paper's Gaussian-modulated risk field, P_risk and the Table II harness.

:mod:`.risk` (the field and P_risk), :mod:`.episode` (one episode), :mod:`.summary` (Table II
sums, the choice, the leaderboard), :mod:`.harness` (:func:`evaluate`), :mod:`.executors`
(threads or Ray), :mod:`.segmentation` (room segmentation scores). The records they
return are in :mod:`panav.records`.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from .._lazy import lazy_exports

_EXPORTS = {
    **{n: "..records" for n in ("BASELINE", "ORACLE", "EpisodeResult", "LeaderboardRow", "MethodResult",
                                "MethodTotals", "Results", "Summary", "SweepPoint", "choice_threshold",
                                "read_results")},
    **{n: ".episode" for n in ("Episode", "load_episodes", "run_episode")},
    "evaluate": ".harness",
    "EvaluationOptions": ".harness",
    **{n: ".risk" for n in ("SENSITIVE_TYPES", "RiskField", "p_risk", "risk_field", "sigma_d_default")},
    **{n: ".summary" for n in ("choice_of", "pareto_front", "summarise", "table_markdown")},
}
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:  # for type checkers and IDEs: the same names, imported eagerly
    from ..records import (BASELINE, ORACLE, EpisodeResult, LeaderboardRow, MethodResult, MethodTotals, Results,
                           Summary, SweepPoint, choice_threshold, read_results)
    from .episode import Episode, load_episodes, run_episode
    from .harness import EvaluationOptions, evaluate
    from .risk import SENSITIVE_TYPES, RiskField, p_risk, risk_field, sigma_d_default
    from .summary import choice_of, pareto_front, summarise, table_markdown
