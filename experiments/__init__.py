"""The experiment record beside the library: the ablation driver, its analysis tools and the
generators of the results pages. Run from the repository root (``python -m experiments.X``); not
part of the installed package."""
