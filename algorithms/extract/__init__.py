"""Cutting, contouring, implicit functions, probing and selection (Telea ch. 8.1-8.2)."""
