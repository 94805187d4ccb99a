"""Navigation: the behaviour / primitive-action runtime (MeRMaID-like)."""
