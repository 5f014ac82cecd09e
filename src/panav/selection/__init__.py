"""Stage 5, selection: choose one candidate of a :class:`~panav.planning.Plan`."""
from __future__ import annotations

from ..errors import InputError
from ..planning.plan import Plan

SELECTORS = ("shortest",)


def select_shortest(plan: Plan) -> Plan:
    """Pick the shortest candidate (id 0; ties: the lower id)."""
    best = min(plan.candidates, key=lambda c: (c.path.length_m, c.id))
    plan.selector, plan.selected = "shortest", best.id
    plan.selection = {}
    return plan


def select(plan: Plan, selector: str, **options) -> Plan:
    """Apply the named selector to ``plan`` (sets ``selector`` and ``selected``)."""
    if selector == "shortest":
        return select_shortest(plan)
    raise InputError(f"unknown selector '{selector}'", hint=f"one of {', '.join(SELECTORS)}")


__all__ = ["SELECTORS", "select", "select_shortest"]
