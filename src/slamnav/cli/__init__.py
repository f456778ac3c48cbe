"""Command line (layer 6): argument parsing and calls into the library; no logic of its own."""
