"""Imitation beyond plain demonstrations: DAgger rounds (policy rollouts labelled by the expert)."""
