"""Training and evaluation data for objectrec."""
