"""Tests of authoring.ik."""
