"""Evaluation: metrics, experiment runners, reports and plots."""

from mvrec.eval.contact_sheet import write_contact_sheet

__all__ = ["write_contact_sheet"]
