"""Stage 6, evaluation: the paper's Gaussian-modulated risk field, P_risk and the Table II harness."""
from .harness import BASELINE, ORACLE, Episode, evaluate, load_episodes, run_episode, summarise, table_markdown
from .risk import SENSITIVE_TYPES, RiskField, p_risk, risk_field, sigma_d_default

__all__ = ["BASELINE", "ORACLE", "SENSITIVE_TYPES", "Episode", "RiskField", "evaluate", "load_episodes", "p_risk",
           "risk_field", "run_episode", "sigma_d_default", "summarise", "table_markdown"]
