"""Bringup: the ``omnicrawler`` CLI, run planning, the one-process composition, recording,
plots and the closed-loop experiments; the top layer, which may use every other."""
