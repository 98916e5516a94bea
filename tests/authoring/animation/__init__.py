"""Tests of authoring.animation."""
