"""The Table-1 harness: modes, held-out seeds, parallel rollouts, report (markdown, CSV, JSON, plot)."""
