"""The sweep: a family of plausible benches and scenarios, sampled and studied."""
