"""Sub-commands of the prsr CLI (private)."""
