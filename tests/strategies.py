"""Hypothesis strategies shared by the test modules, one section per area."""

from __future__ import annotations
