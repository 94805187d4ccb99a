"""mermaid-lite: a MeRMaID-style behaviour / primitive-action runtime for omnidirectional robots."""
