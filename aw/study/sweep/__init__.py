"""The sweep of issue 13: a family of plausible benches and scenarios, sampled and studied."""
