"""Tests of authoring.model."""
