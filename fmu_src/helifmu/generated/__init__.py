"""Equations generated from the derivations (see helifmu.equations); the modules are not in git."""
