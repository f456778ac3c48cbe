"""Motion and sensor models: pure functions with explicit Jacobians (layer 1)."""
