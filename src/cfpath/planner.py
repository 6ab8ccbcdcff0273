"""Collision-free planning: :func:`plan` and :class:`Plan` (kept for imports; the stages live in
:mod:`cfpath.planning`)."""

from .planning import Plan, plan

__all__ = ["Plan", "plan"]
