"""Event-log reader/writer and result files (layer 3)."""
