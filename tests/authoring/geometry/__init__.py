"""Tests of authoring.geometry."""
