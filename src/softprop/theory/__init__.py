"""Closed forms and exact quasi-static solutions."""
from softprop.theory.minimal import MMParams, all_forms, expansion, printed, quasistatic

__all__ = ["MMParams", "all_forms", "expansion", "printed", "quasistatic"]
