"""Controllers: position (slack), load via S2 (taut), attitude on SO(3)."""
