"""The paper's application: every figure and table reproduced into one report."""

from __future__ import annotations

from stiffchain.paper.runner import STEPS, ReproduceResult, reproduce

__all__ = ["STEPS", "ReproduceResult", "reproduce"]
