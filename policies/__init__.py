"""Trained policies shipped with wheelleg, one folder per task."""
