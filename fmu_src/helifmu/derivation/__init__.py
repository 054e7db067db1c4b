"""Symbolic derivations of the equations of motion (build time only: needs sympy)."""
