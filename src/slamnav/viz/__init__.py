"""Figures (layer 5): the only place, with ``report``, that imports matplotlib."""
