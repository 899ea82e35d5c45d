"""Energy features and multi-rate alignment."""
