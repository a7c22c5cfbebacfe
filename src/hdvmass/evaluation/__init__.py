"""Evaluation: realism checks, figures, the thesis comparison."""
