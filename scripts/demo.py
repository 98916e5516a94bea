"""The end-to-end demo (placeholder until the test-pattern catalog exists)."""
print("mirrorstim demo: nothing to demonstrate yet")
