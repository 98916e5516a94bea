"""Tests of authoring.tracking."""
