"""aw: robust observer-based anti-windup by IQC/LMIs."""
