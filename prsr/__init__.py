"""prsr."""
