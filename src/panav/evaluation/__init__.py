"""Stage 6, evaluation: the paper's Gaussian-modulated risk field, P_risk and the Table II harness."""
from .harness import (BASELINE, ORACLE, Episode, choice_line, choice_of, choice_threshold, evaluate, load_episodes,
                      pareto_front, run_episode, summarise, table_markdown)
from .results import EpisodeResult, MethodResult, SweepPoint
from .risk import SENSITIVE_TYPES, RiskField, p_risk, risk_field, sigma_d_default

__all__ = ["BASELINE", "ORACLE", "SENSITIVE_TYPES", "Episode", "EpisodeResult", "MethodResult", "RiskField",
           "SweepPoint", "choice_line", "choice_of",
           "choice_threshold", "evaluate", "load_episodes", "p_risk", "pareto_front", "risk_field", "run_episode",
           "sigma_d_default", "summarise", "table_markdown"]
