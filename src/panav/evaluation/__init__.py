"""Stage 6, evaluation: the paper's Gaussian-modulated risk field, P_risk and the Table II harness.

:mod:`.risk` (the field and P_risk), :mod:`.episode` (one episode), :mod:`.summary` (Table II
sums, the choice, the leaderboard), :mod:`.harness` (:func:`evaluate`), :mod:`.executors`
(threads or Ray). The records they return are in :mod:`panav.records`.
"""
from ..records import (BASELINE, ORACLE, EpisodeResult, LeaderboardRow, MethodResult, MethodTotals, Results, Summary,
                       SweepPoint, choice_threshold, read_results)
from .episode import Episode, load_episodes, run_episode
from .harness import evaluate
from .risk import SENSITIVE_TYPES, RiskField, p_risk, risk_field, sigma_d_default
from .summary import choice_of, pareto_front, summarise, table_markdown

__all__ = ["BASELINE", "ORACLE", "SENSITIVE_TYPES", "Episode", "EpisodeResult", "LeaderboardRow", "MethodResult",
           "MethodTotals", "Results", "RiskField", "Summary", "SweepPoint", "choice_of", "choice_threshold", "evaluate",
           "load_episodes", "p_risk", "pareto_front", "read_results", "risk_field", "run_episode", "sigma_d_default",
           "summarise", "table_markdown"]
